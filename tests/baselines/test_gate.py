"""The baselines' learning gate and threshold calibration (epg.baselines.gate)."""

import json

import numpy as np
import pytest
import torch

from epg.baselines.gate import MIN_ABOVE, GateResult, calibrate, logistic_fit, run_gate
from epg.baselines.nets import BaselineNets
from epg.baselines.network import QNetSettings
from epg.baselines.policy import QGraspModule
from epg.sim.config import SimSettings
from epg.sim.env import PushGraspSim
from epg.sim.masks import SimMasks

SMALL = QNetSettings(stem_width=4, growth=4, layers_per_block=(1,), head_width=4)


def step_fit_calibrate(greedy, chance):
    """The calibration until 2026-12-25, for comparison: a step fit (isotonic regression, trials of equal score
    pooled), the lowest level whose fitted chance reaches ``chance`` with MIN_ABOVE trials at or above it, else
    the lowest level of the best-fitted ones with MIN_ABOVE trials at or above it."""
    q = np.clip([t[0] for t in greedy], 0.0, 1.0)
    ok = np.array([t[1] for t in greedy], float)
    levels, inverse, counts = np.unique(q, return_inverse=True, return_counts=True)
    blocks = []  # pool adjacent violators: [mean, weight, members]
    for m, w in zip(np.bincount(inverse, weights=ok) / counts, counts.astype(float), strict=True):
        blocks.append([m, w, 1])
        while len(blocks) > 1 and blocks[-2][0] > blocks[-1][0]:
            (m1, w1, k1), (m2, w2, k2) = blocks.pop(-2), blocks.pop(-1)
            blocks.append([(m1 * w1 + m2 * w2) / (w1 + w2), w1 + w2, k1 + k2])
    fit = np.concatenate([np.full(k, m) for m, _, k in blocks])
    above = counts[::-1].cumsum()[::-1]
    good = np.flatnonzero((fit >= chance) & (above >= MIN_ABOVE))
    if len(good):
        return float(levels[good[0]]), True
    eligible = np.flatnonzero(above >= MIN_ABOVE)
    return float(levels[eligible[np.argmax(fit[eligible])]]), False


def _draws(chance_of, seeds: int = 60, n: int = 150, fit=None):
    """Calibrations of ``seeds`` independent gates of ``n`` greedy trials whose scores are Beta(2, 2) and whose
    chance of success at a score is ``chance_of(score)``: (thresholds, chance reached, share of trials at or above
    the threshold: how often the rule grasps at once). ``fit``: another calibration (greedy, chance) ->
    (threshold, reached)."""
    out = []
    for s in range(seeds):
        rng = np.random.default_rng(s)
        q = rng.beta(2, 2, n)
        ok = rng.random(n) < chance_of(q)
        trials = list(zip(q.tolist(), ok.tolist(), strict=True))
        t, met = fit(trials, 0.8) if fit else calibrate(trials, 0.8, fallback=0.5)[::3]
        out.append((t, met, float((q >= t).mean())))
    t, met, share = (np.array(v) for v in zip(*out, strict=True))
    return t, met, share


def test_a_score_that_does_not_rank_grasps_gives_the_same_decision_from_draw_to_draw():
    # a chance of 0.65 at every score: no score is likely enough, and which of that net's grasps the rule takes at
    # once must not be decided by the luck of the draw
    flat = lambda q: np.full_like(q, 0.65)  # noqa: E731
    t, met, share = _draws(flat)
    assert met.mean() <= 0.1
    assert np.percentile(t, 90) - np.percentile(t, 10) < 0.1
    assert np.percentile(share, 90) - np.percentile(share, 10) < 0.05
    # the step fit used until 2026-12-25 on the same draws: "reached" in about a fifth of them, its threshold and
    # the share grasped at once spread over most of their range
    t, met, share = _draws(flat, fit=step_fit_calibrate)
    assert met.mean() > 0.15
    assert np.percentile(t, 90) - np.percentile(t, 10) > 0.4
    assert np.percentile(share, 90) - np.percentile(share, 10) > 0.5


def test_a_chance_that_levels_off_under_the_one_asked_for_grasps_at_once_only_on_the_surest_goals():
    # a chance rising from 0.3 to 0.75 at score 0.6, flat above: no score is 80 % likely. The logistic curve may
    # carry the rise past 0.8 near the top (the docstring says so); the rule still grasps at once on few goals
    t, met, share = _draws(lambda q: 0.3 + 0.45 * np.minimum(1.0, q / 0.6))
    assert np.median(share) <= 0.1 and np.percentile(share, 90) <= 0.3
    assert np.median(t) > 0.75


def test_calibration_finds_where_a_rising_chance_crosses_the_one_asked_for():
    # chance sigmoid(-1 + 4 q): 0.8 at q = (ln 4 + 1) / 4 = 0.597; a step fit's thresholds came out low (it stops
    # at the first level that happens to reach 0.8)
    truth = (np.log(4) + 1) / 4
    t, met, _ = _draws(lambda q: 1 / (1 + np.exp(1 - 4 * q)))
    assert met.mean() >= 0.95
    assert abs(np.median(t) - truth) < 0.03 and np.percentile(t, 90) - np.percentile(t, 10) < 0.2
    # a steeper curve, sigmoid(-3 + 6 q): 0.8 at 0.731
    t, met, _ = _draws(lambda q: 1 / (1 + np.exp(3 - 6 * q)))
    assert abs(np.median(t) - (np.log(4) + 3) / 6) < 0.03


