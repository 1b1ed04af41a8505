"""CriticNet and draw_grasp: pixel conventions, rotation consistency, invariance of the score."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from epg.action_space import ActionSpace, rotate_image
from epg.gripper_geometry import GripperGeometry
from epg.models import CriticNet, CriticNetCNN, build_criticnet, draw_grasp, export_for_inference


@pytest.fixture(scope="module")
def net(small_settings):
    torch.manual_seed(0)
    return CriticNet(small_settings()).eval()


def random_poses(space: ActionSpace, n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    half = 0.4 * space.workspace_m
    return rng.uniform(-half, half, n), rng.uniform(-half, half, n), rng.uniform(-np.pi, np.pi, n)


def test_draw_grasp_footprint_follows_pixel_conventions():
    space, g = ActionSpace(image_size=128), GripperGeometry()
    img = draw_grasp(space, 0.0, 0.05, 0.0, g)  # closing axis along +x, centred 5 cm towards +y (upwards)
    assert img.shape == (128, 128) and img.dtype == np.float32
    assert set(np.unique(img)) == {0.0, 0.5, 1.0}
    rows, cols = np.nonzero(img)
    assert rows.mean() < 64  # +y is towards row 0
    x, y = space.pixel_to_xy(rows, cols)
    assert np.isclose(y.mean(), 0.05, atol=space.pixel_size_m)
    fx, _ = space.pixel_to_xy(0, np.nonzero(img == 1.0)[1])
    assert np.abs(fx).max() <= g.span_m / 2 and np.abs(fx).min() >= g.opening_m / 2  # fingers at the jaw ends
    assert np.abs(y - 0.05).max() < g.finger_width_m / 2
    # the footprint area matches the geometry
    p2 = space.pixel_size_m**2
    assert np.isclose((img == 1.0).sum() * p2, 2 * g.finger_thickness_m * g.finger_width_m, rtol=0.35)
    assert np.isclose((img == 0.5).sum() * p2, g.opening_m * g.finger_width_m, rtol=0.2)


def test_draw_grasp_batch_matches_single_and_is_symmetric_under_pi():
    space = ActionSpace(image_size=64)
    x, y, th = random_poses(space, 5)
    batch = draw_grasp(space, x, y, th)
    assert batch.shape == (5, 64, 64)
    for i in range(5):
        np.testing.assert_array_equal(batch[i], draw_grasp(space, x[i], y[i], th[i]))
    np.testing.assert_array_equal(draw_grasp(space, x, y, th + np.pi), batch)


def test_draw_grasp_clips_at_the_image_border():
    space = ActionSpace(image_size=64)
    img = draw_grasp(space, space.workspace_m / 2, 0.0, 0.0)  # centre on the right edge
    assert img[:, : 32].sum() == 0 and img[:, -1].sum() > 0


@pytest.mark.parametrize("quarter", [1, 2, 3])
def test_drawing_the_rotated_pose_equals_rotating_the_drawing(quarter):
    space = ActionSpace(image_size=96, center_xy=(0.3, -0.1))
    x, y, th = random_poses(space, 16, seed=quarter)
    x, y = x + 0.3, y - 0.1
    drawn = draw_grasp(space, x, y, th)
    rotated = draw_grasp(space, *space.rotate_pose(x, y, th, quarter * np.pi / 2))
    np.testing.assert_array_equal(rotated, rotate_image(drawn, 90 * quarter))


def critic_inputs(tools, size: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    space = tools.action_space(size)
    rows = []
    for _ in range(3):
        height, labels = tools.make_scene(rng, size, 5)
        target = labels == labels.max()
        r, c = np.argwhere(target).mean(axis=0)
        x, y = space.pixel_to_xy(r, c)
        grasp = draw_grasp(space, x, y, rng.uniform(0, np.pi))
        rows.append(np.stack([height, target, labels > 0, grasp]).astype(np.float32))
    return np.stack(rows)


def score(model, x: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        return model(torch.from_numpy(np.ascontiguousarray(x))).numpy()


@pytest.mark.parametrize("size", [16, 48])
def test_shapes(net, small_settings, size):
    x = np.zeros((2, 4, size, size), np.float32)
    assert score(net, x).shape == (2,)
    assert score(CriticNetCNN(small_settings()).eval(), x).shape == (2,)
    with pytest.raises(ValueError, match="4 input channels"):
        score(net, x[:, :3])


def test_factory(small_settings):
    assert isinstance(build_criticnet(small_settings()), CriticNet)
    assert isinstance(build_criticnet(small_settings(equivariant=False)), CriticNetCNN)


def test_score_invariant_to_180_degree_rotation_of_all_inputs(net, tools):
    x = critic_inputs(tools, 48)
    s, s_rot = score(net, x), score(net, rotate_image(x, 180))
    assert np.abs(s_rot - s).max() <= 1e-4 * max(np.abs(s).max(), 1e-3)
    # the score depends on the grasp: moving it changes the score, so invariance is not trivial
    moved = x.copy()
    moved[:, 3] = np.roll(x[:, 3], 7, axis=-1)
    assert np.abs(score(net, moved) - s).max() > 1e-3 * np.abs(s).max()


def test_export_matches_escnn(net, tools):
    x = critic_inputs(tools, 48, seed=1)
    np.testing.assert_allclose(score(export_for_inference(net), x), score(net, x), rtol=1e-5, atol=1e-6)
