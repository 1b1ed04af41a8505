# @package _global_
# The default size (plain `dvc repro`): the values of config.yaml as they are, about an hour on a 2-core laptop.
profile: default
