import numpy as np
import pytest

from epg.action_space import ActionSpace, rotate_image

SPACE = ActionSpace(image_size=64, workspace_m=0.4)


def test_pixel_metre_round_trip():
    rows, cols = np.meshgrid(np.arange(64), np.arange(64), indexing="ij")
    x, y = SPACE.pixel_to_xy(rows, cols)
    r2, c2 = SPACE.xy_to_pixel(x, y)
    assert (r2 == rows).all() and (c2 == cols).all()
    # row 0 is the +y edge, column 0 the -x edge, the image centre is the workspace centre
    assert y[0, 0] > 0 > x[0, 0]
    assert np.isclose(x[0, 32] - SPACE.pixel_size_m / 2, 0.0) and np.isclose(y[32, 0] + SPACE.pixel_size_m / 2, 0.0)


def test_grasp_index_round_trip_and_180_symmetry():
    k = np.arange(18)
    theta = SPACE.grasp_index_to_angle(k)
    assert np.allclose(np.diff(theta), np.deg2rad(10))
    assert (SPACE.grasp_angle_to_index(theta) == k).all()
    assert (SPACE.grasp_angle_to_index(theta + np.pi) == k).all()  # a grasp at theta is the one at theta + pi
    assert (SPACE.grasp_angle_to_index(theta - 3 * np.pi) == k).all()


def test_push_index_round_trip_no_symmetry():
    k = np.arange(18)
    theta = SPACE.push_index_to_angle(k)
    assert np.allclose(np.diff(theta), np.deg2rad(20))
    assert (SPACE.push_angle_to_index(theta) == k).all()
    assert (SPACE.push_angle_to_index(theta + np.pi) == (k + 9) % 18).all()  # the opposite push is a different one


@pytest.mark.parametrize("angle", [60, 90, 180, 270])
def test_rotation_moves_a_grasp_to_the_rotated_pose(angle):
    rng = np.random.default_rng(angle)
    for _ in range(20):
        k, r, c = rng.integers(18), rng.integers(20, 44), rng.integers(20, 44)
        m = np.zeros((18, 64, 64))
        rr, cc = np.mgrid[:64, :64]
        m[k] = np.exp(-((rr - r) ** 2 + (cc - c) ** 2) / 2.0)  # a smooth peak survives interpolation at 60 deg
        rot = SPACE.rotate_grasp_map(m, angle)
        k2, r2, c2 = np.unravel_index(np.argmax(rot), rot.shape)
        x, y, th = SPACE.grasp_index_to_pose(k, r, c)
        xr, yr, thr = SPACE.rotate_pose(x, y, th, np.deg2rad(angle))
        assert k2 == SPACE.grasp_angle_to_index(thr) == (k + angle // 10) % 18
        er, ec = SPACE.xy_to_pixel(xr, yr)
        assert abs(r2 - er) <= 1 and abs(c2 - ec) <= 1
        if angle % 90 == 0:
            assert (r2, c2) == (er, ec)


def test_rotation_shifts_channels_as_the_paper_says():
    m = np.random.default_rng(0).random((18, 64, 64))
    g = SPACE.rotate_grasp_map(m, 180)
    assert np.array_equal(g[(np.arange(18) + 18) % 18], np.rot90(m, 2, axes=(-2, -1)))  # 180 deg: +18 = identity
    p = SPACE.rotate_push_map(m, 180)
    assert np.array_equal(p[(np.arange(18) + 9) % 18], np.rot90(m, 2, axes=(-2, -1)))
    g60 = SPACE.rotate_grasp_map(m, 60)
    assert np.allclose(g60[6], rotate_image(m[0], 60))
    p60 = SPACE.rotate_push_map(m, 60)
    assert np.allclose(p60[3], rotate_image(m[0], 60))
    # four quarter turns are the identity, exactly
    assert np.array_equal(SPACE.rotate_push_map(SPACE.rotate_push_map(m, 180), 180), m)


def test_rotation_rejects_angles_off_the_channel_grid():
    with pytest.raises(ValueError, match="not a multiple"):
        SPACE.rotate_push_map(np.zeros((18, 8, 8)), 10)
