"""The learning gate and threshold calibration of a grasp module, on held-out *training* scenes (never test scenes).

For each of ``n_targets`` goals (random objects of fresh piles of training objects) two grasp trials are tried on
the same scene state, the scene restored after each: the module's greedy grasp on the goal's mask (as the
evaluation's grasp module proposes it) and a random grasp on the goal's mask (a random pixel of the mask at a random
orientation: what a net that learned nothing does). A module is reported as trained only when its greedy grasps
beat the random ones (``passed``: the greedy success rate's 95 % Wilson lower bound above the random rate).

The same greedy trials calibrate the rule's grasp threshold: the lowest score whose chance of success, fitted by
a logistic curve on the trials, is at least the chance asked for, so that "grasp when the score reaches the
threshold" means "grasp when this grasp is likely enough to succeed", whatever the scale of the score. The score
is the proposal's ``q`` (the baselines' grasp Q, clipped to [0, 1]) or, with ``score``, another scorer's (EPG:
CriticNet's score of GraspNet's grasp). Used by the baselines' training (``baselines.calibration_success`` as the
chance) and by EPG's ``train_push`` (``push.tau``), both through ``epg.evaluation.gate_tasks``, which runs the piles
as tasks on the executor; ``run_gate`` runs the same piles in one process.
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
MAX_SCENES_PER_TARGET = 2  # piles drawn at most per goal asked for (a pile gives up to TARGETS_PER_SCENE)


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


RIDGE = 1e-3  # on both coefficients: keeps the fit finite where the trials separate (all succeed above a score)


def sigmoid(z):
    """1 / (1 + exp(-z)) without overflow for large |z|."""
    return np.exp(-np.logaddexp(0.0, -np.asarray(z, float)))


def logistic_fit(score: np.ndarray, success: np.ndarray) -> tuple[float, float]:
    """(a, b) of the chance of success sigmoid(a + b * score), by maximum likelihood with a small ridge (``RIDGE``):
    Newton steps, halved until the penalised likelihood does not fall (it is concave, so this converges; it stops
    where no halved step improves it)."""
    score = np.asarray(score, float)
    if not np.isfinite(score).all():
        raise ValueError(f"logistic_fit: {int((~np.isfinite(score)).sum())} of {score.size} scores are not finite")
    x = np.stack([np.ones_like(score), score], 1)
    y = np.asarray(success, float)

    def objective(w: np.ndarray) -> float:
        z = x @ w
        return float(y @ z - np.logaddexp(0.0, z).sum() - 0.5 * RIDGE * w @ w)

    w, best = np.zeros(2), objective(np.zeros(2))
    for _ in range(200):
        p = sigmoid(x @ w)
        grad = x.T @ (y - p) - RIDGE * w
        hess = (x * (p * (1 - p))[:, None]).T @ x + RIDGE * np.eye(2)  # minus the Hessian: positive definite
        step = np.linalg.solve(hess, grad)
        t = 1.0
        while t > 1e-9 and objective(w + t * step) < best:
            t *= 0.5
        if t <= 1e-9:
            break  # no step improves the likelihood: at its maximum to rounding
        w = w + t * step
        best = objective(w)
        if np.abs(t * step).max() < 1e-9:
            break
    return float(w[0]), float(w[1])


def calibrate(greedy: list[tuple[float, bool]], chance: float, fallback: float) -> tuple[float, float, int, bool]:
    """(threshold, the fitted chance of success there, trials at or above it, whether ``chance`` was reached).

    The chance of success as a function of the grasp's score (Q clipped to [0, 1], as the rule compares it) is
    fitted to all greedy trials as a logistic curve, sigmoid(a + b * score) (``logistic_fit``); the threshold is the
    lowest score in [0, 1] whose fitted chance is at least ``chance`` (EPG's: ``push.tau``, on CriticNet's score),
    so that the rule grasps when *this* grasp is likely enough to succeed; at least ``MIN_ABOVE`` trials must lie
    at or above it. Where no such score exists (flag False) the threshold is the highest score with ``MIN_ABOVE``
    trials at or above it: the rule grasps at once where the net is as sure as the trials show it gets, and pushes
    elsewhere, as both codes' hand-set thresholds are scores their nets reach (a threshold of 1 would push
    ``push.max`` times before every grasp, which neither code does). ``fallback`` (flag False) with fewer than
    ``MIN_ABOVE`` trials.

    Two parameters fitted to every trial, not a step fit (isotonic regression, until 2026-12-25): on 150 trials
    a step fit reaches the chance on the top 10-20 trials by luck (a score that does not rank grasps, chance 0.65
    at every score, "reached" 0.8 in 22 % of draws, its threshold anywhere from 0.20 to 0.82), so the same net's
    threshold and how often its rule grasps at once moved with every draw (Wang's: 0.457 on 93 trials, then 0.808
    on 12). ``tests/baselines/test_gate.py`` measures both fits over many draws. Where the true chance levels off
    just under ``chance`` the logistic curve may carry the rise past it and report it reached (about half the
    draws of a chance that levels off at 0.75); the threshold is then near the top of the scores all the same.
    Where no score reaches it, the rule grasps at once only on the surest ``MIN_ABOVE`` of the trials' goals (7 %
    of 150) and pushes before the others: a net that never shows an 80 % grasp pushes more."""
    if len(greedy) < MIN_ABOVE:
        return fallback, float("nan"), 0, False
    q = np.array([t[0] for t in greedy], float)
    if not np.isfinite(q).all():
        raise ValueError(f"calibrate: {int((~np.isfinite(q)).sum())} of the {len(q)} greedy trials' scores are not "
                         f"finite (a grasp net or CriticNet giving NaN?)")
    q = np.clip(q, 0.0, 1.0)
    ok = np.array([t[1] for t in greedy], bool)
    a, b = logistic_fit(q, ok)
    top = float(np.sort(q)[-MIN_ABOVE])  # the highest score with MIN_ABOVE trials at or above it
    logit = np.log(chance / (1 - chance)) if 0 < chance < 1 else np.copysign(np.inf, chance - 0.5)
    if b > 0:
        t = max(0.0, (logit - a) / b)  # the fitted chance rises with the score: where it crosses ``chance``
    else:
        # a score that does not rank grasps (or ranks them backwards): every score is taken only where even the
        # highest seen is likely enough
        t = 0.0 if a + b * float(q.max()) >= logit else np.inf
    met = bool(t <= top)
    t = float(t) if met else top

    return t, float(sigmoid(a + b * t)), int((q >= t).sum()), met


def gate_metrics(result: GateResult, chance: float, fallback: float) -> dict:
    """The gate's rates and the threshold calibrated on its greedy trials (``chance`` 0: ``fallback``, not
    calibrated), as the training stage reports them.

    Beside the fitted chance at the threshold, how the trials at or above it did (``threshold_trials_succeeded``
    of ``threshold_trials``, their 95 % Wilson interval ``threshold_observed_ci``): a two-parameter curve fitted to
    all trials can reach the chance asked for where the few trials at the top fall short of it (Xu on 2026-12-25:
    fitted 0.80, 12 of 18 succeeded). ``threshold_observed_short``: the fitted curve reached ``chance`` but that
    interval lies wholly under it, so the trials contradict the fit there (the reports say so beside "reached");
    the threshold itself is the fit's."""
    m = result.rates()
    if chance <= 0:
        return {**m, "threshold": fallback, "threshold_calibrated": False}
    t, fitted, n, met = calibrate(result.greedy, chance, fallback)
    above = [ok for score, ok in result.greedy if np.clip(score, 0.0, 1.0) >= t] if n else []
    k = int(sum(above))
    lo, hi = wilson(k, len(above))
    return {**m, "threshold": t, "threshold_calibrated": len(result.greedy) >= MIN_ABOVE,
            "threshold_chance_reached": met, "threshold_fitted_chance": fitted if n else None,
            "threshold_trials": n, "threshold_min_trials": MIN_ABOVE, "threshold_trials_succeeded": k,
            "threshold_observed_ci": [lo, hi], "threshold_observed_short": bool(met and above and hi < chance)}


