"""The grasp side of the push-grasp policy as an interface: a grasp proposer and a grasp scorer, and the scene's
grasp map by which clutter clearing picks its target.

PushNet is trained against whatever grasp module the Grasp Imagination Module is given (the paper's Table I pairs
a baseline's grasp module with our PushNet); ``EPGGraspModule`` is ours: GraspNet's best grasp on the target's
mask, scored by CriticNet.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import torch

from epg.action_space import ActionSpace
from epg.policy.grasping import GraspChoice, best_grasp_in_mask, critic_score, grasp_map


class GraspModule(Protocol):
    def propose(self, height: np.ndarray, labels: np.ndarray, target: int) -> GraspChoice | None:
        """The grasp to try on the target (label id in ``labels``), or None when it has no visible mask."""

    def score(self, height: np.ndarray, labels: np.ndarray, target: int, choice: GraspChoice) -> float:
        """How good that grasp looks, in [0, 1]."""

    def scene_grasp_map(self, height: np.ndarray, labels: np.ndarray) -> np.ndarray:
        """(n_grasp, H, W) grasp values over the whole scene, one map for all its masks: clutter clearing's target
        is the mask with the highest value on it (``epg.policy.decision.best_target``)."""


class EPGGraspModule:
    """GraspNet proposes (best entry of its grasp map on the target's mask), CriticNet scores.

    GraspNet is fixed while a module holds it (step 2 fine-tunes CriticNet only), so the map of the last height map
    is kept: the bandit imagines a grasp on every mask of an unchanged scene, and clutter clearing reads the scene's
    map for its target and then the target's grasp from the same map, one GraspNet pass where there were several.
    """

    def __init__(self, graspnet: torch.nn.Module, criticnet: torch.nn.Module, space: ActionSpace,
                 critic_crop_px: int):
        self.graspnet, self.criticnet = graspnet.eval(), criticnet.eval()
        self.space, self.crop = space, critic_crop_px
        self._last: tuple[np.ndarray, np.ndarray] | None = None  # (height map, its grasp map)
        self.graspnet_passes = 0

    def grasp_map(self, height: np.ndarray) -> np.ndarray:
        """GraspNet's map of ``height``, from the last call's if the height map is the same."""
        if self._last is None or not np.array_equal(self._last[0], height):
            self._last = (np.array(height, copy=True), grasp_map(self.graspnet, height))
            self.graspnet_passes += 1
        return self._last[1]

    def propose(self, height: np.ndarray, labels: np.ndarray, target: int) -> GraspChoice | None:
        return best_grasp_in_mask(self.grasp_map(height), labels == target, self.space)

    def score(self, height: np.ndarray, labels: np.ndarray, target: int, choice: GraspChoice) -> float:
        return critic_score(self.criticnet, height, labels, target, choice, self.space, self.crop)

    def scene_grasp_map(self, height: np.ndarray, labels: np.ndarray) -> np.ndarray:
        return self.grasp_map(height)  # GraspNet sees no masks: the map ``propose`` reads each mask on
