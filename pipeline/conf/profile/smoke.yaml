# @package _global_
# The whole pipeline in a few minutes (CI): `dvc exp run -S profile=smoke`. Only the keys listed change.
profile: smoke
sim:
  image_size: 64
collect:
  n_scenes: 6
  max_objects: 6
  grasps_per_mask: 8
  commit_every: 2
train_grasp:
  epochs: 1
  steps_per_epoch: 3
  batch_size: 2
  crop_px: 32
  closed_loop_counts: [4]
  closed_loop_scenes: 1
train_critic:
  epochs: 1
  steps_per_epoch: 3
  batch_size: 4
  crop_px: 32
push:
  steps: 6
  epsilon_decay_steps: 4
  min_objects: 4
  max_objects: 6
  eval_targets: 2
  eval_objects: [6]
  calibration_targets: 4
  calibration_min_objects: 4
  calibration_max_objects: 6
baselines:
  steps: 8
  min_objects: 4
  max_objects: 6
  mixed_push_steps: 4
  warm_start_steps: 4
  gate_targets: 4
  gate_min_objects: 4
  gate_max_objects: 6
evaluate:
  object_counts: [5]
  targets_per_seed: 5    # one round of 5 objects
  constrained_cases: [1, 4]
  constrained_iterations: 1
  everyday_per_kind: 5    # one test object per kind
  layouts_per_kind: 1
  layout_tries: 10
  pictures: 1
