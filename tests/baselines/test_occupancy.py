"""The baselines' border-occupancy gate on arranged scenes (Xu's and Wang's codes), and where the rows apply it."""

import numpy as np
import pytest
import torch
from scipy.ndimage import binary_dilation

from epg.action_space import ActionSpace
from epg.baselines.nets import BaselineNets
from epg.baselines.network import QNetSettings
from epg.baselines.occupancy import BorderGatedPolicy, border_occupancy, ring_px
from epg.baselines.policy import QGraspModule, QPushGraspPolicy
from epg.evaluation.settings import EvalSettings
from epg.evaluation.tasks import Config
from epg.methods import find, resolve
from epg.train.push_settings import PushSettings
from pipeline.evaluate import config_record, configs_for

SPACE = ActionSpace(image_size=32)
SMALL = QNetSettings(stem_width=4, growth=4, layers_per_block=(1,), head_width=4)


def _their_ratio(goal: np.ndarray, height: np.ndarray) -> float:
    """get_occupy_ratio of both codes' utils.py, as written there (scipy's binary_dilation, 10 iterations, 2 mm
    pixels), on a boolean goal mask and a height map in metres."""
    margin = binary_dilation(goal, iterations=10).astype(np.float32) - goal
    d = margin * height
    d[d > 0.3] = 0
    d[d < 0.02] = 0
    d[d > 0] = 1
    return float(d.sum() / margin.sum())


def test_the_ratio_is_their_codes_on_their_pixels():
    assert ring_px(0.002) == 10 and ring_px(0.4 / 128) == 6
    rng = np.random.default_rng(0)
    for _ in range(20):
        height = rng.choice([0.0, 0.01, 0.02, 0.05, 0.3, 0.35], size=(96, 96)).astype(np.float64)
        goal = np.zeros((96, 96), bool)
        r, c, h, w = rng.integers(20, 50), rng.integers(20, 50), rng.integers(3, 20), rng.integers(3, 20)
        goal[r:r + h, c:c + w] = True
        assert border_occupancy(height, goal, 0.002) == pytest.approx(_their_ratio(goal, height), abs=1e-12)


def test_heights_count_from_two_to_thirty_centimetres_and_an_empty_mask_reads_zero():
    goal = np.zeros((40, 40), bool)
    goal[18:22, 18:22] = True
    for h, counted in ((0.019, False), (0.02, True), (0.3, True), (0.31, False)):
        height = np.where(goal, 0.05, h)
        assert border_occupancy(height, goal, 0.002) == (1.0 if counted else 0.0)
    assert border_occupancy(np.ones((40, 40)), np.zeros((40, 40), bool), 0.002) == 0.0
    with pytest.raises(ValueError, match="shape"):
        border_occupancy(np.zeros((40, 41)), goal, 0.002)


def _nets():
    torch.manual_seed(0)
    return BaselineNets("xu2021", True, SMALL).eval()


def _walled_scene():
    """Goal 1 with a neighbour along one side, inside the goal's 2-pixel ring at 12.5 mm pixels."""
    height = np.zeros((32, 32), np.float32)
    labels = np.zeros((32, 32), np.int64)
    height[12:18, 12:18], labels[12:18, 12:18] = 0.03, 1
    height[10:20, 18:22], labels[10:20, 18:22] = 0.03, 2
    return height, labels


def test_an_occupied_border_is_pushed_even_when_the_grasp_reaches_the_threshold():
    height, labels = _walled_scene()
    ratio = border_occupancy(height, labels == 1, SPACE.pixel_size_m)
    assert 0.2 < ratio < 0.5
    nets = _nets()
    grasp = QGraspModule(nets, SPACE)
    # threshold 0: the plain rule always grasps at once
    assert QPushGraspPolicy(grasp, nets, SPACE, 0.1, 0.0, 5).decide(height, labels, 1).reason == "score >= tau"
    gated = BorderGatedPolicy(grasp, nets, SPACE, 0.1, 0.0, 5, limit=0.1)
    d = gated.decide(height, labels, 1)
    assert d.kind == "push" and d.reason == "border occupied"
    from epg.policy.pushing import push_candidates

    assert push_candidates(height, labels == 1, SPACE, 0.1)[d.push.index]
    # the gate holds only while pushes are left, with a push net, and above its limit
    assert gated.decide(height, labels, 1, pushes_done=5).kind == "grasp"
    assert BorderGatedPolicy(grasp, None, SPACE, 0.1, 0.0, 5, limit=0.1).decide(height, labels, 1).kind == "grasp"
    assert BorderGatedPolicy(grasp, nets, SPACE, 0.1, 0.0, 5, limit=ratio).decide(height, labels, 1).kind == "grasp"
    with pytest.raises(ValueError, match="border occupancy limit"):
        BorderGatedPolicy(grasp, nets, SPACE, 0.1, 0.0, 5, limit=1.5)


def test_the_baselines_gate_on_the_constrained_task_only_and_epg_never():
    es, ps = EvalSettings(), PushSettings()
    for method, limit in (("xu2021", 0.3), ("wang2022", 0.1)):
        row = find(method)
        constrained = configs_for("constrained", es, ps, row, 0.5)
        assert [c.border_occupancy for c in constrained] == [limit]
        assert config_record(constrained[0])["border_occupancy"] == limit  # recorded in results.json
        for task in ("goal", "clearing"):
            assert {c.border_occupancy for c in configs_for(task, es, ps, row, 0.5)} == {None}
        nets = {method: _nets()}
        gated = Config(method, "sim", 5, 0.5, 0.12, method, limit)
        policy = resolve(row.policy)(gated, nets, SPACE, 0.1)
        assert isinstance(policy, BorderGatedPolicy) and policy.limit == limit
        plain = resolve(row.policy)(Config(method, "sim", 5, 0.5, 0.12, method), nets, SPACE, 0.1)
        assert not isinstance(plain, BorderGatedPolicy)
    for task in ("goal", "clearing", "constrained"):
        configs = configs_for(task, es, ps, find("epg"), 0.8)
        assert {c.border_occupancy for c in configs} == {None}
        assert all("border_occupancy" not in config_record(c) for c in configs)  # results as before the gate