def test_the_logistic_fit_recovers_its_coefficients_and_stays_finite_on_separated_trials():
    rng = np.random.default_rng(1)
    q = rng.random(5000)
    a, b = logistic_fit(q, rng.random(5000) < 1 / (1 + np.exp(2 - 5 * q)))
    assert a == pytest.approx(-2, abs=0.2) and b == pytest.approx(5, abs=0.4)
    # every grasp at 0.6 or more succeeds, every other fails: a steep, finite curve crossing 0.8 near 0.6
    grid = np.round(np.linspace(0, 0.99, 100), 2)
    t, chance, n, met = calibrate([(float(v), bool(v >= 0.6)) for v in grid], 0.8, fallback=0.5)
    assert met and 0.55 <= t <= 0.65 and chance == pytest.approx(0.8) and n == int((grid >= t).sum())
    assert np.isfinite(logistic_fit(grid, grid >= 0.6)).all()
    # every grasp succeeds: the chance is reached at every score, so the rule grasps at once
    t, chance, n, met = calibrate([(float(v), True) for v in grid], 0.8, fallback=0.5)
    assert met and t == 0.0 and chance > 0.8 and n == 100


def test_calibration_clips_the_score():
    # Q above 1 is scored 1 by the rule: the threshold is a score in [0, 1]
    t, chance, n, met = calibrate([(1.7, True)] * 20 + [(0.2, False)] * 20, 0.8, fallback=0.5)
    assert met and 0.2 < t <= 1.0 and chance == pytest.approx(0.8) and n == 20


def test_a_chance_no_score_reaches_gives_the_highest_score_with_enough_trials_above():
    # as Wang's 150-goal gate of 2026-12-18: the chance rises to 0.79 from Q 0.87 (19 trials), never 0.8. The
    # threshold is the highest score with MIN_ABOVE trials at or above it, not 1 (which no score reaches: it would
    # push push.max times before any grasp)
    rng = np.random.default_rng(0)
    trials = [(float(q), bool(rng.random() < 0.79)) for q in np.linspace(0.87, 0.99, 19)]
    trials += [(float(q), bool(rng.random() < 0.4)) for q in np.linspace(0.2, 0.86, 131)]
    t, chance, n, met = calibrate(trials, 0.8, fallback=0.5)
    assert not met and chance < 0.8 and n == MIN_ABOVE and t < 1.0
    assert t == sorted(q for q, _ in trials)[-MIN_ABOVE]
    # the fitted chance there: over the 0.4 of the 131 lower trials, under the 0.79 of the top 19 (a logistic curve
    # fitted to all of them rises only a little towards a jump at the top)
    assert 0.4 < chance < 0.79
    # a score that ranks grasps backwards never certifies a chance it does not reach at its lowest
    t, chance, n, met = calibrate([(i / 100, i < 50) for i in range(100)], 0.8, fallback=0.5)
    assert not met and n == MIN_ABOVE and t == pytest.approx(0.9) and chance < 0.1


def test_calibration_refuses_scores_that_are_not_numbers():
    with pytest.raises(ValueError, match="1 of the 12 greedy trials' scores are not finite"):
        calibrate([(0.5, True)] * 11 + [(float("nan"), False)], 0.8, fallback=0.5)


def test_calibration_without_enough_trials_falls_back_and_says_so():
    t, chance, n, met = calibrate([(0.9, True)] * (MIN_ABOVE - 1), 0.8, fallback=0.7)
    assert (t, n, met) == (0.7, 0, False) and np.isnan(chance)
    # a high chance on fewer than MIN_ABOVE trials at the top is not enough
    trials = [(0.99, True)] * (MIN_ABOVE - 1) + [(0.5, i % 2 == 0) for i in range(40)]
    t, chance, n, met = calibrate(trials, 0.8, 0.7)
    assert not met and (t, n) == (0.5, 49)


def test_the_gate_passes_only_when_greedy_beats_random_beyond_its_interval():
    good = GateResult([(0.9, True)] * 60 + [(0.2, False)] * 40, [True] * 25 + [False] * 75).rates()
    assert good["gate_passed"] and good["gate_greedy_success"] == 0.6 and good["gate_random_success"] == 0.25
    assert good["gate_greedy_ci"][0] < 0.6 < good["gate_greedy_ci"][1]
    close = GateResult([(0.9, True)] * 30 + [(0.2, False)] * 70, [True] * 27 + [False] * 73).rates()
    assert not close["gate_passed"]  # 30 % against 27 %: within the interval, not a learned net


@pytest.fixture(scope="module")
def sim():
    s = PushGraspSim(SimSettings(image_size=64, render_rgb=False))
    yield s
    s.close()


