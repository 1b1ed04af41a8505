"""SE(2) action space: poses in metres/radians <-> dense action-map indices, and the C6 action on maps.

Conventions used everywhere in the project (simulator, data store, networks, policy):

* The workspace is a square of side ``workspace_m`` centred at ``center_xy`` on the table plane z = 0.
* Images and action maps are ``(H, W)`` with ``H == W == image_size``. Row ``i`` runs against world +y (row 0 is
  the far, +y edge), column ``j`` runs along world +x, so an image printed with row 0 on top shows the table seen
  from above with x to the right and y up. Pixel centres sit at
  ``x = cx + (j + 0.5 - W/2) * pixel_size_m`` and ``y = cy + (H/2 - i - 0.5) * pixel_size_m``.
* Angles are measured counter-clockwise from world +x. A *grasp* angle is the direction of the jaws' closing axis
  (the line through both fingers); it is only defined modulo pi, because a parallel-jaw grasp at theta is the same
  grasp as at theta + pi. A *push* angle is the direction of motion, modulo 2 pi.
* Grasp maps have ``n_grasp = 18`` orientation channels, channel ``k`` at ``k * 10`` degrees over [0, 180): the
  paper's 36-dimensional orientation representation over 360 degrees with the C2 (180 degree) symmetry quotiented
  out. Push maps have ``n_push = 18`` channels, channel ``k`` at ``k * 20`` degrees over [0, 360).
* A counter-clockwise rotation of the scene by ``alpha`` rotates every map's pixels by ``alpha`` about the image
  centre and shifts channel ``k`` to ``k + alpha / step`` (mod n): +6 for grasps and +3 for pushes at 60 degrees
  (the paper's Fig. 4). 90-degree multiples are exact on the pixel grid (``np.rot90``); other angles interpolate.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

GRASP_PERIOD_RAD = np.pi
TABLE_HEIGHT_M = 0.004  # height-map values below this count as table (the simulator's grasp checks, push candidates)
PUSH_PERIOD_RAD = 2 * np.pi


@dataclass(frozen=True)
class ActionSpace:
    """Discretisation of top-down grasps and pushes on an ``image_size x image_size`` workspace image."""

    image_size: int = 128
    workspace_m: float = 0.4
    center_xy: tuple[float, float] = (0.0, 0.0)
    n_grasp: int = 18
    n_push: int = 18

    def __post_init__(self) -> None:
        if self.image_size < 8 or self.image_size % 2:
            raise ValueError(f"image_size must be an even number >= 8, got {self.image_size}")
        if self.workspace_m <= 0:
            raise ValueError(f"workspace_m must be positive, got {self.workspace_m}")
        for name in ("n_grasp", "n_push"):
            if getattr(self, name) % 6:
                raise ValueError(f"{name} must be a multiple of 6 so that C6 acts by a channel shift")

    @property
    def pixel_size_m(self) -> float:
        return self.workspace_m / self.image_size

    @property
    def grasp_step_rad(self) -> float:
        return GRASP_PERIOD_RAD / self.n_grasp

    @property
    def push_step_rad(self) -> float:
        return PUSH_PERIOD_RAD / self.n_push

    # ----------------------------------------------------------------------------------------------- pixels <-> metres
    def pixel_to_xy(self, row, col) -> tuple[np.ndarray, np.ndarray]:
        """Centre of pixel (row, col) in world metres."""
        n, p = self.image_size, self.pixel_size_m
        x = self.center_xy[0] + (np.asarray(col, dtype=float) + 0.5 - n / 2) * p
        y = self.center_xy[1] + (n / 2 - np.asarray(row, dtype=float) - 0.5) * p
        return x, y

    def xy_to_pixel(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Pixel (row, col) containing world point (x, y); may lie outside the image."""
        n, p = self.image_size, self.pixel_size_m
        col = np.floor((np.asarray(x, dtype=float) - self.center_xy[0]) / p + n / 2).astype(int)
        row = np.floor(n / 2 - (np.asarray(y, dtype=float) - self.center_xy[1]) / p).astype(int)
        return row, col

    def in_image(self, row, col) -> np.ndarray:
        row, col = np.asarray(row), np.asarray(col)
        return (row >= 0) & (row < self.image_size) & (col >= 0) & (col < self.image_size)

    # ------------------------------------------------------------------------------------------- angles <-> channels
    def grasp_angle_to_index(self, theta) -> np.ndarray:
        """Nearest grasp orientation channel; theta and theta + pi give the same channel."""
        return np.round(np.asarray(theta, dtype=float) / self.grasp_step_rad).astype(int) % self.n_grasp

    def grasp_index_to_angle(self, k) -> np.ndarray:
        """Grasp angle in [0, pi) of channel k."""
        return (np.asarray(k) % self.n_grasp) * self.grasp_step_rad

    def push_angle_to_index(self, theta) -> np.ndarray:
        return np.round(np.asarray(theta, dtype=float) / self.push_step_rad).astype(int) % self.n_push

    def push_index_to_angle(self, k) -> np.ndarray:
        """Push direction in [0, 2 pi) of channel k."""
        return (np.asarray(k) % self.n_push) * self.push_step_rad

    # ----------------------------------------------------------------------------------------------- poses <-> index
    def grasp_pose_to_index(self, x, y, theta) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(channel, row, col) of a grasp pose."""
        row, col = self.xy_to_pixel(x, y)
        return self.grasp_angle_to_index(theta), row, col

    def grasp_index_to_pose(self, k, row, col) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x, y = self.pixel_to_xy(row, col)
        return x, y, self.grasp_index_to_angle(k)

    def push_pose_to_index(self, x, y, theta) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        row, col = self.xy_to_pixel(x, y)
        return self.push_angle_to_index(theta), row, col

    def push_index_to_pose(self, k, row, col) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x, y = self.pixel_to_xy(row, col)
        return x, y, self.push_index_to_angle(k)

    # ------------------------------------------------------------------------------------------ the rotation action
    def rotate_pose(self, x, y, theta, angle_rad: float):
        """Rotate a pose counter-clockwise by angle_rad about the workspace centre."""
        c, s = np.cos(angle_rad), np.sin(angle_rad)
        dx, dy = np.asarray(x) - self.center_xy[0], np.asarray(y) - self.center_xy[1]
        return (self.center_xy[0] + c * dx - s * dy, self.center_xy[1] + s * dx + c * dy, np.asarray(theta) + angle_rad)

    def rotate_grasp_map(self, maps: np.ndarray, angle_deg: float, **kw) -> np.ndarray:
        """Act on ``(..., n_grasp, H, W)`` grasp maps by a scene rotation of angle_deg (multiple of 10 degrees)."""
        return rotate_action_map(maps, angle_deg, 180.0 / self.n_grasp, **kw)

    def rotate_push_map(self, maps: np.ndarray, angle_deg: float, **kw) -> np.ndarray:
        """Act on ``(..., n_push, H, W)`` push maps by a scene rotation of angle_deg (multiple of 20 degrees)."""
        return rotate_action_map(maps, angle_deg, 360.0 / self.n_push, **kw)


def rotate_image(img: np.ndarray, angle_deg: float, interpolation: int = cv2.INTER_LINEAR) -> np.ndarray:
    """Rotate ``(..., H, W)`` images counter-clockwise by angle_deg about the image centre.

    Multiples of 90 degrees are exact permutations of pixels; other angles use cv2 interpolation (use
    ``cv2.INTER_NEAREST`` for label images and masks) and fill the uncovered corners with 0.
    """
    img = np.asarray(img)
    quarter = angle_deg / 90.0
    if np.isclose(quarter, round(quarter)):
        return np.ascontiguousarray(np.rot90(img, k=int(round(quarter)) % 4, axes=(-2, -1)))
    h, w = img.shape[-2:]
    m = cv2.getRotationMatrix2D(((w - 1) / 2.0, (h - 1) / 2.0), angle_deg, 1.0)
    flat = img.reshape(-1, h, w)
    src_dtype = flat.dtype
    work = flat.astype(np.float32) if src_dtype == np.bool_ or src_dtype == np.float64 else flat
    out = np.stack([cv2.warpAffine(np.ascontiguousarray(a), m, (w, h), flags=interpolation,
                                   borderMode=cv2.BORDER_CONSTANT, borderValue=0) for a in work])
    return out.astype(src_dtype).reshape(img.shape)


def rotate_action_map(maps: np.ndarray, angle_deg: float, step_deg: float, **kw) -> np.ndarray:
    """Rotate the pixels of ``(..., n, H, W)`` action maps and cyclically shift their n orientation channels.

    Channel k of the input becomes channel ``k + angle_deg / step_deg`` (mod n) of the output, as a scene rotation
    by angle_deg moves an action at orientation k into orientation k + shift.
    """
    shift = angle_deg / step_deg
    if not np.isclose(shift, round(shift)):
        raise ValueError(f"rotation of {angle_deg} deg is not a multiple of the {step_deg} deg channel step")
    rotated = rotate_image(maps, angle_deg, **kw)
    return np.roll(rotated, int(round(shift)), axis=-3)
