"""Each row's grasp threshold, from the checkpoint of the net it grasps with (calibrated by that net's training on
held-out training scenes): the baselines' from theirs, EPG's rows from their fine-tuned CriticNet's (train_push)."""

import pytest
import torch

from epg.baselines.nets import BaselineNets
from epg.baselines.network import QNetSettings
from epg.methods import find
from epg.models.checkpoint import save_checkpoint
from epg.models.configuration import ModelSettings
from epg.models.factory import build_criticnet
from pipeline.evaluate import row_threshold
from pipeline.train_push import add_to_checkpoint

SMALL = QNetSettings(stem_width=4, growth=4, layers_per_block=(1,), head_width=4)


def _critic(path, threshold=None):
    net = build_criticnet(ModelSettings(image_size=32, critic_widths=(2,)))
    save_checkpoint(path, net, crop_px=16)
    if threshold is not None:
        add_to_checkpoint(str(path), threshold=threshold, calibration={"tau": 0.9})
    return str(path)


def test_a_baselines_threshold_comes_from_its_checkpoint(tmp_path):
    path = BaselineNets("xu2021", True, SMALL).save(tmp_path / "xu.pt", {"threshold": 0.37})
    params = {"baselines": {"grasp_q_threshold": 0.8}, "push": {"tau": 0.9}}
    assert row_threshold(params, find("xu2021"), {"xu2021": str(path)}) == pytest.approx(0.37)
    # the mixed row grasps with Wang's net: Wang's calibrated threshold
    wang = BaselineNets("wang2022", False, SMALL).save(tmp_path / "wang.pt", {"threshold": 0.21})
    assert row_threshold(params, find("wang_grasp_epg_push"), {"wang2022": str(wang), "pushnet": "x"}) == 0.21


def test_epgs_rows_grasp_at_the_critic_score_train_push_calibrated_not_at_push_tau(tmp_path):
    """push.tau is the chance of success asked for; the CriticNet score that reaches it is the checkpoint's."""
    params = {"push": {"tau": 0.9}}
    critic = _critic(tmp_path / "critic.pt", 0.66)
    for row in ("epg", "epg_grasp_wang_push"):  # the latter grasps with our GraspNet and CriticNet
        assert row_threshold(params, find(row), {"criticnet": critic, "graspnet": "x"}) == pytest.approx(0.66)
    twin = _critic(tmp_path / "twin_critic.pt", 0.71)
    assert row_threshold(params, find("epg_non_equi"), {"criticnet": twin}) == pytest.approx(0.71)
    # a CriticNet train_push did not write (train_critic's, a user's): the literal rule, score >= push.tau
    assert row_threshold(params, find("epg"), {"criticnet": _critic(tmp_path / "critic_old.pt")}) == 0.9


def test_a_checkpoint_without_a_threshold_is_named(tmp_path):
    path = tmp_path / "old.pt"
    torch.save({"format": "epg.baselines/1", "method": "xu2021"}, path)
    with pytest.raises(ValueError, match=r"old\.pt: the xu2021 checkpoint holds no calibrated grasp threshold"):
        row_threshold({}, find("xu2021"), {"xu2021": str(path)})


def test_a_threshold_outside_the_scores_range_is_named(tmp_path):
    path = BaselineNets("xu2021", True, SMALL).save(tmp_path / "xu.pt", {"threshold": 1.4})
    with pytest.raises(ValueError, match=r"xu\.pt: the xu2021 checkpoint's grasp threshold 1.4 is outside \[0, 1\]"):
        row_threshold({}, find("xu2021"), {"xu2021": str(path)})
