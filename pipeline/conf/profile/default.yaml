# @package _global_
# The default size (plain `dvc repro`): the values of config.yaml as they are; on a 2-core laptop EPG alone takes
# about 40 min, every row of the tables about 2.4 h (README: "Results").
profile: default
