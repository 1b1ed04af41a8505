"""EPG's decision threshold: train_push maps push.tau (a chance of success) to the CriticNet score that reaches it
on held-out training scenes (``pipeline.train_push.calibrate_tau``, the gate of ``epg.evaluation.gate``)."""

import pytest

import pipeline.train_push as tp
from epg.evaluation.gate import GateResult
from epg.train.push_settings import PushSettings


class _Grasp:
    class criticnet:  # noqa: N801 - stands in for the module's CriticNet
        @staticmethod
        def eval():
            return None

    def score(self, *args):
        raise AssertionError("the scripted gate does not score")


def _calibrate(monkeypatch, greedy, **settings):
    seen = {}

    def fake_gate(sim, grasp, masks, n, lo, hi, rng, desc="", score=None, **kw):
        seen.update(n=n, lo=lo, hi=hi, score=score)
        return GateResult(greedy, [False] * len(greedy))

    monkeypatch.setattr(tp, "run_gate", fake_gate)
    grasp = _Grasp()
    m = tp.calibrate_tau(None, grasp, PushSettings(**settings))
    return m, seen, grasp


def test_the_threshold_is_the_lowest_critic_score_whose_fitted_chance_reaches_tau(monkeypatch):
    # an under-confident critic: grasps it scores 0.65 already succeed 11 times in 12
    greedy = [(0.3, False)] * 10 + [(0.5, False)] * 6 + [(0.5, True)] * 4 + [(0.65, True)] * 11 + [(0.65, False)] \
        + [(0.9, True)] * 20
    m, seen, grasp = _calibrate(monkeypatch, greedy, tau=0.8, calibration_targets=52, calibration_min_objects=10,
                                calibration_max_objects=25)
    assert m["threshold"] == pytest.approx(0.65) and m["threshold_calibrated"] and m["tau"] == 0.8
    assert m["threshold_fitted_chance"] == pytest.approx(11 / 12)
    assert seen["n"] == 52 and (seen["lo"], seen["hi"]) == (10, 25)
    assert seen["score"] == grasp.score  # the trials are scored by CriticNet, not by GraspNet's q
    assert m["gate_passed"]  # 35 of 52 greedy against 0 random


def test_without_calibration_or_where_no_score_reaches_tau_the_score_is_compared_with_tau(monkeypatch):
    m, _, _ = _calibrate(monkeypatch, [], tau=0.8, calibration_targets=0)
    assert m["threshold"] == 0.8 and not m["threshold_calibrated"]
    never = [(0.3, False)] * 10 + [(0.9, True)] * 6 + [(0.9, False)] * 6  # the best level: 50 %
    m, _, _ = _calibrate(monkeypatch, never, tau=0.8, calibration_targets=22)
    assert m["threshold"] == 0.8 and not m["threshold_calibrated"]
