"""EPG's policy from its loaded nets, for a row of the methods registry (``epg.methods``)."""

from __future__ import annotations

from epg.action_space import ActionSpace
from epg.policy.decision import PushGraspPolicy


def need(nets: dict, role: str, method: str):
    """The net of ``role``, or an error naming the row that needs it."""
    if nets.get(role) is None:
        raise ValueError(f"row {method!r} needs the {role!r} checkpoint, which the evaluation was not given")
    return nets[role]


def epg_policy(config, nets: dict, space: ActionSpace, push_distance_m: float) -> PushGraspPolicy:
    """GraspNet proposes, CriticNet scores (against ``config.tau``), PushNet pushes (not needed without pushes)."""
    from epg.policy.grasp_module import EPGGraspModule

    m = config.method
    grasp = EPGGraspModule(need(nets, "graspnet", m), need(nets, "criticnet", m), space, nets["critic_crop_px"])
    pushnet = need(nets, "pushnet", m) if config.max_pushes > 0 else None
    return PushGraspPolicy(grasp, pushnet, space, push_distance_m, config.tau, config.max_pushes, config.reach_m)
