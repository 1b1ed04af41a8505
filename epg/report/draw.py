"""Pictures: height maps with masks, grasp rectangles (green success, red failure) and push arrows."""

from __future__ import annotations

import cv2
import numpy as np

from epg.action_space import ActionSpace
from epg.gripper_geometry import DEFAULT_GRIPPER, GripperGeometry

GREEN, RED, BLUE = (40, 200, 40), (220, 40, 40), (40, 90, 230)


def _palette(n: int) -> np.ndarray:
    rng = np.random.default_rng(7)
    return np.vstack([[0, 0, 0], rng.integers(60, 255, (max(n, 1), 3))]).astype(np.uint8)


def render_scene(height_m: np.ndarray, label: np.ndarray | None = None, scale: int = 4,
                 mask_alpha: float = 0.35) -> np.ndarray:
    """RGB picture (H*scale, W*scale, 3) of a height map, masks tinted over it."""
    h = np.clip(height_m / max(float(height_m.max()), 1e-3), 0, 1)
    img = np.repeat((40 + 200 * h)[..., None], 3, axis=2).astype(np.float32)
    if label is not None:
        pal = _palette(int(label.max()))
        tint = pal[label].astype(np.float32)
        m = (label > 0)[..., None]
        img = np.where(m, (1 - mask_alpha) * img + mask_alpha * tint, img)
    img = img.astype(np.uint8)
    return cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)


def _to_px(space: ActionSpace, x, y, scale: int) -> tuple[float, float]:
    """Sub-pixel image coordinates (u = column, v = row) of world (x, y), scaled."""
    col = (x - space.center_xy[0]) / space.pixel_size_m + space.image_size / 2
    row = space.image_size / 2 - (y - space.center_xy[1]) / space.pixel_size_m
    return col * scale, row * scale


def draw_grasp(img: np.ndarray, space: ActionSpace, x: float, y: float, theta: float, color, scale: int = 4,
               g: GripperGeometry = DEFAULT_GRIPPER, thickness: int = 1, filled_fingers: bool = True) -> None:
    """Grasp rectangle (jaw gap) with the two fingers as blocks, as in the paper's figures."""
    d, n = np.array([np.cos(theta), np.sin(theta)]), np.array([-np.sin(theta), np.cos(theta)])
    half_open, half_w = g.opening_m / 2, g.finger_width_m / 2
    signs = ((1, 1), (1, -1), (-1, -1), (-1, 1))
    corners = [np.array([x, y]) + sa * half_open * d + sb * half_w * n for sa, sb in signs]
    pts = np.array([_to_px(space, *c, scale) for c in corners], np.float32)
    cv2.polylines(img, [np.round(pts).astype(np.int32)], True, color, thickness, cv2.LINE_AA)
    for c in g.finger_centres(x, y, theta):
        fc = [c + sa * g.finger_thickness_m / 2 * d + sb * half_w * n for sa, sb in signs]
        fp = np.array([_to_px(space, *q, scale) for q in fc], np.float32)
        poly = [np.round(fp).astype(np.int32)]
        if filled_fingers:
            cv2.fillPoly(img, poly, color, cv2.LINE_AA)
        else:
            cv2.polylines(img, poly, True, color, thickness, cv2.LINE_AA)


def draw_push(img: np.ndarray, space: ActionSpace, x: float, y: float, theta: float, distance_m: float,
              color=BLUE, scale: int = 4, thickness: int = 2) -> None:
    u0, v0 = _to_px(space, x, y, scale)
    u1, v1 = _to_px(space, x + distance_m * np.cos(theta), y + distance_m * np.sin(theta), scale)
    cv2.arrowedLine(img, (int(u0), int(v0)), (int(u1), int(v1)), color, thickness, cv2.LINE_AA, tipLength=0.25)


def save_png(path, rgb: np.ndarray) -> None:
    cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
