# Every setting of the pipeline, before a size is chosen. This folder is a Hydra config (dvc config hydra.*):
# `dvc exp run -S profile=smoke` composes it with profile/smoke.yaml into params.yaml, then applies any other
# -S overrides on top, so an explicit `-S key=value` always wins over the profile. Plain `dvc repro` reads
# params.yaml as it stands: the default composition, committed (`python -m epg.tools.compose` rewrites it; a test
# checks that the two agree).
# GENERATED from the settings dataclasses (epg/tools/settings_yaml.py, config_yaml()): their defaults and
# comments. Change a default in its dataclass, a size's values in profile/; a test checks that this file is current.
defaults:
  - _self_
  - profile: default       # default (plain `dvc repro`), smoke, paper: the files in profile/

sim:
  image_size: 128          # 3.125 mm per pixel over the 0.4 m workspace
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
  timestep_s: 0.004166666666666667  # 1/240 s
  object_friction: 0.8
  finger_friction: 1.2
  rolling_friction: 0.0005
  rest_check_s: 1.0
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
  workers: 0               # 0 = all cores; the store does not depend on it
  commit_every: 4
  rgb: false
  seed: 0
  min_mask_px: 10

model:                     # the nets' image size is sim.image_size, not a key of this section
  equivariant: true        # false: the non-equivariant twins, trained with rotation augmentation (ablation)
  group_order: 6
  n_grasp_orientations: 18
  n_push_orientations: 18
  kernel_size: 3
  unet_convs_per_level: 1
  grasp_widths: [8, 16, 32, 32]
  critic_widths: [8, 16, 32]
  critic_blocks: 1
  push_unet1_widths: [8, 16, 16, 32]
  push_unet2_widths: [8, 16, 16, 32]
  push_graph_fields: 8
  graph_edge_threshold_px: 48.0

train_grasp:
  epochs: 7                # validation AUC levels off at ~840 steps (0.938) and validation BCE rises after it
  steps_per_epoch: 120     # every epoch draws 960 fresh crops (no repeats until all ~64k grasps are used)
  batch_size: 8
  lr: 0.001
  crop_px: 64
  closed_loop_counts: [5, 10, 15]
  closed_loop_scenes: 4
  accelerator: auto        # auto: a GPU where there is one, else the CPU; or cpu, gpu
  strategy: auto           # auto: one device; ddp: one per device (README: "Running the paper profile on a cluster")
  devices: 1               # per node: GPUs, or CPU processes
  num_nodes: 1
  seed: 0
  weight_decay: 1.0e-05
  max_labels_per_crop: 256
  val_fraction: 0.1
  augment: null            # null: rotation augmentation for the twins only
  num_workers: 0
  threads: 2

train_critic:
  epochs: 12               # validation AUC still creeps up at 2,400 steps (0.946); each epoch takes ~17 s
  steps_per_epoch: 200     # 3,200 fresh grasps per epoch
  batch_size: 16
  lr: 0.001
  crop_px: 48
  closed_loop_counts: [5, 10, 15]
  closed_loop_scenes: 0    # CriticNet has no closed-loop check
  accelerator: auto        # auto: a GPU where there is one, else the CPU; or cpu, gpu
  strategy: auto           # auto: one device; ddp: one per device (README: "Running the paper profile on a cluster")
  devices: 1               # per node: GPUs, or CPU processes
  num_nodes: 1
  seed: 0
  weight_decay: 1.0e-05
  max_labels_per_crop: 256
  val_fraction: 0.1
  augment: null            # null: rotation augmentation for the twins only
  num_workers: 0
  threads: 2

push:                      # step 2 (train_push) and the decision rule (evaluation)
  max: 5                   # pushes allowed per target before the grasp is forced (paper: 5); 0 = never push
  tau: 0.8                 # CriticNet score at which the policy grasps instead of pushing
  steps: 900               # bandit steps (paper: 2000); about 1 step/s on 2 cores
  epsilon_start: 0.5
  epsilon_end: 0.05
  epsilon_decay_steps: 600
  lr: 0.0001               # PushNet
  critic_lr: 1.0e-05       # CriticNet fine-tuning
  huber_delta: 1.0
  batch_size: 2
  replay_size: 500
  critic_batch_size: 8
  min_objects: 5
  max_objects: 15
  masks: sim               # sim (exact) or depth (depth-only segmenter)
  reach_m: 0.12
  eval_targets: 40         # held-out targets of the push-gain check (PushNet vs random vs no push)
  eval_objects: [10, 15]
  workers: 0               # the check's scenes run as tasks on the executor; 0 = all cores; results do not depend on it
  accelerator: auto
  twin_rotations: 6        # the non-equivariant twin learns from each push's 6 rotations (60 degrees apart)
  seed: 0
  threads: 2

baselines:                 # Xu et al. 2021 and Wang et al. 2022 in our simulator (epg/baselines; sources: docstrings)
  steps: 1500              # simulated actions per baseline, its three stages together
  grasp_fraction: 0.4      # grasp-only stage (Xu III-A), then the push stage (III-B), the rest alternates (III-C)
  push_fraction: 0.3
  alternate_every: 25
  gamma: 0.5               # Xu: VPG's discount
  lr: 0.0001               # Xu: Adam 1e-4, weight decay 2e-5
  weight_decay: 2.0e-05
  epsilon_start: 0.5       # Xu: 0.5 annealed to 0.1
  epsilon_end: 0.1
  grasp_q_threshold: 0.8   # grasp when the goal's best grasp Q reaches it (Xu: 1.8 of a maximum of 2; EPG: push.tau)
  push_gain_margin: 0.1    # push reward +0.5 when the goal's grasp Q rises by more (Xu Eq. 5)
  max_pushes: 5
  stale_actions: 10        # a new scene after 10 actions in a row that changed nothing (VPG)
  min_objects: 5
  max_objects: 15
  replay_size: 500
  mixed_push_steps: 150    # our bandit's steps against Wang's grasp module (EPG's own: push.steps, 900)
  seed: 0
  threads: 2

executor:                  # where collect and evaluation run tasks (epg/execution.py); results do not depend on it
  kind: pool               # pool: local processes; ray: Ray tasks (README: "Running the paper profile on a cluster")
  address: null            # e.g. auto or ray://head:10001; null: $RAY_ADDRESS, else a local Ray of `workers` CPUs
  max_retries: 3           # Ray: reruns of a task lost with its worker or node

evaluate:                  # the paper's simulated tasks (Tables I-III) with the trained policy; push.tau, push.max and
                           # push.reach_m come from the push section
  object_counts: [10, 15, 20, 25]
  seeds: 2                 # paper: 4
  targets_per_seed: 50     # rounds per seed = round(50 / objects), at least 1 (paper: 300)
  masks: [sim, depth]      # the goal task's mask sources: exact (main row), and the depth-only segmenter row
  objects: test            # test, train, or a folder of your own meshes (.obj/.stl) or URDFs
  clearing_max_failures: 5
  clearing_actions_per_object: 3
  constrained_cases: [1, 2, 3, 4, 5, 6, 7, 8]
  constrained_iterations: 10
  pictures: 4
  workers: 0               # 0 = all cores; the results do not depend on it
  seed: 0
