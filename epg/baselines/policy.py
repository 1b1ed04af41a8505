"""The baselines behind the project's grasp and push interfaces: a grasp module (for the Grasp Imagination Module
and for our decision rule) and a policy with the ``decide`` / ``best_target`` of ``epg.policy.decision``, so that
every row of the paper's tables runs through the same evaluation loop.

- ``QGraspModule``: the baseline's grasp net proposes the best grasp on the target's mask; its Q value (clipped
  to [0, 1]) is the score.
- ``QPushGraspPolicy``: Xu et al. 2021's rule (Sec. III-B, IV), which Wang et al. 2022 keeps and which is EPG's
  (``PushGraspPolicy``, with the baseline's push net behind PushNet's call): grasp when the best grasp on the goal
  scores at least the threshold, or after ``max_pushes`` pushes; else the push net's best push.
  With ``EPGGraspModule`` as the grasp module it is the "Wang (push) + ours (grasp)" row.
"""

from __future__ import annotations

import hashlib

import numpy as np
import torch

from epg.action_space import ActionSpace
from epg.baselines.nets import BaselineNets
from epg.policy.decision import PushGraspPolicy
from epg.policy.grasp_module import GraspModule
from epg.policy.grasping import GraspChoice, best_grasp_in_mask


def _key(*arrays: np.ndarray) -> bytes:
    d = hashlib.blake2b(digest_size=16)
    for a in arrays:
        d.update(np.ascontiguousarray(a).tobytes())
    return d.digest()


class QGraspModule:
    """A baseline's grasp net as a ``GraspModule``: best Q on the target's mask; the score is Q clipped to [0, 1]
    (the grasp reward is 1, so Q estimates the chance that the grasp lifts the goal)."""

    def __init__(self, nets: BaselineNets, space: ActionSpace):
        self.nets, self.space = nets, space
        self._cache: tuple[bytes, np.ndarray] | None = None

    def grasp_maps(self, height: np.ndarray, goal: np.ndarray) -> np.ndarray:
        # the goal-agnostic nets (Wang) give one map per scene: clearing asks for every mask of the same scene
        key = _key(height, goal) if self.nets.goal_input else _key(height)
        if self._cache is None or self._cache[0] != key:
            self._cache = (key, self.nets.grasp_maps(height, goal, self.space))
        return self._cache[1]

    def propose(self, height: np.ndarray, labels: np.ndarray, target: int) -> GraspChoice | None:
        mask = labels == target
        if not mask.any():
            return None
        return best_grasp_in_mask(self.grasp_maps(height, mask), mask, self.space)

    def score(self, height: np.ndarray, labels: np.ndarray, target: int, choice: GraspChoice) -> float:
        return float(np.clip(choice.q, 0.0, 1.0))

    def scene_grasp_map(self, height: np.ndarray, labels: np.ndarray) -> np.ndarray:
        # clearing's target: for the goal-conditioned nets all objects together are the goal (one map per scene,
        # as for the goal-agnostic ones)
        return self.grasp_maps(height, labels > 0)


class BaselinePushNet(torch.nn.Module):
    """A baseline's push Q-network behind PushNet's call (height, target mask, labels, target) -> (1, n_push, H, W),
    so that the decision rule of ``epg.policy.decision`` can push with it."""

    def __init__(self, nets: BaselineNets, space: ActionSpace):
        super().__init__()
        self.nets, self.space = nets, space
        self.net = nets.push  # registered, so that the rule finds the device of its parameters

    def forward(self, height: torch.Tensor, target_mask: torch.Tensor, labels: torch.Tensor,
                target: torch.Tensor) -> torch.Tensor:
        maps = self.nets.push_maps(height[0, 0].cpu().numpy(), target_mask[0, 0].cpu().numpy() > 0.5, self.space)
        return torch.from_numpy(maps)[None]


class QPushGraspPolicy(PushGraspPolicy):
    """Xu et al. 2021's decision rule (Sec. III-B, IV), which is EPG's: grasp when the best grasp on the goal scores
    at least the threshold or after ``max_pushes`` pushes, else the best candidate push, here by a baseline's push
    net (None: never push). Pushes are the environment's candidates (start on free table near the goal, run into an
    object): Xu masks the push Q to free space, Wang to the objects; our push executor starts every push on free
    table. Clearing's target is ``PushGraspPolicy``'s: the best mask on the grasp module's scene map (for
    ``QGraspModule``, the grasp Q with all objects as the goal)."""

    def __init__(self, grasp: GraspModule, push_nets: BaselineNets | None, space: ActionSpace,
                 push_distance_m: float, threshold: float, max_pushes: int, reach_m: float = 0.12):
        pushnet = BaselinePushNet(push_nets, space) if push_nets is not None else None
        super().__init__(grasp, pushnet, space, push_distance_m, threshold, max_pushes, reach_m)
