"""LightningDataModule over the grasp store for the two step-1 nets (validation split by scene)."""

from __future__ import annotations

from pathlib import Path

import lightning as L
import numpy as np
from torch.utils.data import DataLoader

from epg.train.datasets import CriticDataset, GraspCropDataset, StoreArrays
from epg.train.sampling import EpochSampler
from epg.train.settings import TrainSettings

CRITIC_VAL_SAMPLES = 2000  # held-out grasps scored after every epoch (a fixed random subset)


class GraspDataModule(L.LightningDataModule):
    """``kind="grasp"``: GraspNet crops (train) and whole held-out observations (val); ``kind="critic"``:
    CriticNet's 4-map inputs of single grasps. The store is validated and read here, in the parent process (the
    split sizes fix the samplers); DataLoader workers read it again themselves (forked zarr handles can
    deadlock)."""

    def __init__(self, store: str | Path, settings: TrainSettings, kind: str, augment: bool):
        super().__init__()
        if kind not in ("grasp", "critic"):
            raise ValueError(f"kind must be 'grasp' or 'critic', got {kind!r}")
        self.s, self.kind, self.augment = settings, kind, augment
        self.arrays = StoreArrays(store, settings.val_fraction, settings.seed, settings.train_labels)
        s = settings
        if kind == "grasp":
            self.train_ds = GraspCropDataset(self.arrays, "train", s.crop_px, s.max_labels_per_crop, augment, s.seed)
            self.val_ds = GraspCropDataset(self.arrays, "val", 0, 8192, False, s.seed + 1)
            val_items = np.arange(self.val_ds.n_items)  # every held-out observation, whole
        else:
            self.train_ds = CriticDataset(self.arrays, "train", s.crop_px, augment, s.seed)
            self.val_ds = CriticDataset(self.arrays, "val", s.crop_px, False, s.seed + 1)
            n_val = min(CRITIC_VAL_SAMPLES, self.val_ds.n_items)  # a fixed random subset, without replacement
            val_items = np.sort(np.random.default_rng(s.seed + 1).choice(self.val_ds.n_items, n_val, replace=False))
        n = self.train_ds.n_items
        if n == 0 or len(val_items) == 0:
            what = "observations" if kind == "grasp" and not s.crop_px else "grasps"
            raise ValueError(f"{store}: the {'training' if n == 0 else 'validation'} split has no {what}; "
                             f"collect more scenes or change val_fraction")
        self.n_train = n
        self.train_sampler = self.sampler_for(0, 1)
        self.val_items = val_items.tolist()

    def sampler_for(self, rank: int, world: int) -> EpochSampler:
        """The training sampler of one DDP rank: ``steps_per_epoch`` batches per rank (0: one pass over the
        training set per epoch, shared out between the ranks), drawn from the single-device stream."""
        s, n = self.s, self.n_train
        length = s.steps_per_epoch * s.batch_size * world if s.steps_per_epoch else n
        if length < world:
            raise ValueError(f"{world} DDP ranks but the training split has only {n} items")
        return EpochSampler(n, length, s.seed, rank, world)

    def _loader(self, ds, sampler) -> DataLoader:
        return DataLoader(ds, batch_size=self.s.batch_size, sampler=sampler, num_workers=self.s.num_workers,
                          persistent_workers=self.s.num_workers > 0)

    def train_dataloader(self) -> DataLoader:
        trainer = getattr(self, "trainer", None)
        if trainer is not None and trainer.world_size > 1:  # DDP: this rank's share (Lightning does not re-wrap it)
            self.train_sampler = self.sampler_for(trainer.global_rank, trainer.world_size)
        return self._loader(self.train_ds, self.train_sampler)

    def val_dataloader(self) -> DataLoader:
        return self._loader(self.val_ds, self.val_items)
