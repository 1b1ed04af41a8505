"""GraspNet: shapes, exact 180-degree equivariance, approximate 60-degree equivariance with a failing control."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from epg.action_space import rotate_image
from epg.models import GraspNet, GraspNetCNN, build_graspnet, export_for_inference

LOOSE_60 = 0.15  # measured 0.04 here (48 px); the wrong channel shift gives 0.42, perturbed filters 0.82


@pytest.fixture(scope="module")
def net(small_settings):
    torch.manual_seed(0)
    return GraspNet(small_settings()).eval()


@pytest.fixture(scope="module")
def heights(tools):
    rng = np.random.default_rng(0)
    return np.stack([tools.make_scene(rng, 48, 6)[0] for _ in range(2)])[:, None]


def run(model, x: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        return model(torch.from_numpy(np.ascontiguousarray(x))).numpy()


@pytest.mark.parametrize("size", [16, 40, 64])
def test_shapes(net, size):
    assert run(net, np.zeros((2, 1, size, size), np.float32)).shape == (2, 18, size, size)


def test_rejects_sizes_the_pooling_cannot_tile(net):
    with pytest.raises(ValueError, match="multiples of 4"):
        run(net, np.zeros((1, 1, 30, 30), np.float32))


def test_factory_and_twin_shapes(small_settings):
    assert isinstance(build_graspnet(small_settings()), GraspNet)
    twin = build_graspnet(small_settings(equivariant=False))
    assert isinstance(twin, GraspNetCNN)
    assert run(twin.eval(), np.zeros((1, 1, 32, 32), np.float32)).shape == (1, 18, 32, 32)


def test_exact_equivariance_180(net, heights, tools):
    space = tools.action_space(48)
    noisy = heights + np.random.default_rng(1).normal(0, 0.1, heights.shape).astype(np.float32)
    y = run(net, noisy)
    y_rot = run(net, rotate_image(noisy, 180))
    assert tools.max_relative_error(y_rot, space.rotate_grasp_map(y, 180)) < 1e-4


def test_equivariance_60_is_approximate_and_shifts_channels_by_plus_6(net, heights, tools):
    space, inner = tools.action_space(48), tools.disk(48, 0.3)
    y = run(net, heights)
    for angle in (60, -60, 120):
        y_rot = run(net, rotate_image(heights, angle))
        assert tools.relative_error(y_rot, space.rotate_grasp_map(y, angle), inner) < LOOSE_60
        # the opposite channel shift (a wrong escnn -> project permutation) must fail the same bound
        wrong = np.roll(rotate_image(y, angle), -angle // 10, axis=-3)
        assert tools.relative_error(y_rot, wrong, inner) > LOOSE_60


def test_control_perturbed_filters_violate_the_60_degree_bound(net, heights, tools):
    space, inner = tools.action_space(48), tools.disk(48, 0.3)
    exported = export_for_inference(net)
    y, y_rot = run(exported, heights), run(exported, rotate_image(heights, 60))
    assert tools.relative_error(y_rot, space.rotate_grasp_map(y, 60), inner) < LOOSE_60
    tools.perturb_plain_convs(exported, 0.5)
    y, y_rot = run(exported, heights), run(exported, rotate_image(heights, 60))
    assert tools.relative_error(y_rot, space.rotate_grasp_map(y, 60), inner) > 2 * LOOSE_60


def test_export_matches_escnn(net, heights):
    exported = export_for_inference(net)
    assert not any("escnn" in type(m).__module__ for m in exported.modules())
    np.testing.assert_allclose(run(exported, heights), run(net, heights), rtol=1e-5, atol=1e-6)


def test_90_degrees_is_not_a_symmetry_of_c6(net, heights, tools):
    """90 degrees is exact on the pixel grid but not an element of C6: nothing ties the outputs together."""
    space, inner = tools.action_space(48), tools.disk(48, 0.3)
    y, y_rot = run(net, heights), run(net, rotate_image(heights, 90))
    assert tools.relative_error(y_rot, space.rotate_grasp_map(y, 90), inner) > 2 * LOOSE_60  # measured 0.96
