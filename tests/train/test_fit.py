"""Step-1 training loop: NaN handling keeps the last good checkpoint; the datamodule splits by scene."""

import torch

from epg.models.checkpoint import load_checkpoint
from epg.models.configuration import ModelSettings
from epg.models.factory import build_graspnet
from epg.train.datamodule import GraspDataModule
from epg.train.fit import fit
from epg.train.modules import GraspNetModule
from epg.train.settings import TrainSettings

SIZE = 32  # the image size of the synthetic_store fixture (conftest.py)
TINY = ModelSettings(image_size=SIZE, grasp_widths=(4, 4), critic_widths=(2,), push_unet1_widths=(2, 2),
                     push_unet2_widths=(2, 2), push_graph_fields=2)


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


class _ScriptedValidation(GraspNetModule):
    """Validation losses from a script (and a copy of the weights at each validation), to test early stopping."""

    script = (0.9, 0.5, 0.6, 0.55, 0.4, 0.3)

    def on_validation_epoch_end(self) -> None:
        super().on_validation_epoch_end()
        if self.trainer.sanity_checking:
            return
        self.history[-1]["val_bce"] = self.script[len(self.history) - 1]
        self.weights = getattr(self, "weights", []) + [{k: v.clone() for k, v in self.net.state_dict().items()}]


def test_early_stopping_stops_after_patience_epochs_and_keeps_the_best_net(synthetic_store, tmp_path):
    """patience 2: the loss is lowest at epoch 2 (0.5) and not lower at epochs 3-4, so training stops after
    epoch 4 of the cap of 6 and the checkpoint holds epoch 2's net, not the last one."""
    ts = TrainSettings(epochs=6, steps_per_epoch=3, batch_size=2, crop_px=16, val_fraction=0.3, threads=1, lr=3e-2,
                       patience=2)
    module = _ScriptedValidation(build_graspnet(TINY), ts.lr, ts.weight_decay)
    ckpt = tmp_path / "g.pt"
    result = fit(module, GraspDataModule(synthetic_store, ts, "grasp", False), ts, TINY, ckpt, tmp_path / "c.csv",
                 None)
    assert len(result["history"]) == 4 and result["best"] == 1
    net, _ = load_checkpoint(ckpt)
    saved = net.state_dict()
    for k, v in module.weights[1].items():
        if k in saved:
            torch.testing.assert_close(saved[k], v)
    assert any(not torch.equal(saved[k], v) for k, v in module.weights[-1].items() if k in saved)


def test_without_patience_every_epoch_runs_and_the_last_net_is_kept(synthetic_store, tmp_path):
    ts = TrainSettings(epochs=4, steps_per_epoch=3, batch_size=2, crop_px=16, val_fraction=0.3, threads=1, lr=3e-2,
                       patience=0)
    module = _ScriptedValidation(build_graspnet(TINY), ts.lr, ts.weight_decay)
    result = fit(module, GraspDataModule(synthetic_store, ts, "grasp", False), ts, TINY, tmp_path / "g.pt",
                 tmp_path / "c.csv", None)
    assert len(result["history"]) == 4 and result["best"] == 3


def test_train_labels_keeps_a_fixed_subset_of_training_labels_and_the_validation_set(synthetic_store):
    """The sample-efficiency study's sizes: only the kept labels are items and inside crops; validation is
    unchanged; a size larger than the split trains on all of it."""
    import numpy as np

    from epg.train.datasets import GraspCropDataset, StoreArrays

    full = StoreArrays(synthetic_store, 0.3, 0)
    some = StoreArrays(synthetic_store, 0.3, 0, train_labels=50)
    kept = some.grasps_of("train")
    assert len(kept) == 50 and set(kept) <= set(full.grasps_of("train"))
    np.testing.assert_array_equal(kept, StoreArrays(synthetic_store, 0.3, 0, train_labels=50).grasps_of("train"))
    np.testing.assert_array_equal(some.grasps_of("val"), full.grasps_of("val"))
    ds = GraspCropDataset(some, "train", 16, 256, False, 0)
    assert ds.n_items == 50
    labels_seen = sum(int(ds[i][3].sum()) for i in range(ds.n_items))
    a = some.load()
    per_obs = {o: int((a.g_obs[kept] == o).sum()) for o in set(a.g_obs[kept])}
    assert labels_seen <= sum(per_obs[int(a.g_obs[g])] for g in kept)  # never a dropped grasp's label
    dropped = np.setdiff1d(full.grasps_of("train"), kept)
    assert not set(np.concatenate([m for m in ds._by_obs])) & set(dropped)
    assert len(StoreArrays(synthetic_store, 0.3, 0, train_labels=10**6).grasps_of("train")) == \
        len(full.grasps_of("train"))
