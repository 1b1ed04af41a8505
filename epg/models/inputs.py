"""Input maps of the nets that are not plain height maps: windows of an image, CriticNet's four maps."""

from __future__ import annotations

import numpy as np

from epg.action_space import ActionSpace
from epg.models.criticnet import draw_grasp


def crop_window(img: np.ndarray, row: int, col: int, size: int) -> np.ndarray:
    """``size x size`` window of (..., H, W) centred on (row, col), zero-padded (zero = empty table) at edges."""
    h, w = img.shape[-2:]
    r0, c0 = row - size // 2, col - size // 2
    out = np.zeros(img.shape[:-2] + (size, size), dtype=img.dtype)
    rs, re = max(r0, 0), min(r0 + size, h)
    cs, ce = max(c0, 0), min(c0 + size, w)
    out[..., rs - r0:re - r0, cs - c0:ce - c0] = img[..., rs:re, cs:ce]
    return out


def critic_inputs(height: np.ndarray, label: np.ndarray, target: int, pose, space: ActionSpace,
                  crop_px: int) -> np.ndarray:
    """CriticNet's 4 maps (height, target mask, all-object mask, drawn grasp), cropped around the grasp centre.

    Departure from the paper (which feeds whole images): a ``crop_px`` window centred on the grasp, 0 = whole
    image. The critic is invariant to rotations about the grasp centre either way.
    """
    x, y, theta = pose
    maps = np.stack([height, (label == target).astype(np.float32), (label > 0).astype(np.float32),
                     draw_grasp(space, x, y, theta)]).astype(np.float32)
    if not crop_px:
        return maps
    row, col = space.xy_to_pixel(x, y)
    return crop_window(maps, int(row), int(col), crop_px)
