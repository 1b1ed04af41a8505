"""The baselines' rows' policies from their loaded nets (``epg.methods.baselines``).

The rule: EPG's (``epg.policy.decision``) where our PushNet pushes, Xu's (``QPushGraspPolicy``) where a baseline's
push net does; both grasp when the score reaches the row's threshold or after ``push.max`` pushes.
"""

from __future__ import annotations

from epg.action_space import ActionSpace
from epg.baselines.nets import BaselineNets
from epg.baselines.policy import QGraspModule, QPushGraspPolicy
from epg.policy.decision import PushGraspPolicy
from epg.policy.factory import need


def q_grasp_module(path: str, space: ActionSpace) -> QGraspModule:
    """A baseline checkpoint's grasp module (its grasp Q proposes and scores), as the push-gain check of the
    "Wang (grasp) + EPG (push)" row's PushNet loads it (``epg.evaluation.push_gain_tasks.CheckSetup.grasp_from``)."""
    return QGraspModule(BaselineNets.load(path), space)


def q_policy(config, nets: dict, space: ActionSpace, push_distance_m: float) -> QPushGraspPolicy:
    """Xu et al. 2021 / Wang et al. 2022: the baseline's grasp Q proposes and scores, its push Q pushes."""
    b = need(nets, config.method, config.method)
    pushes = b if config.max_pushes > 0 else None
    args = (QGraspModule(b, space), pushes, space, push_distance_m, config.tau, config.max_pushes, config.reach_m)
    if config.border_occupancy is not None:  # arranged scenes: the border-occupancy gate of their codes
        from epg.baselines.occupancy import BorderGatedPolicy

        return BorderGatedPolicy(*args, limit=config.border_occupancy)
    return QPushGraspPolicy(*args)


def wang_grasp_epg_push_policy(config, nets: dict, space: ActionSpace, push_distance_m: float) -> PushGraspPolicy:
    """Wang's grasp Q with our PushNet (trained by our bandit against that grasp module), under our rule."""
    grasp = QGraspModule(need(nets, "wang2022", config.method), space)
    push = need(nets, "pushnet", config.method) if config.max_pushes > 0 else None
    return PushGraspPolicy(grasp, push, space, push_distance_m, config.tau, config.max_pushes, config.reach_m)


def epg_grasp_wang_push_policy(config, nets: dict, space: ActionSpace, push_distance_m: float) -> QPushGraspPolicy:
    """Our GraspNet and CriticNet (``push.tau``) with Wang's push Q, under Xu's rule."""
    from epg.policy.grasp_module import EPGGraspModule

    m = config.method
    grasp = EPGGraspModule(need(nets, "graspnet", m), need(nets, "criticnet", m), space, nets["critic_crop_px"])
    push = need(nets, "wang2022", m) if config.max_pushes > 0 else None
    return QPushGraspPolicy(grasp, push, space, push_distance_m, config.tau, config.max_pushes, config.reach_m)
