stages:
  collect:
    cmd: python -m pipeline.collect --out data/grasps.zarr --report reports/collect
    deps:
      - pipeline/collect.py
      - pipeline/params.py
      - pipeline/common.py
      - epg/settings.py
      - epg/sim
      - epg/data
      - epg/report/data_report.py
      - epg/report/draw.py
      - epg/action_space.py
      - epg/gripper_geometry.py
      - epg/tracking.py
    params:
      - sim
      - collect
    outs:
      - data/grasps.zarr:
          persist: true    # so that a killed run resumes; the store restarts itself when settings or code change
      - reports/collect/README.md:
          cache: false
      - reports/collect/positive_rates.json:
          cache: false
      - reports/collect/pictures:
          cache: false
    metrics:
      - reports/collect/metrics.json:
          cache: false

  train_grasp:
    cmd: python -m pipeline.train_grasp --store data/grasps.zarr --out data/models/graspnet.pt --reports reports/train_grasp
    deps:
      - pipeline/train_grasp.py
      - pipeline/params.py
      - pipeline/common.py
      - epg/settings.py
      - data/grasps.zarr
      - epg/sim
      - epg/models
      - epg/action_space.py
      - epg/gripper_geometry.py
      - epg/data/store.py
      - epg/train/datasets.py
      - epg/train/datamodule.py
      - epg/train/fit.py
      - epg/train/metrics.py
      - epg/train/modules.py
      - epg/train/sampling.py
      - epg/train/settings.py
      - epg/devices.py
      - epg/tracking.py
      - epg/evaluation/closed_loop.py
      - epg/policy/grasping.py
      - epg/report/curves.py
    params:
      - sim
      - model
      - train_grasp
    outs:
      - data/models/graspnet.pt
      - reports/train_grasp/settings.json:
          cache: false
      - reports/train_grasp/curve.png:
          cache: false
    metrics:
      - reports/train_grasp/metrics.json:
          cache: false
    plots:
      - reports/train_grasp/curve.csv:
          cache: false

  train_critic:
    cmd: python -m pipeline.train_critic --store data/grasps.zarr --out data/models/criticnet.pt --reports reports/train_critic
    deps:
      - pipeline/train_critic.py
      - pipeline/params.py
      - pipeline/common.py
      - epg/settings.py
      - data/grasps.zarr
      - epg/models
      - epg/action_space.py
      - epg/gripper_geometry.py
      - epg/data/store.py
      - epg/sim/config.py
      - epg/train/datasets.py
      - epg/train/datamodule.py
      - epg/train/fit.py
      - epg/train/metrics.py
      - epg/train/modules.py
      - epg/train/sampling.py
      - epg/train/settings.py
      - epg/devices.py
      - epg/tracking.py
      - epg/report/curves.py
    params:
      - sim.image_size
      - model
      - train_critic
    outs:
      - data/models/criticnet.pt
      - reports/train_critic/settings.json:
          cache: false
      - reports/train_critic/calibration.json:
          cache: false
      - reports/train_critic/calibration.png:
          cache: false
      - reports/train_critic/curve.png:
          cache: false
    metrics:
      - reports/train_critic/metrics.json:
          cache: false
    plots:
      - reports/train_critic/curve.csv:
          cache: false

  train_push:
    cmd: python -m pipeline.train_push --graspnet data/models/graspnet.pt --criticnet data/models/criticnet.pt --out data/models/pushnet.pt --critic-out data/models/criticnet_finetuned.pt --reports reports/train_push
    deps:
      - pipeline/train_push.py
      - pipeline/params.py
      - pipeline/common.py
      - epg/settings.py
      - data/models/graspnet.pt
      - data/models/criticnet.pt
      - epg/sim
      - epg/models
      - epg/policy
      - epg/action_space.py
      - epg/gripper_geometry.py
      - epg/train/settings.py
      - epg/report/curves.py
      - epg/policy/episodes.py
      - epg/train/push_learner.py
      - epg/train/push_settings.py
      - epg/train/push_train.py
      - epg/train/fit.py
      - epg/evaluation/push_gain.py
      - epg/devices.py
      - epg/tracking.py
      - epg/report/push_curves.py
      - epg/report/draw.py
      - epg/report/episodes.py
    params:  # every push key but tau, which only the decision rule (evaluation) reads
      - sim
      - model
      - train_critic.crop_px
      - push.max
      - push.steps
      - push.epsilon_start
      - push.epsilon_end
      - push.epsilon_decay_steps
      - push.lr
      - push.critic_lr
      - push.huber_delta
      - push.batch_size
      - push.replay_size
      - push.critic_batch_size
      - push.min_objects
      - push.max_objects
      - push.masks
      - push.reach_m
      - push.eval_targets
      - push.eval_objects
      - push.seed
      - push.threads
      - push.accelerator
    outs:
      - data/models/pushnet.pt
      - data/models/criticnet_finetuned.pt
      - reports/train_push/settings.json:
          cache: false
      - reports/train_push/push_gain.json:
          cache: false
      - reports/train_push/curve.png:
          cache: false
      - reports/train_push/episodes:
          cache: false
    metrics:
      - reports/train_push/metrics.json:
          cache: false
    plots:
      - reports/train_push/curve.csv:
          cache: false

  evaluate_goal:
    cmd: python -m pipeline.evaluate --task goal --out reports/evaluate/goal
    deps:
      - pipeline/evaluate.py
      - pipeline/params.py
      - pipeline/common.py
      - epg/settings.py
      - data/models/graspnet.pt
      - data/models/criticnet_finetuned.pt
      - data/models/pushnet.pt
      - epg/sim
      - epg/models
      - epg/policy
      - epg/evaluation
      - epg/action_space.py
      - epg/gripper_geometry.py
      - epg/train/push_settings.py
      - epg/train/settings.py
      - epg/report/draw.py
      - epg/report/episodes.py
      - epg/devices.py
      - epg/tracking.py
    params:  # evaluate.workers is left out: the results do not depend on it
      - sim
      - train_critic.crop_px
      - push.max
      - push.tau
      - push.reach_m
      - evaluate.object_counts
      - evaluate.seeds
      - evaluate.targets_per_seed
      - evaluate.masks
      - evaluate.objects
      - evaluate.pictures
      - evaluate.seed
    outs:
      - reports/evaluate/goal/results.json:
          cache: false
      - reports/evaluate/goal/table.csv:
          cache: false
      - reports/evaluate/goal/pictures:
          cache: false
    metrics:
      - reports/evaluate/goal/metrics.json:
          cache: false

  evaluate_clearing:
    cmd: python -m pipeline.evaluate --task clearing --out reports/evaluate/clearing
    deps:
      - pipeline/evaluate.py
      - pipeline/params.py
      - pipeline/common.py
      - epg/settings.py
      - data/models/graspnet.pt
      - data/models/criticnet_finetuned.pt
      - data/models/pushnet.pt
      - epg/sim
      - epg/models
      - epg/policy
      - epg/evaluation
      - epg/action_space.py
      - epg/gripper_geometry.py
      - epg/train/push_settings.py
      - epg/train/settings.py
      - epg/report/draw.py
      - epg/report/episodes.py
      - epg/devices.py
      - epg/tracking.py
    params:  # evaluate.workers is left out: the results do not depend on it
      - sim
      - train_critic.crop_px
      - push.max
      - push.tau
      - push.reach_m
      - evaluate.object_counts
      - evaluate.seeds
      - evaluate.targets_per_seed
      - evaluate.masks
      - evaluate.objects
      - evaluate.clearing_max_failures
      - evaluate.clearing_actions_per_object
      - evaluate.seed
    outs:
      - reports/evaluate/clearing/results.json:
          cache: false
      - reports/evaluate/clearing/table.csv:
          cache: false
      - reports/evaluate/clearing/pictures:
          cache: false
    metrics:
      - reports/evaluate/clearing/metrics.json:
          cache: false

  evaluate_constrained:
    cmd: python -m pipeline.evaluate --task constrained --out reports/evaluate/constrained
    deps:
      - pipeline/evaluate.py
      - pipeline/params.py
      - pipeline/common.py
      - epg/settings.py
      - data/models/graspnet.pt
      - data/models/criticnet_finetuned.pt
      - data/models/pushnet.pt
      - epg/sim
      - epg/models
      - epg/policy
      - epg/evaluation
      - epg/action_space.py
      - epg/gripper_geometry.py
      - epg/train/push_settings.py
      - epg/train/settings.py
      - epg/report/draw.py
      - epg/report/episodes.py
      - epg/devices.py
      - epg/tracking.py
    params:  # evaluate.workers is left out: the results do not depend on it
      - sim
      - train_critic.crop_px
      - push.max
      - push.tau
      - push.reach_m
      - evaluate.masks
      - evaluate.constrained_cases
      - evaluate.constrained_iterations
      - evaluate.pictures
    outs:
      - reports/evaluate/constrained/results.json:
          cache: false
      - reports/evaluate/constrained/table.csv:
          cache: false
      - reports/evaluate/constrained/pictures:
          cache: false
    metrics:
      - reports/evaluate/constrained/metrics.json:
          cache: false

  report:
    cmd: python -m pipeline.report --reports reports
    deps:
      - pipeline/report.py
      - pipeline/common.py
      - epg/report/evaluation.py
      - reports/evaluate/goal/results.json
      - reports/evaluate/clearing/results.json
      - reports/evaluate/constrained/results.json
      - reports/collect/metrics.json
      - reports/train_grasp/metrics.json
      - reports/train_critic/metrics.json
      - reports/train_push/metrics.json
    outs:
      - reports/README.md:
          cache: false
      - reports/figures:
          cache: false

plots:
  - GraspNet learning curve:
      x: step
      y:
        reports/train_grasp/curve.csv: [train_loss, val_bce, val_auc]
  - CriticNet learning curve:
      x: step
      y:
        reports/train_critic/curve.csv: [train_loss, val_mse, val_auc]
  - PushNet bandit training:
      x: step
      y:
        reports/train_push/curve.csv: [reward, success_after, push_loss, critic_mse]
  - Push gain (GSR with pushes minus without, as a fraction):
      template: bar_horizontal
      x: gain
      y:
        reports/figures/push_gain.csv: objects
