# @package _global_
# The paper's data sizes and training (Sec. IV-A), for a GPU machine or a cluster: `dvc exp run -S profile=paper`.
profile: paper
collect:
  n_scenes: 270          # x 3 observations x ~7.4 masks x 600 grasps = ~3.6M labels (paper)
  grasps_per_mask: 600
  observations_per_scene: 3
  rgb: true
train_grasp:
  epochs: 30             # paper: 30 epochs over the whole store
  patience: 0            # and no early stopping
  steps_per_epoch: 0     # 0 = one pass over the training data per epoch, a fresh permutation each time
  batch_size: 32
  crop_px: 0
  max_labels_per_crop: 8192  # whole images: every labelled entry of an observation (~4,400 at 600 per mask)
  closed_loop_scenes: 25
  threads: 16
train_critic:
  epochs: 15             # paper: 15 epochs
  patience: 0
  steps_per_epoch: 0
  batch_size: 128
  crop_px: 0
  threads: 16
push:
  steps: 2000            # paper: 2000 PushNet steps, CriticNet fine-tuned for as many
  epsilon_decay_steps: 1500
  batch_size: 8
  twin_batch_size: 32    # 4x the C6 PushNet's, as in the default profile (not measured at this size)
  critic_batch_size: 32
  eval_targets: 300
  eval_objects: [10, 15, 20, 25]
  twin_rotations: 6      # the twin learns from each push's C6 orbit
  threads: 16
baselines:
  steps: 6000           # Xu: ~1500 episodes in stages 1-2, then 500 push + 1000 grasp episodes alternating
  mixed_push_steps: 2000 # as EPG's push.steps
  warm_start_steps: 2000
  threads: 16
evaluate:
  seeds: 4               # paper: 4 seeds x round(300 / objects) rounds per object count
  targets_per_seed: 300
