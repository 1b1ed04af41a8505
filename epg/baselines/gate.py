"""The baselines' learning gate and threshold calibration, on held-out *training* scenes (never test scenes).

For each of ``n_targets`` goals (random objects of fresh piles of training objects) two grasp trials are tried on
the same scene state, the scene restored after each: the grasp net's greedy grasp on the goal's mask (its best Q
there, as the evaluation's grasp module proposes it) and a random grasp on the goal's mask (a random pixel of the
mask at a random orientation: what a net that learned nothing does). A row is reported as trained only when its
greedy grasps beat the random ones (``passed``: the greedy success rate's 95 % Wilson lower bound above the random
rate).

The same greedy trials calibrate the row's grasp threshold: the lowest Q at which the greedy grasps with at least
that Q succeed at least ``precision`` of the time (EPG's ``push.tau`` is such a chance on CriticNet's score), so a
baseline's rule "grasp when Q reaches the threshold" means the same for every method whatever the scale of its Q.
Xu's code grasps at Q > 1.5 and Wang's at Q > 2.5 on their own reward scales; a calibrated threshold stands in for
those hand-set values (a difference from both papers, stated in the README).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from epg.baselines.policy import QGraspModule
from epg.evaluation.push_gain import wilson
from epg.policy.episodes import mask_of

MIN_MASK_PX = 10  # goals are masks of at least this many pixels (as in training and collection)
MIN_ABOVE = 10  # a calibrated threshold has at least this many greedy trials at or above it
TARGETS_PER_SCENE = 3


@dataclass
class GateResult:
    greedy: list[tuple[float, bool]]  # (Q, success) of each greedy trial
    random: list[bool]

    def rates(self) -> dict:
        g = [s for _, s in self.greedy]
        gs, rs = int(sum(g)), int(sum(self.random))
        g_lo, g_hi = wilson(gs, len(g))
        r_lo, r_hi = wilson(rs, len(self.random))
        greedy = gs / len(g) if g else float("nan")
        rand = rs / len(self.random) if self.random else float("nan")
        return {"gate_targets": len(g), "gate_greedy_success": greedy, "gate_greedy_ci": [g_lo, g_hi],
                "gate_random_success": rand, "gate_random_ci": [r_lo, r_hi],
                "gate_passed": bool(len(g) and g_lo > rand)}


def calibrate(greedy: list[tuple[float, bool]], precision: float, fallback: float) -> tuple[float, float, int]:
    """(threshold, success rate of the trials at or above it, their count). The lowest Q whose trials at or above
    it succeed at least ``precision`` of the time (at least ``MIN_ABOVE`` of them); where no Q gets there, the Q
    whose trials above it succeed most often; ``fallback`` (and nan) with fewer than ``MIN_ABOVE`` trials."""
    if len(greedy) < MIN_ABOVE:
        return fallback, float("nan"), 0
    order = sorted(greedy, key=lambda t: -t[0])
    q = np.array([t[0] for t in order])
    hits = np.cumsum([t[1] for t in order])
    n = np.arange(1, len(order) + 1)
    rate = hits / n
    # a threshold admits every trial of its Q: only the last of a run of equal Q values is a candidate
    cand = np.flatnonzero((n >= MIN_ABOVE) & np.r_[q[1:] != q[:-1], True])
    if not len(cand):
        return fallback, float("nan"), 0
    ok = cand[rate[cand] >= precision]
    i = int(ok[-1]) if len(ok) else int(cand[np.argmax(rate[cand])])
    return float(q[i]), float(rate[i]), int(n[i])


def run_gate(sim, grasp: QGraspModule, masks, n_targets: int, min_objects: int, max_objects: int,
             rng: np.random.Generator, desc: str = "gate") -> GateResult:
    """Greedy and random grasp trials on ``n_targets`` goals of fresh training piles (see the module's doc)."""
    space, result = sim.space, GateResult([], [])
    bar = tqdm(total=n_targets, desc=desc, unit="target", dynamic_ncols=True)
    while len(result.greedy) < n_targets:
        sim.reset_scene(int(rng.integers(min_objects, max_objects + 1)), seed=int(rng.integers(2**31)),
                        split="train")
        obs = sim.observe()
        labels = masks.labels(obs)
        ids = [k for k in sim.objects if (m := mask_of(labels, obs.label, k)) and (labels == m).sum() >= MIN_MASK_PX]
        if not ids:
            continue
        state = sim.save_state()
        for obj in rng.permutation(ids)[:TARGETS_PER_SCENE]:
            if len(result.greedy) >= n_targets:
                break
            target = mask_of(labels, obs.label, int(obj))
            goal = labels == target
            choice = grasp.propose(obs.height_m, labels, target)
            res = sim.grasp(choice.x, choice.y, choice.theta, target=int(obj), obs=obs, execute=False)
            sim.restore_state(state)
            result.greedy.append((float(choice.q), bool(res.success)))
            flat = np.flatnonzero(goal)
            r, c = np.unravel_index(int(flat[rng.integers(len(flat))]), goal.shape)
            x, y, th = space.grasp_index_to_pose(int(rng.integers(space.n_grasp)), int(r), int(c))
            res = sim.grasp(float(x), float(y), float(th), target=int(obj), obs=obs, execute=False)
            sim.restore_state(state)
            result.random.append(bool(res.success))
            bar.update(1)
        sim.release_state(state)
    bar.close()
    return result
