"""Step-1 training loop: NaN handling keeps the last good checkpoint; the datamodule splits by scene."""

import numpy as np
import pytest
import torch

from epg.data.store import Batch, GraspStoreWriter
from epg.models.checkpoint import load_checkpoint
from epg.models.configuration import ModelSettings
from epg.models.factory import build_graspnet
from epg.train.datamodule import GraspDataModule
from epg.train.fit import fit
from epg.train.modules import GraspNetModule
from epg.train.settings import TrainSettings

SIZE = 32
TINY = ModelSettings(image_size=SIZE, grasp_widths=(4, 4), critic_widths=(2,), push_unet1_widths=(2, 2),
                     push_unet2_widths=(2, 2), push_graph_fields=2)


@pytest.fixture(scope="module")
def synthetic_store(tmp_path_factory):
    """A store of 10 one-observation scenes: one square object each; a grasp succeeds iff it is on the object."""
    path = tmp_path_factory.mktemp("store") / "grasps.zarr"
    w = GraspStoreWriter(path, {"synthetic": True}, SIZE, 0.4 / SIZE, False, ["cube"])
    rng = np.random.default_rng(0)
    for scene in range(10):
        height = np.zeros((1, SIZE, SIZE), np.float32)
        label = np.zeros((1, SIZE, SIZE), np.uint8)
        r, c = rng.integers(8, 24, 2)
        height[0, r - 3:r + 3, c - 3:c + 3], label[0, r - 3:r + 3, c - 3:c + 3] = 0.04, 1
        n = 40
        rows, cols, ks = rng.integers(0, SIZE, n), rng.integers(0, SIZE, n), rng.integers(0, 18, n)
        ok = label[0, rows, cols].astype(np.uint8)
        x, y = (cols + 0.5 - SIZE / 2) * 0.4 / SIZE, (SIZE / 2 - rows - 0.5) * 0.4 / SIZE
        objects = np.full((1, 40), -1, np.int16)
        objects[0, 0] = 0
        w.append(Batch(1, obs={"height": height, "label": label, "objects": objects, "scene": np.r_[scene],
                               "step": np.r_[0], "seed": np.r_[scene], "n_objects": np.r_[1]},
                       grasp={"obs": np.zeros(n, np.int64), "target": np.ones(n), "pose":
                              np.stack([x, y, ks * np.pi / 18], 1), "index": np.stack([ks, rows, cols], 1),
                              "label": ok, "lifted": ok, "reason": np.where(ok, 0, 2)}))
    w.finish()
    return path


def test_validation_scenes_never_appear_in_training(synthetic_store):
    data = GraspDataModule(synthetic_store, TrainSettings(val_fraction=0.3), "grasp", augment=False)
    a = data.arrays.load()
    train_scenes = set(a.obs_scene[a.g_obs[a.grasps_of("train")]])
    val_scenes = set(a.obs_scene[a.g_obs[a.grasps_of("val")]])
    assert val_scenes and train_scenes and not train_scenes & val_scenes
    assert len(val_scenes) == 3


class _NaNFromSecondEpoch(GraspNetModule):
    def training_step(self, batch, batch_idx):
        if self.current_epoch >= 1:
            height, index, target, valid = batch
            batch = (height * float("nan"), index, target, valid)
        return super().training_step(batch, batch_idx)


def test_nan_loss_stops_training_and_keeps_the_last_good_checkpoint(synthetic_store, tmp_path, capsys):
    ts = TrainSettings(epochs=4, steps_per_epoch=3, batch_size=2, crop_px=16, val_fraction=0.3, threads=1)
    module = _NaNFromSecondEpoch(build_graspnet(TINY), ts.lr, ts.weight_decay)
    ckpt = tmp_path / "g.pt"
    result = fit(module, GraspDataModule(synthetic_store, ts, "grasp", False), ts, TINY, ckpt, tmp_path / "c.csv",
                 None)
    assert result["stopped_on_nan"] and len(result["history"]) == 1
    assert "non-finite loss" in capsys.readouterr().out
    net, _ = load_checkpoint(ckpt)
    out = net(torch.zeros(1, 1, SIZE, SIZE))
    assert torch.isfinite(out).all()
    assert all(torch.isfinite(p).all() for p in net.parameters())


def test_graspnet_learns_the_synthetic_task(synthetic_store, tmp_path):
    ts = TrainSettings(epochs=3, steps_per_epoch=40, batch_size=4, crop_px=16, val_fraction=0.3, threads=1,
                       lr=3e-3)
    module = GraspNetModule(build_graspnet(TINY), ts.lr, ts.weight_decay)
    result = fit(module, GraspDataModule(synthetic_store, ts, "grasp", False), ts, TINY, tmp_path / "g.pt",
                 tmp_path / "c.csv", None)
    assert result["history"][-1]["val_auc"] > 0.8  # on held-out scenes: success iff the grasp is on the object
