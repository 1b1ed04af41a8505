sim:
  image_size: 128
  workspace_m: 0.4
  push_distance_m: 0.1
  solver_iterations: 20
  primitive_fraction: 0.35
collect:
  n_scenes: 120
  min_objects: 2
  max_objects: 15
  grasps_per_mask: 40
  center_jitter_m: 0.004
  observations_per_scene: 2
  split: train
  workers: 0
  commit_every: 4
  rgb: false
  seed: 0
model:
  equivariant: true
train_grasp:
  epochs: 10
  steps_per_epoch: 120
  batch_size: 8
  lr: 0.001
  crop_px: 64
  closed_loop_counts:
  - 5
  - 10
  - 15
  closed_loop_scenes: 4
  accelerator: auto
  seed: 0
train_critic:
  epochs: 12
  steps_per_epoch: 200
  batch_size: 16
  lr: 0.001
  crop_px: 48
  closed_loop_scenes: 0
  accelerator: auto
  seed: 0
push:
  max: 5
  tau: 0.8
  steps: 600
  epsilon_start: 0.5
  epsilon_end: 0.05
  epsilon_decay_steps: 400
  lr: 0.0001
  critic_lr: 1.0e-05
  huber_delta: 1.0
  batch_size: 2
  replay_size: 500
  critic_batch_size: 8
  min_objects: 5
  max_objects: 15
  masks: sim
  reach_m: 0.12
  eval_targets: 40
  eval_objects:
  - 10
  - 15
  accelerator: auto
  seed: 0
profile: default
