import numpy as np
import pytest

from epg.train.metrics import calibration, roc_auc
from pipeline.params import section


def test_roc_auc_matches_the_pairwise_definition():
    rng = np.random.default_rng(0)
    s, y = rng.random(200).round(2), rng.random(200) < 0.3  # rounding makes ties
    pos, neg = s[y], s[~y]
    brute = ((pos[:, None] > neg[None]).sum() + 0.5 * (pos[:, None] == neg[None]).sum()) / (len(pos) * len(neg))
    assert roc_auc(s, y) == pytest.approx(brute)
    assert roc_auc(np.r_[0.1, 0.9], np.r_[0, 1]) == 1.0 and np.isnan(roc_auc(np.r_[0.5], np.r_[1]))


def test_calibration_of_a_calibrated_and_an_overconfident_predictor():
    rng = np.random.default_rng(1)
    p = rng.random(20000)
    y = rng.random(20000) < p
    ece, table = calibration(p, y)
    assert ece < 0.02 and len(table) == 10
    ece_bad, _ = calibration(np.where(p > 0.5, 1.0, 0.0), y)
    assert ece_bad > 0.2


def test_section_errors_name_the_file_profile_and_key(tmp_path):
    from epg.sim.config import SimSettings

    with pytest.raises(ValueError, match=r"params.yaml \(default profile\): sim: sim.image_size must be an even"):
        section({"sim": {"image_size": 33}, "profile": "default"}, "sim", SimSettings)
    with pytest.raises(ValueError, match="sim.timestep_s must be a number"):
        section({"sim": {"timestep_s": "fast"}, "profile": "default"}, "sim", SimSettings)


def test_mlflow_root_escapes_dvc_temporary_copies(monkeypatch, tmp_path):
    from epg.tracking import repo_root, tracking_uri

    monkeypatch.delenv("EPG_MLFLOW_ROOT", raising=False)
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    monkeypatch.setenv("DVC_ROOT", str(tmp_path / "repo" / ".dvc" / "tmp" / "exps" / "tmpabc"))
    assert repo_root() == tmp_path / "repo"
    assert tracking_uri() == f"sqlite:///{tmp_path / 'repo' / 'mlflow.db'}"
