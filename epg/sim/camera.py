"""Top-down camera: height map, RGB and a label image from PyBullet's TinyRenderer.

The camera looks straight down from 10 m with a narrow field of view, so that the table plane fills exactly the
workspace image: close to orthographic (an object 10 cm tall at the workspace edge appears shifted by 2 mm, under
one pixel). Depth is converted to height exactly from the perspective depth buffer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as p

from epg.action_space import ActionSpace

CAMERA_HEIGHT_M = 10.0


@dataclass
class Observation:
    """One top-down view. ``label`` holds 0 for the table and ``k`` for the scene's k-th object (see Scene)."""

    height_m: np.ndarray  # (H, W) float32, metres above the table
    label: np.ndarray  # (H, W) uint8
    rgb: np.ndarray | None = None  # (H, W, 3) uint8


class TopDownCamera:
    def __init__(self, client: int, action_space: ActionSpace, render_rgb: bool = True):
        self.client = client
        self.space = action_space
        self.render_rgb = render_rgb
        n, half = action_space.image_size, action_space.workspace_m / 2
        self.near, self.far = CAMERA_HEIGHT_M - 0.6, CAMERA_HEIGHT_M + 0.05
        fov_deg = float(np.degrees(2 * np.arctan(half / CAMERA_HEIGHT_M)))
        # TinyRenderer samples pixels at their corners: shifting the camera by half a pixel in x and y puts the
        # samples at the pixel centres that ActionSpace.pixel_to_xy defines (measured: 0.5 px off otherwise).
        shift = 0.5 * action_space.pixel_size_m
        cx, cy = action_space.center_xy[0] + shift, action_space.center_xy[1] + shift
        self.view = p.computeViewMatrix([cx, cy, CAMERA_HEIGHT_M], [cx, cy, 0.0], [0, 1, 0])
        self.proj = p.computeProjectionMatrixFOV(fov_deg, 1.0, self.near, self.far)
        self.n = n

    def capture(self, body_to_label: dict[int, int]) -> Observation:
        """Render the scene; bodies missing from ``body_to_label`` (table, gripper) are labelled 0."""
        _, _, rgba, depth, seg = p.getCameraImage(self.n, self.n, self.view, self.proj, renderer=p.ER_TINY_RENDERER,
                                                  physicsClientId=self.client)
        depth = np.asarray(depth, dtype=np.float64).reshape(self.n, self.n)
        z = self.far * self.near / (self.far - (self.far - self.near) * depth)
        height = np.clip(CAMERA_HEIGHT_M - z, 0.0, None).astype(np.float32)
        seg = np.asarray(seg, dtype=np.int64).reshape(self.n, self.n)
        lut = np.zeros(max(int(seg.max()) + 2, max(body_to_label, default=0) + 2), dtype=np.uint8)
        for body, k in body_to_label.items():
            lut[body] = k
        label = lut[np.clip(seg, -1, None)]  # seg == -1 (nothing) maps to the last entry, which is 0
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(self.n, self.n, 4)[..., :3].copy() if self.render_rgb else None
        return Observation(height_m=height, label=label, rgb=rgb)
