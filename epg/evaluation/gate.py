"""The learning gate and threshold calibration of a grasp module, on held-out *training* scenes (never test scenes).

For each of ``n_targets`` goals (random objects of fresh piles of training objects) two grasp trials are tried on
the same scene state, the scene restored after each: the module's greedy grasp on the goal's mask (as the
evaluation's grasp module proposes it) and a random grasp on the goal's mask (a random pixel of the mask at a random
orientation: what a net that learned nothing does). A module is reported as trained only when its greedy grasps
beat the random ones (``passed``: the greedy success rate's 95 % Wilson lower bound above the random rate).

The same greedy trials calibrate the rule's grasp threshold: the lowest score whose chance of success, fitted by
isotonic regression on the trials, is at least the chance asked for, so that "grasp when the score reaches the
threshold" means "grasp when this grasp is likely enough to succeed", whatever the scale of the score. The score
is the proposal's ``q`` (the baselines' grasp Q, clipped to [0, 1]) or, with ``score``, another scorer's (EPG:
CriticNet's score of GraspNet's grasp). Used by the baselines (``epg.baselines.gate``) and by EPG's ``train_push``
(``push.tau`` as the chance).
"""


from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from epg.evaluation.stats import wilson
from epg.policy.episodes import mask_of

MIN_MASK_PX = 10  # goals are masks of at least this many pixels (as in collection)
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


def isotonic(means: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """The non-decreasing weighted least-squares fit of ``means`` in the order given (pool adjacent violators)."""
    blocks: list[list[float]] = []  # [mean, weight, members]
    for m, w in zip(means.astype(float), weights.astype(float), strict=True):
        blocks.append([m, w, 1])
        while len(blocks) > 1 and blocks[-2][0] > blocks[-1][0]:
            (m1, w1, k1), (m2, w2, k2) = blocks.pop(-2), blocks.pop(-1)
            blocks.append([(m1 * w1 + m2 * w2) / (w1 + w2), w1 + w2, k1 + k2])
    return np.concatenate([np.full(k, m) for m, _, k in blocks]) if blocks else np.zeros(0)


def calibrate(greedy: list[tuple[float, bool]], chance: float, fallback: float) -> tuple[float, float, int, bool]:
    """(threshold, the fitted chance of success there, trials at or above it, whether ``chance`` was reached).

    The chance of success as a function of the grasp's score (Q clipped to [0, 1], as the rule compares it) is
    fitted by isotonic regression on the greedy trials (trials of equal score pooled); the threshold is the lowest
    score whose fitted chance is at least ``chance`` (EPG's: ``push.tau``, on CriticNet's score), so that
    the rule grasps when *this* grasp is likely enough to succeed. At least ``MIN_ABOVE`` trials must lie at or
    above it. Where no score gets there (flag False), the threshold is the lowest score of the best-fitted level
    that has ``MIN_ABOVE`` trials at or above it: the rule grasps at once where the net is as sure as it gets,
    and pushes elsewhere, as both codes' hand-set thresholds are scores their nets reach (a threshold of 1 would
    push ``push.max`` times before every grasp, which neither code does). ``fallback`` (flag False) with fewer
    than ``MIN_ABOVE`` trials."""
    if len(greedy) < MIN_ABOVE:
        return fallback, float("nan"), 0, False
    q = np.clip([t[0] for t in greedy], 0.0, 1.0)
    ok = np.array([t[1] for t in greedy], float)
    levels, inverse, counts = np.unique(q, return_inverse=True, return_counts=True)
    fit = isotonic(np.bincount(inverse, weights=ok) / counts, counts)
    above = counts[::-1].cumsum()[::-1]  # trials at or above each level
    good = np.flatnonzero((fit >= chance) & (above >= MIN_ABOVE))
    if not len(good):
        eligible = np.flatnonzero(above >= MIN_ABOVE)  # index 0 at least: every trial is at or above it
        i = int(eligible[np.argmax(fit[eligible])])  # argmax: the first (lowest) level of the best-fitted ones
        return float(levels[i]), float(fit[i]), int(above[i]), False
    i = int(good[0])
    return float(levels[i]), float(fit[i]), int(above[i]), True


def gate_metrics(result: GateResult, chance: float, fallback: float) -> dict:
    """The gate's rates and the threshold calibrated on its greedy trials (``chance`` 0: ``fallback``, not
    calibrated), as the training stage reports them."""
    m = result.rates()
    if chance <= 0:
        return {**m, "threshold": fallback, "threshold_calibrated": False}
    t, fitted, n, met = calibrate(result.greedy, chance, fallback)
    return {**m, "threshold": t, "threshold_calibrated": len(result.greedy) >= MIN_ABOVE,
            "threshold_chance_reached": met, "threshold_fitted_chance": fitted if n else None,
            "threshold_trials": n}


def run_gate(sim, grasp, masks, n_targets: int, min_objects: int, max_objects: int, rng: np.random.Generator,
             desc: str = "gate", score: Callable | None = None, min_mask_px: int = MIN_MASK_PX) -> GateResult:
    """Greedy and random grasp trials on ``n_targets`` goals of fresh training piles (see the module's doc).

    ``grasp``: a grasp module (``propose(height, labels, target)``); ``score(height, labels, target, choice)``: the
    score a greedy trial is recorded with (None: the proposal's ``q``); goals are masks of at least
    ``min_mask_px`` pixels."""
    space, result = sim.space, GateResult([], [])
    bar = tqdm(total=n_targets, desc=desc, unit="target", dynamic_ncols=True)
    while len(result.greedy) < n_targets:
        sim.reset_scene(int(rng.integers(min_objects, max_objects + 1)), seed=int(rng.integers(2**31)),
                        split="train")
        obs = sim.observe()
        labels = masks.labels(obs)
        ids = [k for k in sim.objects if (m := mask_of(labels, obs.label, k)) and (labels == m).sum() >= min_mask_px]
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
            q = choice.q if score is None else score(obs.height_m, labels, target, choice)
            result.greedy.append((float(q), bool(res.success)))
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
