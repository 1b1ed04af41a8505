# Every setting of the pipeline, before a size is chosen. This folder is a Hydra config (dvc config hydra.*):
# `dvc exp run -S profile=smoke` composes it with profile/smoke.yaml into params.yaml, then applies any other
# -S overrides on top, so an explicit `-S key=value` always wins over the profile. Plain `dvc repro` reads
# params.yaml as it stands: the default composition, committed (`python -m pipeline.compose` rewrites it; a test
# checks that the two agree). Edit settings here, not in params.yaml.
defaults:
  - _self_
  - profile: default       # default (plain `dvc repro`), smoke, paper: the files in profile/

sim:
  image_size: 128          # 3.125 mm per pixel over the 0.4 m workspace
  workspace_m: 0.4
  push_distance_m: 0.10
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
  workers: 0               # 0 = all cores; the store does not depend on it
  commit_every: 4
  rgb: false
  seed: 0

model:
  equivariant: true        # false: the non-equivariant twins, trained with rotation augmentation (ablation)
                           # (the nets' image size is sim.image_size)

train_grasp:
  epochs: 10
  steps_per_epoch: 120     # every epoch draws 960 fresh crops (no repeats until all ~64k grasps are used)
  batch_size: 8
  lr: 0.001
  crop_px: 64
  closed_loop_counts: [5, 10, 15]
  closed_loop_scenes: 4
  accelerator: auto       # auto: a GPU where there is one, else the CPU; or cpu, gpu
  seed: 0

train_critic:
  epochs: 12
  steps_per_epoch: 200     # 3,200 fresh grasps per epoch
  batch_size: 16
  lr: 0.001
  crop_px: 48
  closed_loop_scenes: 0
  accelerator: auto
  seed: 0


push:                      # step 2 (train_push) and the decision rule (evaluation)
  max: 5                   # pushes allowed per target before the grasp is forced (paper: 5); 0 = never push
  tau: 0.8                 # CriticNet score at which the policy grasps instead of pushing
  steps: 600               # bandit steps (paper: 2000)
  epsilon_start: 0.5
  epsilon_end: 0.05
  epsilon_decay_steps: 400
  lr: 0.0001               # PushNet
  critic_lr: 0.00001       # CriticNet fine-tuning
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
  accelerator: auto
  seed: 0
