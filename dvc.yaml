stages:
  collect:
    cmd: python -m pipeline.collect --out data/grasps.zarr --report reports/collect
    deps:
      - pipeline/collect.py
      - pipeline/params.py
      - pipeline/common.py
      - epg/settings.py
      - epg/execution.py
      - epg/sim
      - epg/data
      - epg/report/data_report.py
      - epg/report/draw.py
      - epg/action_space.py
      - epg/gripper_geometry.py
      - epg/tracking.py
    params:  # executor is left out: the store does not depend on it (nor on collect.workers)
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
      - epg/execution.py
      - epg/evaluation/push_gain_tasks.py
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
    params:  # every push key but tau (only the decision rule reads it) and workers; executor is left out too: the
      # results do not depend on where the check runs (change them and rerun with `dvc repro -f` to use them)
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
      - push.twin_rotations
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

  train_grasp_twin:  # Table I's non-equivariant row: train_grasp with model.equivariant=false
    cmd: python -m pipeline.variant --method epg_non_equi --set model.equivariant=false -- pipeline.train_grasp --store data/grasps.zarr --out data/models/twins/graspnet.pt --reports reports/twins/train_grasp
    deps:
      - pipeline/variant.py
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
      - data/models/twins/graspnet.pt
      - reports/twins/train_grasp/settings.json:
          cache: false
      - reports/twins/train_grasp/params.yaml:
          cache: false
      - reports/twins/train_grasp/curve.png:
          cache: false
    metrics:
      - reports/twins/train_grasp/metrics.json:
          cache: false
    plots:
      - reports/twins/train_grasp/curve.csv:
          cache: false

  train_critic_twin:  # Table I's non-equivariant row: train_critic with model.equivariant=false
    cmd: python -m pipeline.variant --method epg_non_equi --set model.equivariant=false -- pipeline.train_critic --store data/grasps.zarr --out data/models/twins/criticnet.pt --reports reports/twins/train_critic
    deps:
      - pipeline/variant.py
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
      - data/models/twins/criticnet.pt
      - reports/twins/train_critic/settings.json:
          cache: false
      - reports/twins/train_critic/params.yaml:
          cache: false
      - reports/twins/train_critic/calibration.json:
          cache: false
      - reports/twins/train_critic/calibration.png:
          cache: false
      - reports/twins/train_critic/curve.png:
          cache: false
    metrics:
      - reports/twins/train_critic/metrics.json:
          cache: false
    plots:
      - reports/twins/train_critic/curve.csv:
          cache: false

  train_push_twin:  # Table I's non-equivariant row: train_push with model.equivariant=false
    cmd: python -m pipeline.variant --method epg_non_equi --set model.equivariant=false -- pipeline.train_push --graspnet data/models/twins/graspnet.pt --criticnet data/models/twins/criticnet.pt --out data/models/twins/pushnet.pt --critic-out data/models/twins/criticnet_finetuned.pt --reports reports/twins/train_push
    deps:
      - pipeline/variant.py
      - pipeline/train_push.py
      - pipeline/params.py
      - pipeline/common.py
      - epg/settings.py
      - epg/execution.py
      - epg/evaluation/push_gain_tasks.py
      - data/models/twins/graspnet.pt
      - data/models/twins/criticnet.pt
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
    params:  # every push key but tau (only the decision rule reads it) and workers; executor is left out too: the
      # results do not depend on where the check runs (change them and rerun with `dvc repro -f` to use them)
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
      - push.twin_rotations
    outs:
      - data/models/twins/pushnet.pt
      - data/models/twins/criticnet_finetuned.pt
      - reports/twins/train_push/settings.json:
          cache: false
      - reports/twins/train_push/params.yaml:
          cache: false
      - reports/twins/train_push/push_gain.json:
          cache: false
      - reports/twins/train_push/curve.png:
          cache: false
      - reports/twins/train_push/episodes:
          cache: false
    metrics:
      - reports/twins/train_push/metrics.json:
          cache: false
    plots:
      - reports/twins/train_push/curve.csv:
          cache: false


  train_baseline:  # Xu et al. 2021 and Wang et al. 2022, trained in our simulator (epg/baselines/train.py)
    foreach: [xu2021, wang2022]
    do:
      cmd: python -m pipeline.train_baseline --method ${item} --out data/models/baselines/${item}.pt --reports reports/baselines/${item}
      deps:
        - pipeline/train_baseline.py
        - pipeline/params.py
        - pipeline/common.py
        - epg/settings.py
        - epg/baselines/network.py
        - epg/baselines/nets.py
        - epg/baselines/settings.py
        - epg/baselines/train.py
        - epg/train/fit.py
        - epg/train/push_settings.py
        - epg/sim
        - epg/policy
        - epg/action_space.py
        - epg/gripper_geometry.py
        - epg/models/configuration.py
        - epg/report/baseline_curves.py
        - epg/tracking.py
      params:
        - sim
        - push.reach_m
        - baselines.steps
        - baselines.grasp_fraction
        - baselines.push_fraction
        - baselines.alternate_every
        - baselines.gamma
        - baselines.lr
        - baselines.weight_decay
        - baselines.epsilon_start
        - baselines.epsilon_end
        - baselines.grasp_q_threshold
        - baselines.push_gain_margin
        - baselines.max_pushes
        - baselines.stale_actions
        - baselines.min_objects
        - baselines.max_objects
        - baselines.replay_size
        - baselines.seed
        - baselines.threads
      outs:
        - data/models/baselines/${item}.pt
        - reports/baselines/${item}/settings.json:
            cache: false
        - reports/baselines/${item}/curve.png:
            cache: false
      metrics:
        - reports/baselines/${item}/metrics.json:
            cache: false
      plots:
        - reports/baselines/${item}/curve.csv:
            cache: false

  train_push_wang_grasp:  # Table I's "Wang (grasp) + ours (push)": our bandit against Wang's grasp module
    cmd: python -m pipeline.train_push_baseline_grasp --grasp data/models/baselines/wang2022.pt --out data/models/baselines/pushnet_wang_grasp.pt --reports reports/baselines/pushnet_wang_grasp
    deps:
      - pipeline/train_push_baseline_grasp.py
      - pipeline/train_push.py
      - pipeline/params.py
      - pipeline/common.py
      - epg/settings.py
      - data/models/baselines/wang2022.pt
      - epg/baselines/network.py
      - epg/baselines/nets.py
      - epg/baselines/policy.py
      - epg/baselines/settings.py
      - epg/sim
      - epg/models
      - epg/policy
      - epg/action_space.py
      - epg/train/push_learner.py
      - epg/train/push_settings.py
      - epg/train/push_train.py
      - epg/train/fit.py
      - epg/report/push_curves.py
      - epg/tracking.py
    params:
      - sim
      - model
      - baselines.mixed_push_steps
      - push.max
      - push.epsilon_start
      - push.epsilon_end
      - push.epsilon_decay_steps
      - push.lr
      - push.huber_delta
      - push.batch_size
      - push.replay_size
      - push.min_objects
      - push.max_objects
      - push.masks
      - push.reach_m
      - push.seed
      - push.threads
      - push.twin_rotations
    outs:
      - data/models/baselines/pushnet_wang_grasp.pt
      - reports/baselines/pushnet_wang_grasp/settings.json:
          cache: false
      - reports/baselines/pushnet_wang_grasp/curve.png:
          cache: false
    metrics:
      - reports/baselines/pushnet_wang_grasp/metrics.json:
          cache: false
    plots:
      - reports/baselines/pushnet_wang_grasp/curve.csv:
          cache: false

  evaluate_rows_goal:  # the other rows of the goal task, a stage each (epg/baselines/rows.py)
    foreach:
      xu2021: {m1: data/models/baselines/xu2021.pt, m2: data/models/baselines/xu2021.pt, m3: data/models/baselines/xu2021.pt, args: "--baseline xu2021=data/models/baselines/xu2021.pt"}
      wang2022: {m1: data/models/baselines/wang2022.pt, m2: data/models/baselines/wang2022.pt, m3: data/models/baselines/wang2022.pt, args: "--baseline wang2022=data/models/baselines/wang2022.pt"}
      wang_grasp_epg_push: {m1: data/models/baselines/wang2022.pt, m2: data/models/baselines/pushnet_wang_grasp.pt, m3: data/models/baselines/pushnet_wang_grasp.pt, args: "--baseline wang2022=data/models/baselines/wang2022.pt --baseline pushnet_wang_grasp=data/models/baselines/pushnet_wang_grasp.pt"}
      epg_grasp_wang_push: {m1: data/models/baselines/wang2022.pt, m2: data/models/graspnet.pt, m3: data/models/criticnet_finetuned.pt, args: "--baseline wang2022=data/models/baselines/wang2022.pt"}
      epg_non_equi: {m1: data/models/twins/graspnet.pt, m2: data/models/twins/criticnet_finetuned.pt, m3: data/models/twins/pushnet.pt, args: "--graspnet data/models/twins/graspnet.pt --criticnet data/models/twins/criticnet_finetuned.pt --pushnet data/models/twins/pushnet.pt"}
    do:
      cmd: python -m pipeline.evaluate --task goal --method ${key} ${item.args} --out reports/evaluate/${key}/goal
      deps:
        - ${item.m1}
        - ${item.m2}
        - ${item.m3}
        - pipeline/evaluate.py
        - pipeline/params.py
        - pipeline/common.py
        - epg/settings.py
        - epg/execution.py
        - epg/baselines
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
      params:  # as evaluate_goal, and the baselines' grasp threshold; evaluate.workers and executor are left out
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
        - baselines.grasp_q_threshold
      outs:
        - reports/evaluate/${key}/goal/results.json:
            cache: false
        - reports/evaluate/${key}/goal/table.csv:
            cache: false
        - reports/evaluate/${key}/goal/pictures:
            cache: false
      metrics:
        - reports/evaluate/${key}/goal/metrics.json:
            cache: false

  evaluate_rows_clearing:  # the other rows of the clearing task, a stage each (epg/baselines/rows.py)
    foreach:
      xu2021: {m1: data/models/baselines/xu2021.pt, m2: data/models/baselines/xu2021.pt, m3: data/models/baselines/xu2021.pt, args: "--baseline xu2021=data/models/baselines/xu2021.pt"}
      wang2022: {m1: data/models/baselines/wang2022.pt, m2: data/models/baselines/wang2022.pt, m3: data/models/baselines/wang2022.pt, args: "--baseline wang2022=data/models/baselines/wang2022.pt"}
    do:
      cmd: python -m pipeline.evaluate --task clearing --method ${key} ${item.args} --out reports/evaluate/${key}/clearing
      deps:
        - ${item.m1}
        - ${item.m2}
        - ${item.m3}
        - pipeline/evaluate.py
        - pipeline/params.py
        - pipeline/common.py
        - epg/settings.py
        - epg/execution.py
        - epg/baselines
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
      params:  # as evaluate_clearing, and the baselines' grasp threshold; evaluate.workers and executor are left out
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
        - baselines.grasp_q_threshold
      outs:
        - reports/evaluate/${key}/clearing/results.json:
            cache: false
        - reports/evaluate/${key}/clearing/table.csv:
            cache: false
        - reports/evaluate/${key}/clearing/pictures:
            cache: false
      metrics:
        - reports/evaluate/${key}/clearing/metrics.json:
            cache: false

  evaluate_rows_constrained:  # the other rows of the constrained task, a stage each (epg/baselines/rows.py)
    foreach:
      xu2021: {m1: data/models/baselines/xu2021.pt, m2: data/models/baselines/xu2021.pt, m3: data/models/baselines/xu2021.pt, args: "--baseline xu2021=data/models/baselines/xu2021.pt"}
      wang2022: {m1: data/models/baselines/wang2022.pt, m2: data/models/baselines/wang2022.pt, m3: data/models/baselines/wang2022.pt, args: "--baseline wang2022=data/models/baselines/wang2022.pt"}
    do:
      cmd: python -m pipeline.evaluate --task constrained --method ${key} ${item.args} --out reports/evaluate/${key}/constrained
      deps:
        - ${item.m1}
        - ${item.m2}
        - ${item.m3}
        - pipeline/evaluate.py
        - pipeline/params.py
        - pipeline/common.py
        - epg/settings.py
        - epg/execution.py
        - epg/baselines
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
      params:  # as evaluate_constrained, and the baselines' grasp threshold; evaluate.workers and executor are left out
        - sim
        - train_critic.crop_px
        - push.max
        - push.tau
        - push.reach_m
        - evaluate.masks
        - evaluate.constrained_cases
        - evaluate.constrained_iterations
        - evaluate.pictures
        - baselines.grasp_q_threshold
      outs:
        - reports/evaluate/${key}/constrained/results.json:
            cache: false
        - reports/evaluate/${key}/constrained/table.csv:
            cache: false
        - reports/evaluate/${key}/constrained/pictures:
            cache: false
      metrics:
        - reports/evaluate/${key}/constrained/metrics.json:
            cache: false

  evaluate_goal:
    cmd: python -m pipeline.evaluate --task goal --out reports/evaluate/goal
    deps:
      - pipeline/evaluate.py
      - pipeline/params.py
      - pipeline/common.py
      - epg/settings.py
      - epg/execution.py
      - epg/baselines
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
    params:  # evaluate.workers and executor are left out: the results do not depend on them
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
      - epg/execution.py
      - epg/baselines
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
    params:  # evaluate.workers and executor are left out: the results do not depend on them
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
      - epg/execution.py
      - epg/baselines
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
    params:  # evaluate.workers and executor are left out: the results do not depend on them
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
      - epg/baselines/rows.py
      - epg/evaluation/results.py
      - epg/evaluation/push_gain.py
      - reports/evaluate/xu2021/goal/results.json
      - reports/evaluate/xu2021/clearing/results.json
      - reports/evaluate/xu2021/constrained/results.json
      - reports/evaluate/wang2022/goal/results.json
      - reports/evaluate/wang2022/clearing/results.json
      - reports/evaluate/wang2022/constrained/results.json
      - reports/evaluate/wang_grasp_epg_push/goal/results.json
      - reports/evaluate/epg_grasp_wang_push/goal/results.json
      - reports/evaluate/epg_non_equi/goal/results.json
      - reports/baselines/xu2021/metrics.json
      - reports/baselines/wang2022/metrics.json
      - reports/baselines/pushnet_wang_grasp/metrics.json
      - reports/twins/train_grasp/metrics.json
      - reports/twins/train_critic/metrics.json
      - reports/twins/train_push/metrics.json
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
  - Baselines' training (goal grasp success, reward):
      x: step
      y:
        reports/baselines/xu2021/curve.csv: [success, reward]
        reports/baselines/wang2022/curve.csv: [success, reward]
  - Push gain (GSR with pushes minus without, as a fraction):
      template: bar_horizontal
      x: gain
      y:
        reports/figures/push_gain.csv: row
