"""The twins' augmented training items keep their labels true: a rotated crop's grasps still land on the object
whose outcome they record, and CriticNet's maps stay centred on the grasp."""

import numpy as np

from epg.train.datasets import CriticDataset, GraspCropDataset, StoreArrays


def test_augmented_grasp_crops_keep_each_success_on_its_object(synthetic_store):
    # the synthetic scenes' grasps succeed exactly on the object: after any rotation a successful grasp's pixel
    # must still show the object (height > 0)
    ds = GraspCropDataset(StoreArrays(synthetic_store, 0.0, 0), "train", 16, 64, augment=True, seed=0)
    on, positives = 0, 0
    for key in range(ds.n_items):
        height, index, target, valid = ds[key]
        for (_, r, c), y in zip(index[valid].tolist(), target[valid].tolist(), strict=True):
            if y > 0.5:
                positives += 1
                on += bool(height[0, r, c] > 0)
    assert positives > 50 and on / positives > 0.95, (on, positives)


def test_augmented_critic_maps_are_the_crop_of_the_rotated_scene(synthetic_store):
    # the items whose drawn angle is a quarter turn: exactly the crop, centred on the grasp, of the whole
    # observation's maps rotated about the grasp
    from epg.action_space import rotate_image
    from epg.models.inputs import critic_inputs, crop_window

    arrays = StoreArrays(synthetic_store, 0.0, 0)
    ds = CriticDataset(arrays, "train", 16, augment=True, seed=0)
    a = arrays.load()
    checked = 0
    for key in range(ds.n_items):
        angle = float(10 * np.random.default_rng([0, 0, key]).integers(36))  # the item's draw (epoch 0)
        maps, label = ds[key]
        if label > 0.5:  # a successful grasp's centre is on the target: the target mask at the crop's centre
            assert maps[1, 7:9, 7:9].max() > 0.5
        if angle % 90:
            continue
        g = ds._ids()[key]
        o = a.g_obs[g]
        full = critic_inputs(a.height[o], a.label[o], int(a.g_target[g]), a.g_pose[g], a.space, 0)
        row, col = (int(v) for v in a.space.xy_to_pixel(*a.g_pose[g][:2]))
        # crop_window's centre is the corner between pixels row-1, row and col-1, col: where that corner goes
        block = np.zeros(full.shape[-2:], np.float32)
        block[row - 1:row + 1, col - 1:col + 1] = 1
        rows, cols = np.nonzero(rotate_image(block, angle) > 0.5)
        expected = crop_window(rotate_image(full, angle), int(rows.max()), int(cols.max()), 16)
        np.testing.assert_array_equal(maps.numpy(), expected)
        checked += 1
    assert checked >= 10


def test_augmented_crops_keep_the_neighbours_of_a_crowded_scene(tmp_path):
    # a table covered wall to wall (a flat 2 cm layer) with a block on it: whatever the angle, every pixel of an
    # augmented crop shows the scene; a crop rotated about its own centre had empty-table corners there, which
    # erased the neighbours that decided the grasp's outcome
    from epg.data.store import Batch, GraspStoreWriter

    size, n = 48, 30  # grasps 13 px or more from the edges: a rotation brings in nothing from outside the image
    path = tmp_path / "crowded.zarr"
    w = GraspStoreWriter(path, {"synthetic": True}, size, 0.4 / size, False, ["cube"])
    rng = np.random.default_rng(0)
    for scene in range(2):
        height = np.full((1, size, size), 0.02, np.float32)
        height[0, 20:28, 20:28] = 0.05
        label = np.ones((1, size, size), np.uint8)
        rows, cols, ks = rng.integers(13, 36, n), rng.integers(13, 36, n), rng.integers(0, 18, n)
        x, y = (cols + 0.5 - size / 2) * 0.4 / size, (size / 2 - rows - 0.5) * 0.4 / size
        objects = np.full((1, 40), -1, np.int16)
        objects[0, 0] = 0
        ok = np.ones(n, np.uint8)
        w.append(Batch(1, obs={"height": height, "label": label, "objects": objects, "scene": np.r_[scene],
                               "step": np.r_[0], "seed": np.r_[scene], "n_objects": np.r_[1]},
                       grasp={"obs": np.zeros(n, np.int64), "target": np.ones(n), "pose":
                              np.stack([x, y, ks * np.pi / 18], 1), "index": np.stack([ks, rows, cols], 1),
                              "label": ok, "lifted": ok, "reason": np.zeros(n)}))
    w.finish()
    arrays = StoreArrays(path, 0.0, 0)
    grasps = GraspCropDataset(arrays, "train", 16, 64, augment=True, seed=0)
    critic = CriticDataset(arrays, "train", 16, augment=True, seed=0)
    for key in range(grasps.n_items):
        height = grasps[key][0]
        assert (height > 0.019).all(), key
        maps = critic[key][0]
        assert (maps[0] > 0.019).all() and (maps[2] > 0.5).all(), key  # height and the all-object mask
