"""Gripper footprints on the height map: the cheap geometric tests that decide many grasps and pushes before any
physics is stepped (nothing between the jaws; a finger or the palm would land on something on the way down)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from epg.action_space import ActionSpace
from epg.gripper_geometry import GripperGeometry


def _rect_samples(length_m: float, width_m: float, spacing_m: float) -> np.ndarray:
    """Points (N, 2) filling a rectangle centred at 0: ``length`` along local x, ``width`` along local y."""
    nx = max(2, int(np.ceil(length_m / spacing_m)) + 1)
    ny = max(2, int(np.ceil(width_m / spacing_m)) + 1)
    gx, gy = np.meshgrid(np.linspace(-length_m / 2, length_m / 2, nx), np.linspace(-width_m / 2, width_m / 2, ny))
    return np.stack([gx.ravel(), gy.ravel()], axis=1)


@dataclass
class Footprints:
    """Point sets (in the grasp frame) of the jaw gap, the two open fingers, the palm and the closed gripper."""

    gap: np.ndarray
    fingers: np.ndarray
    palm: np.ndarray
    closed: np.ndarray

    @classmethod
    def build(cls, g: GripperGeometry, pixel_size_m: float) -> Footprints:
        s = pixel_size_m / 2
        finger = _rect_samples(g.finger_thickness_m, g.finger_width_m, s)
        off = g.opening_m / 2 + g.finger_thickness_m / 2
        fingers = np.concatenate([finger + [off, 0.0], finger - [off, 0.0]])
        return cls(gap=_rect_samples(g.opening_m - pixel_size_m, g.finger_width_m, s), fingers=fingers,
                   palm=_rect_samples(g.span_m, g.finger_width_m, s),
                   closed=_rect_samples(2 * g.finger_thickness_m, g.finger_width_m, s))


def sample_max(image: np.ndarray, space: ActionSpace, points: np.ndarray, x: float, y: float, theta: float,
               outside: float = np.inf) -> float:
    """Max of ``image`` over grasp-frame ``points`` placed at (x, y, theta); ``outside`` if any leaves the image."""
    c, s = np.cos(theta), np.sin(theta)
    wx = x + c * points[:, 0] - s * points[:, 1]
    wy = y + s * points[:, 0] + c * points[:, 1]
    rows, cols = space.xy_to_pixel(wx, wy)
    inside = space.in_image(rows, cols)
    if not inside.all():
        if np.isinf(outside):
            return outside
        vals = image[rows[inside], cols[inside]]
        return float(max(vals.max(initial=0.0), outside))
    return float(image[rows, cols].max())


def labels_under(label: np.ndarray, space: ActionSpace, points: np.ndarray, x: float, y: float,
                 theta: float) -> np.ndarray:
    """Distinct non-zero labels under the points (points outside the image are ignored)."""
    c, s = np.cos(theta), np.sin(theta)
    rows, cols = space.xy_to_pixel(x + c * points[:, 0] - s * points[:, 1], y + s * points[:, 0] + c * points[:, 1])
    inside = space.in_image(rows, cols)
    vals = np.unique(label[rows[inside], cols[inside]])
    return vals[vals > 0]