def scene_trials(sim, grasp, masks, rng: np.random.Generator, min_objects: int, max_objects: int,
                 score: Callable | None = None, min_mask_px: int = MIN_MASK_PX) -> list[tuple[float, bool, bool]]:
    """One fresh training pile drawn from ``rng``: up to ``TARGETS_PER_SCENE`` goals, each with (greedy score,
    greedy success, random success); [] where no mask is large enough."""
    space, trials = sim.space, []
    sim.reset_scene(int(rng.integers(min_objects, max_objects + 1)), seed=int(rng.integers(2**31)), split="train")
    obs = sim.observe()
    labels = masks.labels(obs)
    ids = [k for k in sim.objects if (m := mask_of(labels, obs.label, k)) and (labels == m).sum() >= min_mask_px]
    if not ids:
        return trials
    state = sim.save_state()
    try:
        for obj in rng.permutation(ids)[:TARGETS_PER_SCENE]:
            target = mask_of(labels, obs.label, int(obj))
            goal = labels == target
            choice = grasp.propose(obs.height_m, labels, target)
            res = sim.grasp(choice.x, choice.y, choice.theta, target=int(obj), obs=obs, execute=False)
            sim.restore_state(state)
            q = choice.q if score is None else score(obs.height_m, labels, target, choice)
            greedy = bool(res.success)
            flat = np.flatnonzero(goal)
            r, c = np.unravel_index(int(flat[rng.integers(len(flat))]), goal.shape)
            x, y, th = space.grasp_index_to_pose(int(rng.integers(space.n_grasp)), int(r), int(c))
            res = sim.grasp(float(x), float(y), float(th), target=int(obj), obs=obs, execute=False)
            sim.restore_state(state)
            trials.append((float(q), greedy, bool(res.success)))
    finally:
        sim.release_state(state)
    return trials


