"""EPG's decision threshold: train_push maps push.tau (a chance of success) to the CriticNet score that reaches it
on held-out training scenes (``pipeline.train_push.calibrate_tau``, the gate of ``epg.evaluation.gate``)."""

import pytest

import pipeline.train_push as tp
from epg.evaluation.gate import GateResult
from epg.train.push_settings import PushSettings


def _calibrate(monkeypatch, greedy, **settings):
    seen = {}

    def fake_gate(setup, n, workers, executor, desc=""):
        seen.update(n=n, setup=setup)
        return GateResult(greedy, [False] * len(greedy))

    monkeypatch.setattr(tp, "run_gate_tasks", fake_gate)
    ps = PushSettings(**settings)
    setup = tp.calibration_setup(None, ps, "g.pt", "c_finetuned.pt")
    m = tp.calibrate_tau(setup, ps, None)
    return m, seen, setup


def test_the_threshold_is_the_lowest_critic_score_whose_fitted_chance_reaches_tau(monkeypatch):
    # an under-confident critic: grasps it scores 0.65 already succeed 11 times in 12
    greedy = [(0.3, False)] * 10 + [(0.5, False)] * 6 + [(0.5, True)] * 4 + [(0.65, True)] * 11 + [(0.65, False)] \
        + [(0.9, True)] * 20
    m, seen, setup = _calibrate(monkeypatch, greedy, tau=0.8, calibration_targets=52, calibration_min_objects=10,
                                calibration_max_objects=25)
    # the lowest score where the chance fitted to all trials (a logistic curve) reaches tau: between 0.5, where
    # 4 of 10 succeed, and 0.65, where 11 of 12 do
    assert 0.5 < m["threshold"] < 0.65 and m["threshold_trials"] == 32
    assert m["threshold_calibrated"] and m["threshold_chance_reached"] and m["tau"] == 0.8
    assert m["threshold_fitted_chance"] == pytest.approx(0.8)
    assert seen["n"] == 52 and seen["setup"] is setup
    assert (setup.min_objects, setup.max_objects) == (10, 25)
    # GraspNet proposes, the fine-tuned CriticNet scores: the trials carry CriticNet's score, not GraspNet's q
    assert setup.score_with_module and setup.loader.endswith(":epg_grasp_module")
    assert [p.rsplit("/", 1)[-1] for p in setup.checkpoints] == ["g.pt", "c_finetuned.pt"]
    assert m["gate_passed"]  # 35 of 52 greedy against 0 random


def test_without_calibration_or_with_too_few_trials_the_score_is_compared_with_tau(monkeypatch):
    m, _, _ = _calibrate(monkeypatch, [], tau=0.8, calibration_targets=0)
    assert m["threshold"] == 0.8 and not m["threshold_calibrated"]
    m, _, _ = _calibrate(monkeypatch, [(0.9, True)] * 4, tau=0.8, calibration_targets=4)  # smoke: under 10 trials
    assert m["threshold"] == 0.8 and not m["threshold_calibrated"]
    m, _, _ = _calibrate(monkeypatch, [(0.9, True)] * 20, tau=0.8, calibration_targets=20, max=0)  # never pushes
    assert m["threshold"] == 0.8 and not m["threshold_calibrated"]


def test_where_no_score_reaches_tau_the_rule_grasps_where_the_critic_is_surest_as_the_baselines(monkeypatch):
    """Not the literal score >= tau: an under-confident CriticNet whose scores never reach tau would then push
    push.max times before every grasp."""
    never = [(0.3, False)] * 10 + [(0.6, True)] * 6 + [(0.6, False)] * 6  # at best a 50 % chance, at 0.6
    m, _, _ = _calibrate(monkeypatch, never, tau=0.8, calibration_targets=22)
    assert m["threshold"] == pytest.approx(0.6) and m["threshold_calibrated"] and not m["threshold_chance_reached"]
    assert m["threshold_fitted_chance"] == pytest.approx(0.5, abs=0.02) and m["threshold_trials"] == 12


def test_the_report_says_which_threshold_the_rule_used():
    from epg.report.training_notes import tau_note
    from pipeline.report import _rule_threshold

    gate = {"gate_targets": 150, "gate_greedy_success": 0.7, "gate_greedy_ci": [0.62, 0.77],
            "gate_random_success": 0.2, "gate_random_ci": [0.14, 0.27], "gate_passed": True, "tau": 0.8}
    calibrated = {**gate, "threshold": 0.654, "threshold_calibrated": True, "threshold_chance_reached": True,
                  "threshold_fitted_chance": 0.83, "threshold_trials": 60}
    assert "CriticNet score >= 0.654" in tau_note(calibrated) and "greedy ahead" in tau_note(calibrated)
    missed = {**gate, "threshold": 0.9, "threshold_calibrated": True, "threshold_chance_reached": False,
              "threshold_fitted_chance": 0.5, "threshold_trials": 12}
    assert "No CriticNet score reached" in tau_note(missed)
    assert "threshold 0.900, the highest score with 10 trials" in tau_note(missed)
    few = {**gate, "gate_targets": 4, "threshold": 0.8, "threshold_calibrated": False}
    assert "Too few trials" in tau_note(few) and "`push.tau` = 0.800 itself" in tau_note(few)
    assert "calibration off" in tau_note({"threshold": 0.8, "threshold_calibrated": False, "tau": 0.8})
    assert "not recorded" in tau_note({})
    used = {"settings": {"push": {"tau": 0.8}, "configs": [{"tau": 0.654}]}}
    assert _rule_threshold(used) == "0.654 (the score `train_push` calibrated to a `push.tau` = 0.8 chance of success)"
    assert _rule_threshold({"settings": {"push": {"tau": 0.8}, "configs": [{"tau": 0.8}]}}) == "`push.tau` = 0.8"


def test_a_calibrated_critic_checkpoint_loads_as_before(tmp_path):
    """The calibration's payload (floats, lists, None, bools) beside the weights: the loaders that read the
    checkpoint with ``weights_only=True`` still do."""
    from epg.models.checkpoint import critic_crop_px, load_checkpoint, save_checkpoint
    from epg.models.configuration import ModelSettings
    from epg.models.factory import build_criticnet

    path = tmp_path / "critic.pt"
    save_checkpoint(path, build_criticnet(ModelSettings(image_size=32, critic_widths=(2,))), crop_px=16)
    m = {"tau": 0.8, "threshold": 0.8, "threshold_calibrated": False, "threshold_fitted_chance": None,
         "gate_greedy_ci": [0.1, 0.4], "gate_passed": True, "gate_targets": 4}
    tp.add_to_checkpoint(str(path), threshold=m["threshold"], calibration=m)
    net, _ = load_checkpoint(path)
    assert net.kind == "criticnet" and critic_crop_px(path) == 16
