sim:
  image_size: 128
  workspace_m: 0.4
  push_distance_m: 0.1
  solver_iterations: 20
  primitive_fraction: 0.35
  render_rgb: true
  push_height_m: 0.012
  push_speed_m_s: 0.25
  grasp_depth_m: 0.025
  min_tip_height_m: 0.004
  lift_height_m: 0.1
  grip_force_n: 40.0
  timestep_s: 0.004166666666666667
  object_friction: 0.8
  finger_friction: 1.2
  rolling_friction: 0.0005
  rest_check_s: 1.0
  push_rest_check_s: 0.25
  rest_tol_m: 0.0005
  gripper:
    opening_m: 0.085
    finger_thickness_m: 0.012
    finger_width_m: 0.02
    finger_length_m: 0.05
    palm_height_m: 0.02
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
  min_mask_px: 10
model:
  equivariant: true
  group_order: 6
  n_grasp_orientations: 18
  n_push_orientations: 18
  kernel_size: 3
  unet_convs_per_level: 1
  grasp_widths:
  - 8
  - 16
  - 32
  - 32
  critic_widths:
  - 8
  - 16
  - 32
  critic_blocks: 1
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
  push_graph_fields: 8
  graph_edge_threshold_px: 48.0
train_grasp:
  epochs: 10
  steps_per_epoch: 120
  patience: 3
  batch_size: 8
  lr: 0.001
  crop_px: 64
  closed_loop_counts:
  - 5
  - 10
  - 15
  closed_loop_scenes: 4
  accelerator: auto
  strategy: auto
  devices: 1
  num_nodes: 1
  seed: 0
  weight_decay: 1.0e-05
  max_labels_per_crop: 256
  val_fraction: 0.1
  train_labels: 0
  augment: null
  num_workers: 0
  threads: 2
train_critic:
  epochs: 10
  steps_per_epoch: 200
  patience: 3
  batch_size: 16
  lr: 0.001
  crop_px: 48
  closed_loop_counts:
  - 5
  - 10
  - 15
  closed_loop_scenes: 0
  accelerator: auto
  strategy: auto
  devices: 1
  num_nodes: 1
  seed: 0
  weight_decay: 1.0e-05
  max_labels_per_crop: 256
  val_fraction: 0.1
  train_labels: 0
  augment: null
  num_workers: 0
  threads: 2
push:
  max: 5
  tau: 0.8
  steps: 900
  epsilon_start: 0.5
  epsilon_end: 0.05
  epsilon_decay_steps: 600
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
  workers: 0
  accelerator: auto
  twin_rotations: 1
  seed: 0
  threads: 2
baselines:
  steps: 400
  grasp_fraction: 0.4
  push_fraction: 0.3
  alternate_every: 25
  gamma: 0.5
  lr: 0.0001
  weight_decay: 2.0e-05
  epsilon_start: 0.5
  epsilon_end: 0.1
  grasp_q_threshold: 0.8
  push_gain_margin: 0.1
  max_pushes: 5
  stale_actions: 10
  min_objects: 5
  max_objects: 15
  replay_size: 500
  mixed_push_steps: 900
  warm_start_steps: 1500
  warm_start_batch: 16
  warm_start_lr: 0.001
  warm_start_crop_px: 64
  wang_goal_input: false
  wang_relaxed_grasp: false
  gate_targets: 150
  gate_min_objects: 10
  gate_max_objects: 25
  calibration_success: 0.8
  seed: 0
  threads: 2
executor:
  kind: pool
  address: null
  max_retries: 3
evaluate:
  object_counts:
  - 10
  - 15
  - 20
  - 25
  seeds: 1
  targets_per_seed: 50
  masks:
  - sim
  - depth
  objects: test
  clearing_max_failures: 5
  clearing_actions_per_object: 3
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
  layouts_per_kind: 8
  layout_tries: 40
  pictures: 4
  workers: 0
  seed: 0
profile: default