def test_the_gate_tries_the_greedy_grasp_and_a_random_one_on_the_same_goals(sim):
    torch.manual_seed(0)
    nets = BaselineNets("xu2021", True, SMALL).eval()
    module = QGraspModule(nets, sim.space)
    proposed = []
    propose = module.propose
    module.propose = lambda h, labels, target: proposed.append(propose(h, labels, target)) or proposed[-1]
    tried = []
    grasp = sim.grasp
    sim.grasp = lambda *a, **kw: tried.append((a, kw)) or grasp(*a, **kw)
    try:
        result = run_gate(sim, module, SimMasks(), 5, 5, 6, np.random.default_rng(0))
    finally:
        del sim.grasp
    # a pile's goals are tried together (up to 3, a pile being one task on the executor): the first 5 are kept
    assert len(result.greedy) == len(result.random) == 5 <= len(proposed) < 5 + 3
    assert [q for q, _ in result.greedy] == [c.q for c in proposed[:5]]
    # two trials per goal, neither executed (the scene is restored for the next), both on the same object, the
    # random one on a pixel of its mask
    assert len(tried) == 2 * len(proposed) and all(kw["execute"] is False for _, kw in tried)
    assert all(tried[2 * i][1]["target"] == tried[2 * i + 1][1]["target"] for i in range(5))
    for (x, y, _), kw in tried[1::2]:
        r, c = sim.space.xy_to_pixel(x, y)
        assert kw["obs"].label[int(r), int(c)] == kw["target"]


def test_the_metrics_show_how_the_trials_at_the_threshold_did_beside_the_fitted_chance():
    """A fitted curve can say 0.8 where the trials at or above its threshold show less (Xu on 2026-12-25: fitted
    0.80, 12 of 18 succeeded): the metrics carry those trials' rate and interval, and say when the interval lies
    wholly under the chance asked for."""
    from epg.evaluation.gate import gate_metrics

    rng = np.random.default_rng(0)
    q = rng.uniform(0, 1, 150)
    ok = rng.random(150) < 0.2 + 0.75 * q  # rises to 0.95 at the top
    q = q * 1.2 - 0.1  # scores outside [0, 1], which the calibration clips as the rule does
    m = gate_metrics(GateResult(list(zip(q.tolist(), ok.tolist(), strict=True)), [False] * 150), 0.8, 0.5)
    json.dumps(m)  # as the stage writes it
    above = np.clip(q, 0, 1) >= m["threshold"]
    assert m["threshold_trials"] == above.sum()
    assert m["threshold_trials_succeeded"] == ok[above].sum()
    lo, hi = m["threshold_observed_ci"]
    assert lo <= ok[above].mean() <= hi
    assert m["threshold_observed_short"] == (m["threshold_chance_reached"] and hi < 0.8)
    # trials that never succeed at the top: the fit may still be pulled up by the rest, the interval says no
    q2 = np.concatenate([np.linspace(0, 0.7, 120), np.linspace(0.7, 1, 30)])
    ok2 = np.concatenate([np.linspace(0, 0.7, 120) > 0.35, np.arange(30) % 2 == 0])
    m2 = gate_metrics(GateResult(list(zip(q2.tolist(), ok2.tolist(), strict=True)), [False] * 150), 0.8, 0.5)
    n2 = int((q2 >= m2["threshold"]).sum())
    assert m2["threshold_trials"] == n2 and m2["threshold_trials_succeeded"] == int(ok2[q2 >= m2["threshold"]].sum())
    assert m2["threshold_chance_reached"] and m2["threshold_observed_ci"][1] < 0.8
    assert m2["threshold_observed_short"]  # half of the top 30 succeed: [33, 67] is wholly under 80


def test_the_gate_on_two_workers_tries_the_same_goals_as_in_one_process(tmp_path):
    """Piles as tasks (``epg.evaluation.gate_tasks``): each pile draws from its own stream, so two workers give
    the trials of ``run_gate`` in one process with the same seed (what the baselines' gate and EPG's calibration
    rely on to run in parallel)."""
    from epg.baselines.factory import q_grasp_module
    from epg.evaluation.gate import run_gate as one_process
    from epg.evaluation.gate_tasks import GateSetup, run_gate_tasks

    torch.manual_seed(0)
    path = BaselineNets("xu2021", True, SMALL).save(tmp_path / "xu.pt")
    sim_s = SimSettings(image_size=64, render_rgb=False)
    seed = int(np.random.default_rng(3).integers(2**31))
    setup = GateSetup(sim_s, "epg.baselines.factory:q_grasp_module", (str(path),), "sim", 3, 5, seed)
    parallel = run_gate_tasks(setup, 7, workers=2)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # as each worker acts
    try:
        with PushGraspSim(sim_s) as sim:
            inline = one_process(sim, q_grasp_module(str(path), sim.space), SimMasks(), 7, 3, 5,
                                 np.random.default_rng(3))
    finally:
        torch.set_num_threads(threads)
    assert len(parallel.greedy) == 7 and parallel.greedy == inline.greedy and parallel.random == inline.random
    assert any(ok for _, ok in inline.greedy) or any(inline.random)  # trials that ran the physics, not all empty
