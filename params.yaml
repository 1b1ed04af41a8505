# All settings of the pipeline. `profile` picks a size: default (plain `dvc repro`, about an hour on 2 cores),
# smoke (the whole pipeline in minutes: `dvc exp run -S profile=smoke`), paper (the paper's sizes, for a cluster:
# `dvc exp run -S profile=paper`). A profile overrides only the keys it lists under `profiles:`.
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

profiles:
  smoke:
    sim:
      image_size: 64
    collect:
      n_scenes: 6
      max_objects: 6
      grasps_per_mask: 8
      commit_every: 2
  paper:
    collect:
      n_scenes: 500          # x ~2.4 observations x ~8.5 masks x 600 grasps = ~3.6M labels (paper)
      grasps_per_mask: 600
      observations_per_scene: 3
      rgb: true
