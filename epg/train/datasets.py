"""Training samples from the grasp store: GraspNet crops with their labelled entries, CriticNet 4-map inputs.

The store is opened lazily inside each process that reads it (DataLoader workers fork after the parent may have
touched it; NOTES: forked zarr handles can deadlock). The default store (a few hundred observations) is read
into memory once per process.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from epg.action_space import ActionSpace
from epg.data.store import GraspStore
from epg.models.augmentation import rotated_crop, rotation_augment
from epg.models.inputs import critic_inputs, crop_window
from epg.train.sampling import split_key


class StoreArrays:
    """The arrays a training process needs, read once from the store; ``split`` selects scenes."""

    def __init__(self, path: str | Path, val_fraction: float, seed: int, train_labels: int = 0):
        """``train_labels`` > 0: the training split is a fixed random subset of that many of its labelled grasps
        (seeded by ``seed``; the only labels training sees, inside crops too; all of them where the split holds
        fewer); validation is unchanged."""
        self.path, self.val_fraction, self.seed, self.train_labels = str(path), val_fraction, seed, train_labels
        self._loaded = False
        store = GraspStore(self.path)  # validates now, in the parent, so errors surface before training
        self.image_size = store.image_size
        self.pixel_size_m = float(store.root.attrs["pixel_size_m"])
        self.n_scenes = int(store.committed["scenes"])

    @property
    def space(self) -> ActionSpace:
        return ActionSpace(image_size=self.image_size, workspace_m=self.image_size * self.pixel_size_m)

    def load(self) -> StoreArrays:
        if self._loaded:
            return self
        s = GraspStore(self.path)
        self.height = s.load("obs/height")
        self.label = s.load("obs/label")
        self.obs_scene = s.load("obs/scene")
        self.g_obs = s.load("grasp/obs").astype(np.int64)
        self.g_index = s.load("grasp/index").astype(np.int64)
        self.g_pose = s.load("grasp/pose")
        self.g_label = s.load("grasp/label").astype(np.float32)
        self.g_target = s.load("grasp/target").astype(np.int64)
        self._loaded = True
        return self

    def val_scenes(self) -> np.ndarray:
        """Held-out scene ids: a fixed random share of the scenes (at least one)."""
        rng = np.random.default_rng(self.seed + 7919)
        n_val = max(1, int(round(self.val_fraction * self.n_scenes)))
        return np.sort(rng.choice(self.n_scenes, size=n_val, replace=False))

    def grasps_of(self, split: str) -> np.ndarray:
        self.load()
        val = np.isin(self.obs_scene[self.g_obs], self.val_scenes())
        ids = np.nonzero(val if split == "val" else ~val)[0]
        if split == "train" and 0 < self.train_labels < len(ids):
            # a store smaller than the size asked for (the smoke profile's) trains on all of it: the study's point
            # is then the full store's, and its metrics say how many labels it had (``train_labels``)
            ids = np.sort(np.random.default_rng([self.seed, 104729]).choice(ids, self.train_labels, replace=False))
        return ids

    def obs_of(self, split: str) -> np.ndarray:
        self.load()
        val = np.isin(self.obs_scene, self.val_scenes())
        return np.nonzero(val if split == "val" else ~val)[0]


class GraspCropDataset(Dataset):
    """GraspNet samples. Item: a height map crop (1, c, c) with every labelled entry of its observation inside the
    crop (padded to ``max_labels``): index (L, 3) as (channel, row, col), target (L,), valid (L,).

    With ``crop_px > 0`` the items are the split's labelled grasps and the crop is centred on the item's grasp;
    with ``crop_px = 0`` the items are the split's observations, whole. Keys come from an ``EpochSampler`` (or
    are plain item ids): random draws are seeded by (seed, epoch, item), so every epoch draws afresh and the
    result does not depend on the number of loader workers.
    """

    def __init__(self, arrays: StoreArrays, split: str, crop_px: int, max_labels: int, augment: bool, seed: int):
        self.a, self.split, self.crop, self.max_labels = arrays, split, crop_px, max_labels
        self.augment, self.seed = augment, seed
        self._by_obs = None

    @property
    def n_items(self) -> int:
        grasps, observations = self._index()
        return len(grasps if self.crop else observations)

    def __len__(self) -> int:
        return self.n_items

    def _index(self):
        if self._by_obs is None:
            a = self.a.load()
            self._grasps, self._obs = self.a.grasps_of(self.split), self.a.obs_of(self.split)
            # each observation's labels: only the split's (with ``train_labels``, only the kept subset's)
            order = self._grasps[np.argsort(a.g_obs[self._grasps], kind="stable")]
            self._by_obs = np.split(order, np.searchsorted(a.g_obs[order], np.arange(1, len(a.height))))
        return self._grasps, self._obs

    def __getitem__(self, key: int):
        a = self.a.load()
        grasps, observations = self._index()
        epoch, item = split_key(key, self.n_items)
        rng = np.random.default_rng([self.seed, epoch, item])
        if self.crop:
            g = grasps[item]
            o = int(a.g_obs[g])
            size, center_r, center_c = self.crop, int(a.g_index[g, 1]), int(a.g_index[g, 2])
        else:
            o = int(observations[item])
            size = a.image_size
            center_r = center_c = size // 2
        mine = self._by_obs[o]
        if self.augment and self.crop:
            # the crop of the scene rotated about the crop's centre, cut from a rotated window larger than its
            # diagonal: the neighbours that decided each label stay in its input (a rotated crop's corners would be
            # empty table)
            rot = rotated_crop(a.height[o], center_r, center_c, size, float(10 * rng.integers(36)), a.pixel_size_m,
                               grasp_index=tuple(a.g_index[mine].T))
            height = rot.images.astype(np.float32)
            (k, r, c), keep = rot.grasp_index, rot.grasp_valid
            k, r, c, y = k[keep], r[keep], c[keep], a.g_label[mine][keep]
        else:
            height = crop_window(a.height[o], center_r, center_c, size)
            top, left = center_r - size // 2, center_c - size // 2
            k, r, c = a.g_index[mine, 0], a.g_index[mine, 1] - top, a.g_index[mine, 2] - left
            inside = (r >= 0) & (r < size) & (c >= 0) & (c < size)
            k, r, c, y = k[inside], r[inside], c[inside], a.g_label[mine][inside]
        if self.augment and not self.crop:  # whole observations: rotated about the image centre
            space = ActionSpace(image_size=size, workspace_m=size * a.pixel_size_m)
            angle = float(10 * rng.integers(36))
            rot = rotation_augment(space, angle, images=height, grasp_index=(k, r, c))
            height = rot.images.astype(np.float32)
            (k, r, c), keep = rot.grasp_index, rot.grasp_valid
            k, r, c, y = k[keep], r[keep], c[keep], y[keep]
        if len(y) > self.max_labels:
            pick = rng.choice(len(y), self.max_labels, replace=False)
            k, r, c, y = k[pick], r[pick], c[pick], y[pick]
        index = np.zeros((self.max_labels, 3), np.int64)
        target = np.zeros(self.max_labels, np.float32)
        valid = np.zeros(self.max_labels, bool)
        n = len(y)
        index[:n] = np.stack([k, r, c], 1)
        target[:n], valid[:n] = y, True
        return torch.from_numpy(height[None].astype(np.float32)), torch.from_numpy(index), torch.from_numpy(target), \
            torch.from_numpy(valid)


class CriticDataset(Dataset):
    """CriticNet samples. Item: one of the split's labelled grasps; returns its inputs (4, c, c) and its label.
    Keys as for ``GraspCropDataset`` (augmentation seeded by (seed, epoch, item))."""

    def __init__(self, arrays: StoreArrays, split: str, crop_px: int, augment: bool, seed: int):
        self.a, self.split, self.crop, self.augment, self.seed = arrays, split, crop_px, augment, seed
        self._grasps = None

    def _ids(self) -> np.ndarray:
        if self._grasps is None:
            self._grasps = self.a.grasps_of(self.split)
        return self._grasps

    @property
    def n_items(self) -> int:
        return len(self._ids())

    def __len__(self) -> int:
        return self.n_items

    def __getitem__(self, key: int):
        a = self.a.load()
        ids = self._ids()
        epoch, item = split_key(key, len(ids))
        rng = np.random.default_rng([self.seed, epoch, item])
        g = ids[item]
        o = a.g_obs[g]
        if self.augment and self.crop:
            # the whole observation's maps rotated about the grasp, then cut to the crop (``rotated_crop``): no
            # empty corners where the scene's neighbours were
            full = critic_inputs(a.height[o], a.label[o], int(a.g_target[g]), a.g_pose[g], a.space, 0)
            row, col = a.space.xy_to_pixel(*a.g_pose[g][:2])
            rot = rotated_crop(full[:1], int(row), int(col), self.crop, float(10 * rng.integers(36)),
                               a.pixel_size_m, masks=full[1:])
            maps = np.concatenate([rot.images, rot.masks]).astype(np.float32)
        else:
            maps = critic_inputs(a.height[o], a.label[o], int(a.g_target[g]), a.g_pose[g], a.space, self.crop)
        if self.augment and not self.crop:
            size = maps.shape[-1]
            space = ActionSpace(image_size=size, workspace_m=size * a.pixel_size_m)
            angle = float(10 * rng.integers(36))
            rot = rotation_augment(space, angle, images=maps[:1], masks=maps[1:])
            maps = np.concatenate([rot.images, rot.masks]).astype(np.float32)
        return torch.from_numpy(maps), torch.tensor(a.g_label[g], dtype=torch.float32)
