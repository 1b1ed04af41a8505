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
