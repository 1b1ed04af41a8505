"""The Grasp Imagination Module (paper Sec. III-C, step 2): simulate the grasp GraspNet would choose for a target,
score it with CriticNet, and restore the scene, so that a push can be rewarded by what it did for the grasp.

Reward of a push (Fig. 3): 1 if the imagined grasp after the push succeeds, otherwise the change in CriticNet's
score of the imagined grasp, after minus before.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from epg.policy.grasping import GraspChoice, best_grasp_in_mask, critic_score, grasp_map
from epg.sim.camera import Observation


@dataclass
class ImaginedGrasp:
    choice: GraspChoice | None  # None: the target has no visible mask
    score: float  # CriticNet's score in [0, 1] (0 without a mask)
    success: bool  # the simulated grasp lifted the target
    lifted: int  # label of the object the simulated grasp lifted, 0 if none


class GraspImagination:
    def __init__(self, sim, graspnet: torch.nn.Module, criticnet: torch.nn.Module, critic_crop_px: int):
        self.sim, self.graspnet, self.criticnet, self.crop = sim, graspnet.eval(), criticnet.eval(), critic_crop_px

    def imagine(self, target: int, obs: Observation | None = None) -> ImaginedGrasp:
        """Best grasp on the target's mask, its critic score, and its simulated outcome; the scene is restored."""
        obs = obs if obs is not None else self.sim.observe()
        mask = obs.label == target
        choice = best_grasp_in_mask(grasp_map(self.graspnet, obs.height_m), mask, self.sim.space)
        if choice is None:
            return ImaginedGrasp(None, 0.0, False, 0)
        score = critic_score(self.criticnet, obs.height_m, obs.label, target, choice, self.sim.space, self.crop)
        state = self.sim.save_state()
        try:
            r = self.sim.grasp(choice.x, choice.y, choice.theta, target=target, obs=obs, execute=False)
            self.sim.restore_state(state)
        finally:
            self.sim.release_state(state)
        return ImaginedGrasp(choice, score, r.success, r.lifted)


def push_reward(before: ImaginedGrasp, after: ImaginedGrasp) -> float:
    """1 if the grasp imagined after the push succeeds, else the change in CriticNet's score (in [-1, 1])."""
    if after.success:
        return 1.0
    return float(np.clip(after.score - before.score, -1.0, 1.0))
