"""Every epoch draws fresh training samples, reproducibly, whatever the number of loader workers."""

import numpy as np
import pytest
import torch

from epg.train.datamodule import GraspDataModule
from epg.train.sampling import EpochSampler
from epg.train.settings import TrainSettings


def _epoch_batches(data, epoch):
    data.train_sampler.set_epoch(epoch)
    return [b for b in data.train_dataloader()]


def _same(a, b):
    return len(a) == len(b) and all(all(torch.equal(x, y) for x, y in zip(p, q, strict=True))
                                    for p, q in zip(a, b, strict=True))


@pytest.mark.parametrize("kind", ["grasp", "critic"])
def test_two_epochs_train_on_different_samples(synthetic_store, kind):
    s = TrainSettings(steps_per_epoch=3, batch_size=4, crop_px=16, val_fraction=0.3)
    data = GraspDataModule(synthetic_store, s, kind, augment=True)
    e0, e1 = _epoch_batches(data, 0), _epoch_batches(data, 1)
    assert not _same(e0, e1)
    # the items differ, not only the augmentation: the epochs' item sets are disjoint until the data is used up
    items0, items1 = data.train_sampler.items_of(0), data.train_sampler.items_of(1)
    assert not set(items0) & set(items1)


@pytest.mark.parametrize("kind", ["grasp", "critic"])
def test_epochs_are_reproducible_and_independent_of_loader_workers(synthetic_store, kind):
    s = TrainSettings(steps_per_epoch=2, batch_size=4, crop_px=16, val_fraction=0.3)
    ref = GraspDataModule(synthetic_store, s, kind, augment=True)
    again = GraspDataModule(synthetic_store, s, kind, augment=True)
    workers = GraspDataModule(synthetic_store, TrainSettings(**{**s.__dict__, "num_workers": 2}), kind, augment=True)
    for epoch in (0, 3):
        a = _epoch_batches(ref, epoch)
        assert _same(a, _epoch_batches(again, epoch))
        assert _same(a, _epoch_batches(workers, epoch))


def test_iterating_without_set_epoch_also_moves_on():
    sampler = EpochSampler(n_items=50, length=7, seed=3)
    first, second = list(sampler), list(sampler)
    assert first != second and len(first) == len(second) == 7


def test_stream_uses_every_item_once_before_any_repeats():
    sampler = EpochSampler(n_items=23, length=5, seed=0)
    stream = np.concatenate([sampler.items_of(e) for e in range(9)])  # 45 draws: one full pass and 22 more
    assert sorted(stream[:23]) == list(range(23))
    assert len(set(stream[23:46])) == len(stream[23:46])


def test_one_pass_per_epoch_is_a_permutation_that_changes():
    """steps_per_epoch = 0 (the paper profile's "N epochs over the store"): each epoch is a permutation."""
    sampler = EpochSampler(n_items=40, length=40, seed=1)
    e0, e1 = sampler.items_of(0), sampler.items_of(1)
    assert sorted(e0) == sorted(e1) == list(range(40)) and not np.array_equal(e0, e1)


def test_full_pass_epoch_in_the_datamodule_covers_every_training_grasp_once(synthetic_store):
    s = TrainSettings(steps_per_epoch=0, batch_size=8, val_fraction=0.3, crop_px=16)
    data = GraspDataModule(synthetic_store, s, "critic", augment=False)
    n = data.train_ds.n_items
    assert len(data.train_sampler) == n and sorted(data.train_sampler.items_of(2)) == list(range(n))


def test_lightning_fit_feeds_fresh_items_every_epoch(synthetic_store, tmp_path):
    """Through the real Trainer (which calls the sampler's set_epoch): the epochs' item sets are disjoint."""
    from epg.models.configuration import ModelSettings
    from epg.models.factory import build_graspnet
    from epg.train.fit import fit
    from epg.train.modules import GraspNetModule

    s = TrainSettings(epochs=2, steps_per_epoch=2, batch_size=2, crop_px=16, val_fraction=0.3, threads=1)
    data = GraspDataModule(synthetic_store, s, "grasp", augment=False)
    seen = []
    original = data.train_ds.__class__.__getitem__

    class Recording(data.train_ds.__class__):
        def __getitem__(self, key):
            seen.append(int(key))
            return original(self, key)

    data.train_ds.__class__ = Recording
    ms = ModelSettings(image_size=32, grasp_widths=(4, 4))
    fit(GraspNetModule(build_graspnet(ms), 1e-3, 0.0), data, s, ms, tmp_path / "g.pt", tmp_path / "curve.csv", None)
    n = data.train_ds.n_items
    epochs = [{k % n for k in seen if k // n == e} for e in (0, 1)]
    assert len(seen) == 8 and all(len(e) == 4 for e in epochs) and not epochs[0] & epochs[1]
