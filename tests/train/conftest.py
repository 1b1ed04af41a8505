"""Fixtures of the training tests: a tiny synthetic grasp store and tiny nets."""

import numpy as np
import pytest

from epg.data.store import Batch, GraspStoreWriter

SIZE = 32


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
