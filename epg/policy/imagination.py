"""The Grasp Imagination Module (paper Sec. III-C, step 2): simulate the grasp the grasp module would choose for
a target, score it, and restore the scene, so that a push can be rewarded by what it did for the grasp.

Reward of a push (Fig. 3): 1 if the imagined grasp after the push succeeds, otherwise the change in CriticNet's
score of the imagined grasp, after minus before. A target with no visible mask (pushed out of view or hidden)
has no grasp: score 0, no success.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from epg.policy.grasp_module import EPGGraspModule, GraspModule
from epg.policy.grasping import GraspChoice
from epg.sim.camera import Observation


@dataclass
class ImaginedGrasp:
    choice: GraspChoice | None  # None: the target has no visible mask
    score: float  # the grasp module's score in [0, 1] (0 without a mask)
    success: bool  # the simulated grasp lifted the target
    lifted: int  # label of the object the simulated grasp lifted, 0 if none


class GraspImagination:
    """``GraspImagination(sim, grasp_module)``, or ``GraspImagination(sim, graspnet, criticnet, crop_px)`` for
    the EPG grasp module."""

    def __init__(self, sim, grasp: GraspModule | torch.nn.Module, criticnet: torch.nn.Module | None = None,
                 critic_crop_px: int = 0):
        self.sim = sim
        self.grasp = grasp if criticnet is None else EPGGraspModule(grasp, criticnet, sim.space, critic_crop_px)

    def imagine(self, target: int, obs: Observation | None = None, labels: np.ndarray | None = None) -> ImaginedGrasp:
        """Best grasp on the target's mask, its score, and its simulated outcome; the scene is restored.

        ``labels``: the mask source's label image (default: the simulator's exact one, ``obs.label``).
        """
        obs = obs if obs is not None else self.sim.observe()
        labels = obs.label if labels is None else labels
        choice = self.grasp.propose(obs.height_m, labels, target)
        if choice is None:
            return ImaginedGrasp(None, 0.0, False, 0)
        score = self.grasp.score(obs.height_m, labels, target, choice)
        state = self.sim.save_state()
        try:
            # success is judged on the simulator's object under the mask: with exact masks that is the target
            sim_target = _sim_label_under(obs.label, labels == target)
            r = self.sim.grasp(choice.x, choice.y, choice.theta, target=sim_target, obs=obs, execute=False)
            self.sim.restore_state(state)
        finally:
            self.sim.release_state(state)
        return ImaginedGrasp(choice, score, r.success, r.lifted)


def _sim_label_under(sim_labels: np.ndarray, mask: np.ndarray) -> int:
    """The simulator's object covering most of a mask (0 for none)."""
    ids, counts = np.unique(sim_labels[mask], return_counts=True)
    keep = ids > 0
    return int(ids[keep][np.argmax(counts[keep])]) if keep.any() else 0


def push_reward(before: ImaginedGrasp, after: ImaginedGrasp) -> float:
    """1 if the grasp imagined after the push succeeds, else the change in the score (in [-1, 1])."""
    if after.success:
        return 1.0
    return float(np.clip(after.score - before.score, -1.0, 1.0))
