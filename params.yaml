# All settings of the pipeline. `profile` picks a size: default (plain `dvc repro`, about an hour on 2 cores),
# smoke (the whole pipeline in minutes: `dvc exp run -S profile=smoke`), paper (the paper's sizes, for a GPU
# machine or a cluster: `dvc exp run -S profile=paper`). A profile overrides only the keys it lists below.
profile: default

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
  image_size: 128          # must equal sim.image_size

train_grasp:
  epochs: 6
  steps_per_epoch: 120     # validation AUC levels off after about 700 steps at this data size
  batch_size: 8
  lr: 0.001
  crop_px: 64
  closed_loop_counts: [5, 10, 15]
  closed_loop_scenes: 4
  seed: 0

train_critic:
  epochs: 8
  steps_per_epoch: 200
  batch_size: 16
  lr: 0.001
  crop_px: 48
  closed_loop_scenes: 0
  seed: 0

profiles:
  smoke:
    sim:
      image_size: 64
    collect:
      n_scenes: 6
      max_objects: 6
      grasps_per_mask: 8
      commit_every: 2
    model:
      image_size: 64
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
  paper:
    collect:
      n_scenes: 270          # x 3 observations x ~7.4 masks x 600 grasps = ~3.6M labels (paper)
      grasps_per_mask: 600
      observations_per_scene: 3
      rgb: true
    train_grasp:
      epochs: 30             # paper: 30 epochs over the whole store
      steps_per_epoch: 0     # 0 = one pass over the training observations
      batch_size: 32
      crop_px: 0
      closed_loop_scenes: 25
      threads: 16
    train_critic:
      epochs: 15             # paper: 15 epochs
      steps_per_epoch: 0
      batch_size: 128
      crop_px: 0
      threads: 16
