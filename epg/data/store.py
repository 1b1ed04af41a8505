"""The grasp dataset store: one Zarr (v3) root, chunked along the sample axis, sharded, resumable.

Layout (schema version 1)::

    attrs: kind, schema_version, settings, fingerprint, committed {scenes, observations, grasps},
           object_names (library names; obs/objects indexes into it), image_size, pixel_size_m, workspace_m
    obs/height      (N, H, W)    float32  height map, metres above the table
    obs/label       (N, H, W)    uint8    0 = table, k = the scene's k-th object
    obs/rgb         (N, H, W, 3) uint8    only when collect.rgb is true
    obs/objects     (N, 40)      int16    library index of label k in column k-1, -1 where no object
    obs/scene, obs/step, obs/seed, obs/n_objects   (N,)  scene id, observation step in the scene, scene seed, count
    grasp/obs       (M,) int32   row of obs/* the grasp was tried on
    grasp/target    (M,) uint8   label of the object the grasp was sampled for
    grasp/pose      (M, 3) float32  x, y (metres), theta (radians, closing axis, [0, pi))
    grasp/index     (M, 3) int16    orientation channel, row, col (epg.action_space)
    grasp/label     (M,) uint8   1 if the target was lifted and held
    grasp/lifted    (M,) uint8   label of the object actually lifted, 0 if none
    grasp/reason    (M,) uint8   index into GRASP_REASONS

Crash safety: rows are appended first and the ``committed`` counts are written last; opening a store for writing
truncates every array to the committed counts, so a killed writer loses at most the scenes of its last batch.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from epg.data.location import StoreLocation

SCHEMA_VERSION = 1
KIND = "epg-grasp-store"
MAX_OBJECTS = 40
GRASP_REASONS = ("lifted", "wrong_object", "empty", "collision", "outside", "missed", "slipped")

CHUNK_BYTES = 2**20  # about 1 MB per chunk (before compression), along the sample axis only
CHUNKS_PER_SHARD = 8  # appending rewrites the last shard: small shards keep that cheap; a paper-size store is
# still only a few hundred files


def _obs_arrays(h: int, w: int, rgb: bool) -> dict:
    """name -> (dtype, trailing shape) of the observation arrays."""
    arrays = {"obs/height": ("float32", (h, w)), "obs/label": ("uint8", (h, w)),
              "obs/objects": ("int16", (MAX_OBJECTS,)), "obs/scene": ("int32", ()), "obs/step": ("int16", ()),
              "obs/seed": ("int64", ()), "obs/n_objects": ("int16", ())}
    if rgb:
        arrays["obs/rgb"] = ("uint8", (h, w, 3))
    return arrays


GRASP_ARRAYS = {"grasp/obs": ("int32", ()), "grasp/target": ("uint8", ()), "grasp/pose": ("float32", (3,)),
                "grasp/index": ("int16", (3,)), "grasp/label": ("uint8", ()), "grasp/lifted": ("uint8", ()),
                "grasp/reason": ("uint8", ())}


def chunk_rows(dtype: str, tail: tuple[int, ...]) -> int:
    return max(1, CHUNK_BYTES // (np.dtype(dtype).itemsize * int(np.prod(tail, dtype=np.int64))))


class StoreError(ValueError):
    """A store that is missing, of the wrong kind or schema, truncated or corrupt; the message names the array."""


@dataclass
class Batch:
    """Rows to append: ``obs`` and ``grasp`` map array names (without prefix) to arrays; grasp["obs"] counts from 0
    within the batch and is shifted on append."""

    scenes: int
    obs: dict[str, np.ndarray]
    grasp: dict[str, np.ndarray]


class GraspStoreWriter:
    def __init__(self, path: str | Path, settings: dict, image_size: int, pixel_size_m: float, rgb: bool,
                 object_names: list[str]):
        self.path = StoreLocation(path)
        fingerprint = json.dumps(settings, sort_keys=True)
        self.resumed = False
        if self.path.exists():
            try:
                root = self.path.open_group("r+")
                same = root.attrs.get("kind") == KIND and root.attrs.get("fingerprint") == fingerprint and \
                    root.attrs.get("schema_version") == SCHEMA_VERSION
            except Exception as e:
                if self.path.is_url:  # a network, permission or credentials error must not delete a store
                    raise StoreError(f"{self.path}: cannot open the store to resume it ({e}); nothing was "
                                     f"deleted. Fix the access, or remove the store yourself to start over") from e
                same = False  # a local folder that is not a readable store: start over
            if not same:
                self.path.remove()
            else:
                self.root = root
                self.resumed = True
        if not self.resumed:
            self.root = self.path.open_group("w")
            specs = {**_obs_arrays(image_size, image_size, rgb), **GRASP_ARRAYS}
            for name, (dtype, tail) in specs.items():
                rows = chunk_rows(dtype, tail)
                self.root.create_array(name, shape=(0, *tail), dtype=dtype, chunks=(rows, *tail),
                                       shards=(rows * CHUNKS_PER_SHARD, *tail), fill_value=0)
            self.root.attrs.update({
                "kind": KIND, "schema_version": SCHEMA_VERSION, "settings": settings, "fingerprint": fingerprint,
                "image_size": image_size, "pixel_size_m": pixel_size_m, "rgb": rgb,
                "object_names": list(object_names), "grasp_reasons": list(GRASP_REASONS),
                "committed": {"scenes": 0, "observations": 0, "grasps": 0}, "complete": False,
            })
        self.committed = dict(self.root.attrs["committed"])
        self._truncate()

    def _truncate(self) -> None:
        """Drop rows past the committed counts (what a killed writer left half-written)."""
        for group, count in (("obs", self.committed["observations"]), ("grasp", self.committed["grasps"])):
            for _name, arr in self.root[group].arrays():
                if arr.shape[0] != count:
                    arr.resize((count, *arr.shape[1:]))

    def append(self, batch: Batch) -> None:
        n_obs = self.committed["observations"]
        grasp = dict(batch.grasp)
        grasp["obs"] = grasp["obs"].astype(np.int64) + n_obs
        for group, rows in (("obs", batch.obs), ("grasp", grasp)):
            for name, arr in self.root[group].arrays():
                new = np.asarray(rows[name], dtype=arr.dtype)
                start = arr.shape[0]
                arr.resize((start + new.shape[0], *arr.shape[1:]))
                if new.shape[0]:
                    arr[start:] = new
        self.committed = {"scenes": self.committed["scenes"] + batch.scenes,
                          "observations": n_obs + len(batch.obs["scene"]),
                          "grasps": self.committed["grasps"] + len(grasp["obs"])}
        self.root.attrs["committed"] = self.committed  # written last: this is the commit

    def finish(self) -> None:
        self.root.attrs["complete"] = True


class GraspStore:
    """Read-only, validated view of a store. Arrays are zarr arrays (lazy); ``load(name)`` reads one whole."""

    def __init__(self, path: str | Path, require_complete: bool = True):
        try:
            self.path = StoreLocation(path)
            found = self.path.exists()
        except Exception as e:  # a bad URL, a missing fsspec backend, credentials
            raise StoreError(f"{path}: cannot reach the store ({e})") from e
        if not found:
            raise StoreError(f"{self.path}: no grasp store here (run `dvc repro collect` first)")
        try:
            self.root = self.path.open_group("r")
        except Exception as e:
            raise StoreError(f"{self.path}: not a readable Zarr store ({e})") from e
        a = self.root.attrs
        if a.get("kind") != KIND:
            raise StoreError(f"{self.path}: not an EPG grasp store (attribute kind={a.get('kind')!r})")
        if a.get("schema_version") != SCHEMA_VERSION:
            raise StoreError(f"{self.path}: schema version {a.get('schema_version')} but this code reads "
                             f"{SCHEMA_VERSION}; recollect with `dvc repro collect`")
        if require_complete and not a.get("complete", False):
            raise StoreError(f"{self.path}: collection did not finish (committed {a.get('committed')}); "
                             "rerun `dvc repro collect` to resume it")
        self.committed = a["committed"]
        self.image_size = int(a["image_size"])
        self.object_names = list(a["object_names"])
        h = self.image_size
        expected = {**_obs_arrays(h, h, bool(a["rgb"])), **GRASP_ARRAYS}
        for name, (dtype, tail) in expected.items():
            rows = self.committed["observations"] if name.startswith("obs/") else self.committed["grasps"]
            try:
                arr = self.root[name]
            except KeyError:
                raise StoreError(f"{self.path}: array {name} is missing") from None
            if arr.dtype != np.dtype(dtype):
                raise StoreError(f"{self.path}: array {name} has dtype {arr.dtype}, expected {dtype}")
            if tuple(arr.shape) != (rows, *tail):
                raise StoreError(f"{self.path}: array {name} has shape {tuple(arr.shape)}, expected "
                                 f"{(rows, *tail)} (store truncated or corrupt)")
        self.n_obs, self.n_grasps = self.committed["observations"], self.committed["grasps"]
        if self.n_grasps == 0:
            raise StoreError(f"{self.path}: the store holds no grasps")
        obs_idx = self.load("grasp/obs")
        if obs_idx.min() < 0 or obs_idx.max() >= self.n_obs:
            raise StoreError(f"{self.path}: array grasp/obs points outside obs/* (corrupt)")

    def __getitem__(self, name: str):
        return self.root[name]

    def load(self, name: str) -> np.ndarray:
        try:
            return self.root[name][:]
        except Exception as e:
            raise StoreError(f"{self.path}: cannot read array {name} ({e})") from e

    @property
    def settings(self) -> dict:
        return dict(self.root.attrs["settings"])
