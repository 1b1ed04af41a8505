"""The push-grasp decision rule (paper Sec. III-A and Fig. 2): grasp when the grasp looks good enough, else push.

At each step: the grasp module's best grasp on the target's mask (ours: GraspNet's best entry on the mask) and its
score (ours: CriticNet's); the policy grasps if the score is at least ``tau`` or the pushes so far reached
``max_pushes``; otherwise it pushes with PushNet's best candidate push (``epg.policy.pushing``). Where no push
candidate exists (nothing near the target to push), it grasps: a push through empty table cannot help.

The policy sees only a height map and a label image, never the simulator: ``python -m epg.act`` runs it on a
user's depth image and the evaluation tasks (``epg.evaluation.tasks``) in simulation.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import torch

from epg.action_space import ActionSpace
from epg.policy.grasp_module import GraspModule
from epg.policy.grasping import GraspChoice, best_grasp_in_mask
from epg.policy.pushing import PushChoice, choose_push, push_candidates, push_q_maps


@dataclass
class Decision:
    kind: str  # "grasp", "push" or "none" (the target has no mask: nothing to do)
    reason: str  # why: "score >= tau", "push limit", "no push candidate", "score < tau", "no mask"
    grasp: GraspChoice | None  # the best grasp on the target (None without a mask)
    score: float  # the grasp module's score of that grasp (0 without a mask)
    push: PushChoice | None = None  # the chosen push (kind "push" only)

    def as_dict(self) -> dict:
        """JSON-ready: the chosen action's pose and values, metres and radians in the action space's frame."""
        out = {"action": self.kind, "reason": self.reason, "grasp_score": self.score}
        chosen = self.push if self.kind == "push" else self.grasp
        if chosen is not None:
            d = asdict(chosen)
            out.update(x=d["x"], y=d["y"], theta=d["theta"], q=d["q"], index=list(d["index"]))
        return out


class PushGraspPolicy:
    """EPG's decision rule over a grasp module and PushNet (``pushnet=None``: never push)."""

    def __init__(self, grasp: GraspModule, pushnet: torch.nn.Module | None, space: ActionSpace,
                 push_distance_m: float, tau: float, max_pushes: int, reach_m: float = 0.12):
        if not 0.0 <= tau <= 1.0:
            raise ValueError(f"tau must be in [0, 1] (got {tau})")
        if max_pushes < 0:
            raise ValueError(f"max_pushes must be >= 0 (got {max_pushes})")
        self.grasp, self.pushnet, self.space = grasp, pushnet, space
        self.push_distance_m, self.tau, self.max_pushes, self.reach_m = push_distance_m, tau, max_pushes, reach_m

    def decide(self, height: np.ndarray, labels: np.ndarray, target: int, pushes_done: int = 0,
               exclude: set | frozenset = frozenset()) -> Decision:
        """The next action for the target (id ``target`` in ``labels``) after ``pushes_done`` pushes on it.

        ``exclude``: push-map indices (channel, row, col) not to choose, e.g. pushes that were just tried on this
        very scene and changed nothing (the rule is deterministic and would otherwise repeat them to the limit).
        """
        choice = self.grasp.propose(height, labels, target) if target else None
        if choice is None:
            return Decision("none", "no mask", None, 0.0)
        score = self.grasp.score(height, labels, target, choice)
        if score >= self.tau:
            return Decision("grasp", "score >= tau", choice, score)
        if self.pushnet is None or pushes_done >= self.max_pushes:
            return Decision("grasp", "push limit", choice, score)
        cands = push_candidates(height, labels == target, self.space, self.push_distance_m, reach_m=self.reach_m,
                                exclude=exclude)
        if not cands.any():
            return Decision("grasp", "no push candidate", choice, score)
        q = push_q_maps(self.pushnet, height, labels, target)
        # epsilon 0: always the best candidate under q (the rng is drawn once, and that draw cannot change the choice)
        push = choose_push(q, cands, self.space, 0.0, np.random.default_rng(0))
        return Decision("push", "score < tau", choice, score, push)

    def best_target(self, height: np.ndarray, labels: np.ndarray, min_area_px: int = 1) -> int:
        """Clutter clearing's target (paper Sec. IV-C): see ``best_target``."""
        return best_target(self.grasp, self.space, height, labels, min_area_px)


def best_target(grasp: GraspModule, space: ActionSpace, height: np.ndarray, labels: np.ndarray,
                min_area_px: int = 1) -> int:
    """Clutter clearing's target (paper Sec. IV-C): the mask whose best grasp on the grasp module's scene map
    (``GraspModule.scene_grasp_map``) has the highest value, the lower id on a tie; 0 if no mask has at least
    ``min_area_px`` pixels (or none has a value above -inf)."""
    ids, counts = np.unique(labels[labels > 0], return_counts=True)
    ids = ids[counts >= min_area_px]
    if not len(ids):
        return 0
    q = grasp.scene_grasp_map(height, labels)
    best, best_q = 0, -np.inf
    for k in ids:
        c = best_grasp_in_mask(q, labels == k, space)
        if c is not None and c.q > best_q:
            best, best_q = int(k), c.q
    return best
