"""Xu et al. 2021's and Wang et al. 2022's test-time rule on arranged scenes: push while the goal's border is occupied.

Both public codes, when testing on their hand-arranged scenes (not on random clutter), push when the goal's
*border occupancy ratio* is above a limit, whatever the grasp Q says, and otherwise apply their Q threshold
(xukechun/Efficient_goal-oriented_push-grasping_synergy, main.py l. 207-213: ``border_occupy_ratio > 0.3 or
best_grasp_conf < 1.5``; Kamalnl92/Self-Supervised-Learning-for-pushing-and-grasping, main.py l. 215-220:
``> 0.1 or < 2.5``). On random scenes both use the Q threshold alone. The ratio (both codes' ``utils.py``,
``get_occupy_ratio``) is the share of a ring around the goal's mask (the mask dilated 10 times by a 3x3 cross,
minus the mask) where the height map reads 0.02-0.3 m, i.e. where another object stands.

Our constrained task (Table III) is the arranged-scene case, so the baselines' rows apply the gate there only
(``Row.border_occupancy``, ``pipeline/evaluate.py``). Their codes' heightmaps have 2 mm pixels, so the ring is
20 mm wide; ours is as many of our pixels as make 20 mm (6 at the default 3.125 mm).
"""

from __future__ import annotations

import cv2
import numpy as np

from epg.baselines.policy import QPushGraspPolicy
from epg.policy.decision import Decision
from epg.policy.pushing import choose_push, push_candidates, push_q_maps

RING_M = 0.02  # both codes: 10 dilations of a 3x3 cross at 0.002 m per pixel
MIN_HEIGHT_M, MAX_HEIGHT_M = 0.02, 0.3  # both codes: heights counted as another object in the ring
_CROSS = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))


def ring_px(pixel_size_m: float) -> int:
    """The ring's width in pixels of ``pixel_size_m`` (at least 1)."""
    return max(1, int(round(RING_M / pixel_size_m)))


def border_occupancy(height: np.ndarray, goal: np.ndarray, pixel_size_m: float) -> float:
    """The share of the ring around ``goal`` (a boolean mask) whose height is in [0.02, 0.3] m; 0 for an empty
    mask or a ring wholly outside the image."""
    if height.shape != goal.shape:
        raise ValueError(f"height {height.shape} and goal mask {goal.shape} differ in shape")
    if not goal.any():
        return 0.0
    grown = cv2.dilate(goal.astype(np.uint8), _CROSS, iterations=ring_px(pixel_size_m)).astype(bool)
    ring = grown & ~goal
    if not ring.any():
        return 0.0
    h = height[ring]
    return float(np.count_nonzero((h >= MIN_HEIGHT_M) & (h <= MAX_HEIGHT_M)) / ring.sum())


class BorderGatedPolicy(QPushGraspPolicy):
    """``QPushGraspPolicy`` with the arranged-scene gate: while pushes are left, a goal whose border occupancy is
    above ``limit`` is pushed even when its grasp reaches the threshold (reason "border occupied")."""

    def __init__(self, *args, limit: float, **kwargs):
        super().__init__(*args, **kwargs)
        if not 0.0 <= limit <= 1.0:
            raise ValueError(f"the border occupancy limit must be in [0, 1] (got {limit})")
        self.limit = limit

    def decide(self, height: np.ndarray, labels: np.ndarray, target: int, pushes_done: int = 0,
               exclude: set | frozenset = frozenset()) -> Decision:
        d = super().decide(height, labels, target, pushes_done, exclude)
        if d.reason != "score >= tau" or self.pushnet is None or pushes_done >= self.max_pushes:
            return d
        goal = labels == target
        if border_occupancy(height, goal, self.space.pixel_size_m) <= self.limit:
            return d
        # the push of the rule's "score < tau" branch (epg.policy.decision), for a goal the gate holds back
        cands = push_candidates(height, goal, self.space, self.push_distance_m, reach_m=self.reach_m, exclude=exclude)
        if not cands.any():
            return d
        push = choose_push(push_q_maps(self.pushnet, height, labels, target), cands, self.space, 0.0,
                           np.random.default_rng(0))
        return Decision("push", "border occupied", d.grasp, d.score, push)

