"""LightningDataModule over the grasp store for the two step-1 nets (validation split by scene)."""

from __future__ import annotations

from pathlib import Path

import lightning as L
from torch.utils.data import DataLoader

from epg.train.datasets import CriticDataset, GraspCropDataset, StoreArrays
from epg.train.settings import TrainSettings

CRITIC_VAL_SAMPLES = 2000  # held-out grasps scored after every epoch (a fixed random subset)


class GraspDataModule(L.LightningDataModule):
    """``kind="grasp"``: GraspNet crops (train) and whole held-out observations (val); ``kind="critic"``:
    CriticNet's 4-map inputs of single grasps. The store is validated here, in the parent process, and read
    lazily by each DataLoader worker."""

    def __init__(self, store: str | Path, settings: TrainSettings, kind: str, augment: bool):
        super().__init__()
        if kind not in ("grasp", "critic"):
            raise ValueError(f"kind must be 'grasp' or 'critic', got {kind!r}")
        self.s, self.kind, self.augment = settings, kind, augment
        self.arrays = StoreArrays(store, settings.val_fraction, settings.seed)
        s = settings
        if kind == "grasp":
            steps = s.steps_per_epoch or max(1, len(self.arrays.obs_of("train")) // s.batch_size)
            self.train_ds = GraspCropDataset(self.arrays, "train", s.crop_px, s.max_labels_per_crop, augment,
                                             steps * s.batch_size, s.seed)
            self.val_ds = GraspCropDataset(self.arrays, "val", 0, 8192, False, None, s.seed + 1)
        else:
            steps = s.steps_per_epoch or max(1, len(self.arrays.grasps_of("train")) // s.batch_size)
            self.train_ds = CriticDataset(self.arrays, "train", s.crop_px, augment, steps * s.batch_size, s.seed)
            n_val = min(CRITIC_VAL_SAMPLES, len(self.arrays.grasps_of("val")))
            self.val_ds = CriticDataset(self.arrays, "val", s.crop_px, False, n_val, s.seed + 1)

    def _loader(self, ds) -> DataLoader:
        return DataLoader(ds, batch_size=self.s.batch_size, shuffle=False, num_workers=self.s.num_workers,
                          persistent_workers=self.s.num_workers > 0)

    def train_dataloader(self) -> DataLoader:
        return self._loader(self.train_ds)

    def val_dataloader(self) -> DataLoader:
        return self._loader(self.val_ds)
