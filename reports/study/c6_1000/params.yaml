# params.yaml with train_grasp.train_labels=1000 (pipeline.variant)
baselines:
  alternate_every: 25
  calibration_success: 0.8
  epsilon_end: 0.1
  epsilon_start: 0.5
  gamma: 0.5
  gate_max_objects: 25
  gate_min_objects: 10
  gate_targets: 150
  grasp_fraction: 0.4
  grasp_q_threshold: 0.8
  lr: 0.0001
  max_objects: 15
  max_pushes: 5
  min_objects: 5
  mixed_push_steps: 600
  precision: bf16
  push_fraction: 0.3
  push_gain_margin: 0.1
  replay_size: 500
  seed: 0
  stale_actions: 10
  steps: 400
  threads: 2
  wang_goal_input: false
  wang_relaxed_grasp: false
  warm_start_batch: 16
  warm_start_crop_px: 64
  warm_start_lr: 0.001
  warm_start_steps: 1500
  weight_decay: 2.0e-05
  workers: 0
collect:
  center_jitter_m: 0.004
  commit_every: 4
  grasps_per_mask: 40
  max_objects: 15
  min_mask_px: 10
  min_objects: 2
  n_scenes: 120
  observations_per_scene: 2
  rgb: false
  seed: 0
  split: train
  workers: 0
evaluate:
  clearing_actions_per_object: 3
  clearing_max_failures: 5
  constrained_cases:
  - 1
  - 2
  - 3
  - 4
  - 5
  - 6
  - 7
  - 8
  constrained_iterations: 10
  everyday_per_kind: 10
  layout_tries: 40
  layouts_per_kind: 8
  masks:
  - sim
  - depth
  object_counts:
  - 10
  - 15
  - 20
  - 25
  objects: test
  pictures: 4
  seed: 0
  seeds: 1
  targets_per_seed: 50
  workers: 0
executor:
  address: null
  kind: pool
  max_retries: 3
model:
  critic_blocks: 1
  critic_widths:
  - 8
  - 16
  - 32
  equivariant: true
  graph_edge_threshold_px: 48.0
  grasp_widths:
  - 8
  - 16
  - 32
  - 32
  group_order: 6
  kernel_size: 3
  n_grasp_orientations: 18
  n_push_orientations: 18
  push_graph_fields: 8
  push_unet1_widths:
  - 8
  - 16
  - 16
  - 32
  push_unet2_widths:
  - 8
  - 16
  - 16
  - 32
  unet_convs_per_level: 1
profile: default
push:
  accelerator: auto
  batch_size: 2
  calibration_max_objects: 25
  calibration_min_objects: 10
  calibration_targets: 150
  critic_batch_size: 8
  critic_lr: 1.0e-05
  epsilon_decay_steps: 400
  epsilon_end: 0.05
  epsilon_start: 0.5
  eval_objects:
  - 10
  - 15
  eval_targets: 40
  huber_delta: 1.0
  lr: 0.0001
  masks: sim
  max: 5
  max_objects: 15
  min_objects: 5
  precision: bf16
  reach_m: 0.12
  replay_size: 500
  seed: 0
  steps: 600
  tau: 0.8
  threads: 2
  twin_batch_size: 8
  twin_rotations: 1
  workers: 0
sim:
  finger_friction: 1.2
  grasp_depth_m: 0.025
  grip_force_n: 40.0
  gripper:
    finger_length_m: 0.05
    finger_thickness_m: 0.012
    finger_width_m: 0.02
    opening_m: 0.085
    palm_height_m: 0.02
  image_size: 128
  lift_height_m: 0.1
  min_tip_height_m: 0.004
  object_friction: 0.8
  primitive_fraction: 0.35
  push_distance_m: 0.1
  push_height_m: 0.012
  push_rest_check_s: 0.25
  push_speed_m_s: 0.25
  render_rgb: true
  rest_check_s: 1.0
  rest_tol_m: 0.0005
  rolling_friction: 0.0005
  solver_iterations: 20
  timestep_s: 0.004166666666666667
  workspace_m: 0.4
train_critic:
  accelerator: auto
  augment: null
  batch_size: 16
  closed_loop_counts:
  - 5
  - 10
  - 15
  closed_loop_scenes: 0
  crop_px: 48
  devices: 1
  epochs: 10
  lr: 0.001
  max_labels_per_crop: 256
  num_nodes: 1
  num_workers: 0
  patience: 3
  precision: bf16
  seed: 0
  steps_per_epoch: 200
  strategy: auto
  threads: 2
  train_labels: 0
  val_fraction: 0.1
  weight_decay: 1.0e-05
train_grasp:
  accelerator: auto
  augment: null
  batch_size: 8
  closed_loop_counts:
  - 5
  - 10
  - 15
  closed_loop_scenes: 4
  crop_px: 64
  devices: 1
  epochs: 10
  lr: 0.001
  max_labels_per_crop: 256
  num_nodes: 1
  num_workers: 0
  patience: 3
  precision: bf16
  seed: 0
  steps_per_epoch: 120
  strategy: auto
  threads: 2
  train_labels: 1000
  val_fraction: 0.1
  weight_decay: 1.0e-05
