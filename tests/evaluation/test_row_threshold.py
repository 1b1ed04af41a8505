"""Each row's grasp threshold: the baselines' from their checkpoint (calibrated by their training), EPG's from
params (push.tau)."""

import pytest
import torch

from epg.baselines.nets import BaselineNets
from epg.baselines.network import QNetSettings
from epg.methods import find
from pipeline.evaluate import row_threshold

SMALL = QNetSettings(stem_width=4, growth=4, layers_per_block=(1,), head_width=4)


def test_a_baselines_threshold_comes_from_its_checkpoint_and_epgs_from_params(tmp_path):
    path = BaselineNets("xu2021", True, SMALL).save(tmp_path / "xu.pt", {"threshold": 0.37})
    params = {"baselines": {"grasp_q_threshold": 0.8}, "push": {"tau": 0.9}}
    assert row_threshold(params, find("xu2021"), {"xu2021": str(path)}) == pytest.approx(0.37)
    # the mixed row grasps with Wang's net: Wang's calibrated threshold
    wang = BaselineNets("wang2022", False, SMALL).save(tmp_path / "wang.pt", {"threshold": 0.21})
    assert row_threshold(params, find("wang_grasp_epg_push"), {"wang2022": str(wang), "pushnet": "x"}) == 0.21
    assert row_threshold(params, find("epg"), {}) == 0.9
    assert row_threshold(params, find("epg_grasp_wang_push"), {}) == 0.9  # our grasp module: push.tau


def test_a_checkpoint_without_a_threshold_is_named(tmp_path):
    path = tmp_path / "old.pt"
    torch.save({"format": "epg.baselines/1", "method": "xu2021"}, path)
    with pytest.raises(ValueError, match=r"old\.pt: the xu2021 checkpoint holds no calibrated grasp threshold"):
        row_threshold({}, find("xu2021"), {"xu2021": str(path)})


def test_a_threshold_outside_the_scores_range_is_named(tmp_path):
    path = BaselineNets("xu2021", True, SMALL).save(tmp_path / "xu.pt", {"threshold": 1.4})
    with pytest.raises(ValueError, match=r"xu\.pt: the xu2021 checkpoint's grasp threshold 1.4 is outside \[0, 1\]"):
        row_threshold({}, find("xu2021"), {"xu2021": str(path)})
