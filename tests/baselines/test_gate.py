"""The baselines' learning gate and threshold calibration (epg.baselines.gate)."""

import numpy as np
import pytest
import torch

from epg.baselines.gate import MIN_ABOVE, GateResult, calibrate, isotonic, run_gate
from epg.baselines.nets import BaselineNets
from epg.baselines.network import QNetSettings
from epg.baselines.policy import QGraspModule
from epg.sim.config import SimSettings
from epg.sim.env import PushGraspSim
from epg.sim.masks import SimMasks

SMALL = QNetSettings(stem_width=4, growth=4, layers_per_block=(1,), head_width=4)


def test_calibration_finds_the_lowest_score_whose_own_chance_of_success_is_high_enough():
    # scores 0, 0.01, ..., 0.99; grasps at 0.6 or more succeed, the others fail: the fitted chance is 0 below 0.6
    # and 1 from it, so the threshold is 0.6 (not lower, where every grasp fails, however many succeed above)
    trials = [(float(v), bool(v >= 0.6)) for v in np.round(np.linspace(0, 0.99, 100), 2)]
    t, chance, n, met = calibrate(trials, 0.8, fallback=0.5)
    assert (t, chance, n, met) == (pytest.approx(0.6), 1.0, 40, True)
    # a chance that rises with the score: 0.5 below 0.5, 0.9 from 0.5 (every tenth fails)
    trials = [(i / 200, i % 2 == 0) for i in range(100)] + [(0.5 + i / 200, i % 10 != 0) for i in range(100)]
    t, chance, n, met = calibrate(trials, 0.8, fallback=0.3)
    assert met and 0.5 <= t < 0.55 and chance >= 0.8 and n > 90


def test_calibration_clips_the_score_and_pools_ties():
    # Q above 1 is scored 1 by the rule: the threshold is a score in [0, 1]
    t, chance, n, met = calibrate([(1.7, True)] * 20 + [(0.2, False)] * 20, 0.8, fallback=0.5)
    assert (t, chance, n, met) == (1.0, 1.0, 20, True)
    # ten trials share the top score and half of them fail: their pooled chance is 0.5, under 0.8, and the best
    t, chance, n, met = calibrate([(0.9, i % 2 == 0) for i in range(10)] + [(0.5, False)] * 10, 0.8, 0.3)
    assert not met and t == pytest.approx(0.9) and chance == pytest.approx(0.5) and n == 10


def test_a_chance_no_score_reaches_gives_the_score_where_the_net_is_surest():
    # as Wang's 150-goal gate of 2026-12-18: the fitted chance rises to 0.79 from Q 0.87 (19 trials), never 0.8.
    # The threshold is that score, not 1 (which no score reaches: it would push push.max times before any grasp)
    rng = np.random.default_rng(0)
    trials = [(float(q), bool(rng.random() < 0.79)) for q in np.linspace(0.87, 0.99, 19)]
    trials += [(float(q), bool(rng.random() < 0.4)) for q in np.linspace(0.2, 0.86, 131)]
    t, chance, n, met = calibrate(trials, 0.8, fallback=0.5)
    assert not met and chance < 0.8 and n >= MIN_ABOVE and t < 1.0
    assert sum(q >= t for q, _ in trials) == n
    # no level with MIN_ABOVE trials at or above it fits better, and the level below it fits worse
    levels, inverse, counts = np.unique([a for a, _ in trials], return_inverse=True, return_counts=True)
    fit = isotonic(np.bincount(inverse, weights=[float(b) for _, b in trials]) / counts, counts)
    eligible = counts[::-1].cumsum()[::-1] >= MIN_ABOVE
    i = int(np.searchsorted(levels, t))
    assert levels[i] == t and chance == fit[eligible].max() == fit[i] and fit[i - 1] < chance


def test_calibration_without_enough_trials_falls_back_and_says_so():
    t, chance, n, met = calibrate([(0.9, True)] * (MIN_ABOVE - 1), 0.8, fallback=0.7)
    assert (t, n, met) == (0.7, 0, False) and np.isnan(chance)
    # a high chance on fewer than MIN_ABOVE trials at the top is not enough
    trials = [(0.99, True)] * (MIN_ABOVE - 1) + [(0.5, i % 2 == 0) for i in range(40)]
    t, chance, n, met = calibrate(trials, 0.8, 0.7)
    assert not met and (t, n) == (0.5, 49) and chance == pytest.approx(0.5)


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
    assert len(result.greedy) == len(result.random) == 5 == len(proposed)
    assert [q for q, _ in result.greedy] == [c.q for c in proposed]
    # two trials per goal, neither executed (the scene is restored for the next), both on the same object, the
    # random one on a pixel of its mask
    assert len(tried) == 10 and all(kw["execute"] is False for _, kw in tried)
    assert all(tried[2 * i][1]["target"] == tried[2 * i + 1][1]["target"] for i in range(5))
    for (x, y, _), kw in tried[1::2]:
        r, c = sim.space.xy_to_pixel(x, y)
        assert kw["obs"].label[int(r), int(c)] == kw["target"]


def test_the_gate_records_the_scorer_given_instead_of_the_proposals_q():
    """EPG's calibration scores the greedy grasp with CriticNet (``score``), not with GraspNet's ``q``."""
    import numpy as np

    from epg.evaluation.gate import run_gate
    from epg.sim.config import SimSettings
    from epg.sim.env import PushGraspSim
    from epg.sim.masks import SimMasks

    class Centre:  # the target's mask centre, q 0.5
        def __init__(self, space):
            self.space = space

        def propose(self, height, labels, target):
            from epg.policy.grasping import GraspChoice

            r, c = np.nonzero(labels == target)
            x, y = self.space.pixel_to_xy(r.mean(), c.mean())
            return GraspChoice(float(x), float(y), 0.0, (0, int(r.mean()), int(c.mean())), 0.5)

    with PushGraspSim(SimSettings(image_size=64, render_rgb=False)) as sim:
        grasp = Centre(sim.space)
        scored = run_gate(sim, grasp, SimMasks(), 3, 3, 4, np.random.default_rng(0), score=lambda *a: 0.125)
        plain = run_gate(sim, grasp, SimMasks(), 3, 3, 4, np.random.default_rng(0))
    assert [q for q, _ in scored.greedy] == [0.125] * 3 and [q for q, _ in plain.greedy] == [0.5] * 3
    assert [s for _, s in scored.greedy] == [s for _, s in plain.greedy]  # the same trials
