"""The baselines' learning gate and threshold calibration (epg.baselines.gate)."""

import numpy as np
import pytest
import torch

from epg.baselines.gate import MIN_ABOVE, GateResult, calibrate, run_gate
from epg.baselines.nets import BaselineNets
from epg.baselines.network import QNetSettings
from epg.baselines.policy import QGraspModule
from epg.sim.config import SimSettings
from epg.sim.env import PushGraspSim
from epg.sim.masks import SimMasks

SMALL = QNetSettings(stem_width=4, growth=4, layers_per_block=(1,), head_width=4)


def test_calibration_finds_the_lowest_q_whose_grasps_above_succeed_often_enough():
    # Q 0, 0.01, ..., 0.99; grasps with Q >= 0.6 succeed (40), the others fail: the 40 successes keep a rate of
    # at least 0.8 with up to 10 failures admitted, so the threshold is Q 0.50
    q = np.linspace(0, 0.99, 100)
    trials = [(float(v), bool(v >= 0.6)) for v in q]
    t, rate, n = calibrate(trials, 0.8, fallback=0.5)
    above = [(v, s) for v, s in trials if v >= t]
    assert rate >= 0.8 and n == len(above) and np.mean([s for _, s in above]) == pytest.approx(rate)
    # the next lower Q would bring the rate under 0.8
    lower = max(v for v, _ in trials if v < t)
    assert np.mean([s for v, s in trials if v >= lower]) < 0.8
    assert t == pytest.approx(0.5) and n == 50


def test_tied_q_values_are_admitted_together():
    # ten trials share the top Q and half of them fail: no threshold can admit only the successes among them
    trials = [(0.9, i % 2 == 0) for i in range(10)] + [(0.5, True)] * 10
    t, rate, n = calibrate(trials, 0.8, fallback=0.3)
    assert (t, n) == (0.5, 20) and rate == pytest.approx(0.75)  # 15 of 20; at 0.9: 5 of 10


def test_calibration_without_enough_trials_or_success_falls_back_or_takes_the_best_rate():
    assert calibrate([(0.9, True)] * (MIN_ABOVE - 1), 0.8, fallback=0.7) == (0.7, pytest.approx(np.nan,
                                                                                                nan_ok=True), 0)
    # no threshold reaches 0.8: the one with the best rate among those with MIN_ABOVE trials above
    trials = [(1.0 - i / 100, i % 2 == 0) for i in range(60)]  # every other trial succeeds
    t, rate, n = calibrate(trials, 0.8, fallback=0.7)
    assert n >= MIN_ABOVE and rate == pytest.approx(max(np.mean([s for _, s in trials[:k]])
                                                        for k in range(MIN_ABOVE, 61)))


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
    # two trials per goal, neither executed (the scene is restored for the next), both on the same object
    assert len(tried) == 10 and all(kw["execute"] is False for _, kw in tried)
    assert all(tried[2 * i][1]["target"] == tried[2 * i + 1][1]["target"] for i in range(5))
