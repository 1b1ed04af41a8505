"""The baselines' learning gate and threshold calibration, on held-out *training* scenes (never test scenes).

For each of ``n_targets`` goals (random objects of fresh piles of training objects) two grasp trials are tried on
the same scene state, the scene restored after each: the grasp net's greedy grasp on the goal's mask (its best Q
there, as the evaluation's grasp module proposes it) and a random grasp on the goal's mask (a random pixel of the
mask at a random orientation: what a net that learned nothing does). A row is reported as trained only when its
greedy grasps beat the random ones (``passed``: the greedy success rate's 95 % Wilson lower bound above the random
rate).

The same greedy trials calibrate the row's grasp threshold: the lowest score (Q clipped to [0, 1]) whose chance
of success, fitted as a logistic curve to the trials, is at least ``calibration_success`` (EPG's ``push.tau``
is such a chance on CriticNet's score), so a baseline's rule "grasp when the score reaches the threshold" means
"grasp when this grasp is likely enough to succeed", whatever the scale of its Q.
Xu's code grasps at Q > 1.5 and Wang's at Q > 2.5 on their own reward scales; a calibrated threshold stands in for
those hand-set values (a difference from both papers, stated in the README).
"""

from __future__ import annotations

import numpy as np

from epg.baselines.policy import QGraspModule
from epg.baselines.train import MIN_MASK_PX  # goals are masks of at least this many pixels, as in training
from epg.evaluation.gate import MIN_ABOVE, GateResult, calibrate, gate_metrics, logistic_fit
from epg.evaluation.gate import run_gate as _run_gate

__all__ = ["MIN_ABOVE", "MIN_MASK_PX", "GateResult", "calibrate", "gate_metrics", "logistic_fit", "run_gate"]


def run_gate(sim, grasp: QGraspModule, masks, n_targets: int, min_objects: int, max_objects: int,
             rng: np.random.Generator, desc: str = "gate") -> GateResult:
    """Greedy and random grasp trials on ``n_targets`` goals of fresh training piles, scored by the baseline's Q
    (``epg.evaluation.gate.run_gate``)."""
    return _run_gate(sim, grasp, masks, n_targets, min_objects, max_objects, rng, desc, min_mask_px=MIN_MASK_PX)