def gate_result(per_scene, n_targets: int, desc: str = "gate") -> GateResult:
    """The first ``n_targets`` goals of an iterable of piles' trials (stops reading once it has them); an error
    where the piles run out first."""
    result, piles = GateResult([], []), 0
    bar = tqdm(total=n_targets, desc=desc, unit="target", dynamic_ncols=True)
    try:
        for trials in per_scene:
            piles += 1
            for q, greedy, rand in trials[:n_targets - len(result.greedy)]:
                result.greedy.append((q, greedy))
                result.random.append(rand)
                bar.update(1)
            if len(result.greedy) >= n_targets:
                break
    finally:
        bar.close()
    if len(result.greedy) < n_targets:
        raise RuntimeError(f"{desc}: only {len(result.greedy)} of {n_targets} goals in {piles} piles (masks under "
                           "the minimum size?)")
    return result


def scene_rng(seed: int, scene: int) -> np.random.Generator:
    """Scene ``scene``'s own random stream: its pile, goals and random grasps (the same on any worker)."""
    return np.random.default_rng([seed, scene])


def run_gate(sim, grasp, masks, n_targets: int, min_objects: int, max_objects: int, rng: np.random.Generator,
             desc: str = "gate", score: Callable | None = None, min_mask_px: int = MIN_MASK_PX) -> GateResult:
    """Greedy and random grasp trials on ``n_targets`` goals of fresh training piles (see the module's doc), in this
    process; ``epg.evaluation.gate_tasks`` runs the same scenes on the executor's workers.

    ``grasp``: a grasp module (``propose(height, labels, target)``); ``score(height, labels, target, choice)``: the
    score a greedy trial is recorded with (None: the proposal's ``q``); goals are masks of at least
    ``min_mask_px`` pixels. ``rng`` draws one seed; scene ``i`` then draws from ``scene_rng(seed, i)``."""
    seed = int(rng.integers(2**31))
    per_scene = (scene_trials(sim, grasp, masks, scene_rng(seed, i), min_objects, max_objects, score, min_mask_px)
                 for i in range(MAX_SCENES_PER_TARGET * n_targets))
    return gate_result(per_scene, n_targets, desc)
