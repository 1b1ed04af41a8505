"""rotation_augment: rotated labels stay on the rotated action maps."""

from __future__ import annotations

import numpy as np
import pytest

from epg.action_space import ActionSpace, rotate_image
from epg.models import random_rotation_deg, rotation_augment


def impulse_maps(space: ActionSpace, n: int, index) -> np.ndarray:
    maps = np.zeros((n, space.image_size, space.image_size), np.float32)
    maps[index] = 1.0
    return maps


@pytest.mark.parametrize("angle", [90, 180, 270, -90])
def test_exact_angles_move_labels_like_the_map_rotation(angle):
    space = ActionSpace(image_size=32)
    rng = np.random.default_rng(angle % 360)
    for _ in range(20):
        g = (rng.integers(18), rng.integers(32), rng.integers(32))
        p = (rng.integers(18), rng.integers(32), rng.integers(32)) if angle == 180 else None  # 90: not a push step
        out = rotation_augment(space, angle, grasp_index=g, push_index=p)
        rotated_g = space.rotate_grasp_map(impulse_maps(space, 18, g), angle)
        assert out.grasp_valid and rotated_g[tuple(int(v) for v in out.grasp_index)] == 1.0
        if p is not None:
            rotated_p = space.rotate_push_map(impulse_maps(space, 18, p), angle)
            assert out.push_valid and rotated_p[tuple(int(v) for v in out.push_index)] == 1.0


def test_other_angles_follow_the_interpolated_image_and_flag_labels_that_leave():
    space = ActionSpace(image_size=64)
    image = np.zeros((64, 64), np.float32)
    image[20:24, 40:44] = 1.0  # a small blob; its label sits on its centre pixel
    labels = (np.array([3]), np.array([22]), np.array([42]))
    out = rotation_augment(space, 40, images=image[None], masks=(image > 0)[None], grasp_index=labels)
    r, c = np.argwhere(out.masks[0]).mean(axis=0)
    assert abs(out.grasp_index[1][0] - r) <= 1.0 and abs(out.grasp_index[2][0] - c) <= 1.0
    assert out.grasp_index[0][0] == 7 and out.grasp_valid.all()
    assert out.images.shape == (1, 64, 64) and out.masks.dtype == np.bool_
    corner = rotation_augment(space, 40, push_index=(np.array([0]), np.array([0]), np.array([0])))
    assert not corner.push_valid[0] and corner.push_index[0][0] == 2


def test_continuous_poses_and_bad_angles():
    space = ActionSpace(image_size=32)
    out = rotation_augment(space, 90, grasp_pose=(0.1, 0.0, 0.2))
    np.testing.assert_allclose([out.grasp_pose[0], out.grasp_pose[1], out.grasp_pose[2]],
                               [0.0, 0.1, 0.2 + np.pi / 2], atol=1e-12)
    with pytest.raises(ValueError, match="multiple"):
        rotation_augment(space, 10, push_index=(np.array([0]), np.array([3]), np.array([3])))


def test_random_rotation_deg():
    rng = np.random.default_rng(0)
    angles = {random_rotation_deg(rng, 20.0) for _ in range(200)}
    assert angles <= set(np.arange(0, 360, 20.0)) and len(angles) > 10
    assert {random_rotation_deg(rng, 10.0, exact_only=True) for _ in range(50)} == {0.0, 90.0, 180.0, 270.0}
    assert {random_rotation_deg(rng, 20.0, exact_only=True) for _ in range(50)} == {0.0, 180.0}
    assert np.array_equal(rotate_image(np.eye(4), 0.0), np.eye(4))


def _scene(size=40, seed=0):
    rng = np.random.default_rng(seed)
    height = rng.uniform(0.0, 0.05, (size, size)).astype(np.float32)
    labels = rng.integers(0, 5, (size, size)).astype(np.int32)
    return height, labels


def _block_centre(size: int, row: int, col: int, angle_deg: float) -> tuple[int, int]:
    """Where crop_window's centre (the corner between pixels row-1, row and col-1, col) goes when the whole image
    rotates: the bottom-right pixel of the 2x2 block it ends up between."""
    block = np.zeros((size, size), np.float32)
    block[row - 1:row + 1, col - 1:col + 1] = 1
    rows, cols = np.nonzero(rotate_image(block, angle_deg) > 0.5)
    return int(rows.max()), int(cols.max())


@pytest.mark.parametrize("angle", [90.0, 180.0, 270.0])
def test_a_rotated_crop_at_quarter_turns_is_the_crop_of_the_rotated_scene(angle):
    from epg.models.augmentation import rotated_crop
    from epg.models.inputs import crop_window

    height, labels = _scene()
    row, col, size = 9, 27, 16
    rng = np.random.default_rng(1)
    index = (rng.integers(0, 18, 300), rng.integers(0, 40, 300), rng.integers(0, 40, 300))
    got = rotated_crop(height, row, col, size, angle, 0.01, masks=labels, grasp_index=index)
    r2, c2 = _block_centre(40, row, col, angle)
    np.testing.assert_array_equal(got.images, crop_window(rotate_image(height, angle), r2, c2, size))
    np.testing.assert_array_equal(got.masks, crop_window(rotate_image(labels, angle), r2, c2, size))
    # the labels: the whole scene's, rotated, in that crop's frame
    full = rotation_augment(ActionSpace(image_size=40, workspace_m=0.4), angle, grasp_index=index)
    k, r, c = full.grasp_index
    r, c = r - (r2 - size // 2), c - (c2 - size // 2)
    inside = full.grasp_valid & (r >= 0) & (r < size) & (c >= 0) & (c < size)
    assert got.grasp_valid.sum() == inside.sum() > 0
    for a, b in zip(got.grasp_index, (k, r, c), strict=True):
        np.testing.assert_array_equal(a[got.grasp_valid], b[inside])
    # each kept label still sits on the object it was measured on
    kr, kc = got.grasp_index[1][got.grasp_valid], got.grasp_index[2][got.grasp_valid]
    np.testing.assert_array_equal(got.masks[kr, kc], labels[index[1][got.grasp_valid], index[2][got.grasp_valid]])


def test_a_rotated_crop_keeps_the_scenes_neighbours_at_any_angle():
    # a table covered wall to wall: every pixel of a rotated crop comes from the scene, none from a rotated crop's
    # empty corners (which read as empty table, and erased the neighbours that made a grasp fail)
    from epg.models.augmentation import rotated_crop
    from epg.models.inputs import crop_window

    height = np.full((64, 64), 0.03, np.float32)
    labels = np.ones((64, 64), np.int32)
    for angle in (10.0, 30.0, 45.0, 130.0):
        got = rotated_crop(height, 32, 30, 24, angle, 0.01, masks=labels)
        assert (got.images > 0.029).all() and (got.masks == 1).all(), angle
        # rotating the crop itself leaves its corners empty
        old = rotation_augment(ActionSpace(image_size=24, workspace_m=0.24), angle,
                               images=crop_window(height, 32, 30, 24))
        assert (old.images == 0).sum() > 10, angle
    # a grasp label rotates with its object: on the object's rotated centre
    labels = np.zeros((64, 64), np.int32)
    labels[20:24, 36:40] = 2
    got = rotated_crop(labels.astype(np.float32), 30, 30, 32, 40.0, 0.01, masks=labels,
                       grasp_index=(np.r_[3], np.r_[22], np.r_[38]))
    assert got.grasp_valid[0] and got.masks[got.grasp_index[1][0], got.grasp_index[2][0]] == 2
    assert got.grasp_index[0][0] == 7  # 40 degrees: four 10-degree channels further
