# @package _global_
# The default size (plain `dvc repro`): the values of config.yaml as they are; every stage and every row of the
# tables, aimed at an hour on a 2-core laptop, measured at 111 min (README: "Sizes and settings" gives the time and
# the intervals the smaller sizes cost).
profile: default
