# @package _global_
# The default size (plain `dvc repro`): the values of config.yaml as they are; every stage and every row of the
# tables, sized for about an hour on a 2-core laptop (README: "Sizes and settings" gives the measured time and
# the intervals the smaller sizes cost).
profile: default
