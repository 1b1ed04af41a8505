"""Rotation augmentation for the non-equivariant twins: rotate inputs and action labels by the same scene rotation.

Angles are multiples of the orientation channel step (10 degrees for grasps, 20 for pushes, 20 for both), so a
rotated label lands exactly on a channel: 90 degrees works for grasp labels, not for push labels. Multiples of 90
degrees permute pixels exactly; other angles interpolate the images (bilinear for height maps, nearest for masks
and label images), cut off the workspace corners (filled with 0) and move labelled pixels to the pixel containing
their rotated centre; labels that leave the image are flagged ``valid = False``. The equivariant nets need no
augmentation for C6 rotations, but augmenting them with off-group angles (multiples of 10 or 20 degrees) is
still possible.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from epg.action_space import ActionSpace, rotate_image


def random_rotation_deg(rng: np.random.Generator, step_deg: float = 20.0, exact_only: bool = False) -> float:
    """A uniformly random multiple of ``step_deg`` in [0, 360).

    With ``exact_only``, a multiple of lcm(step_deg, 90) instead, which needs no pixel interpolation: 90 degrees
    for grasp steps of 10, but only 180 for push steps of 20 (90 degrees is not a push channel shift).
    """
    step = float(np.lcm(int(round(step_deg)), 90)) if exact_only else step_deg
    return float(step * rng.integers(0, round(360.0 / step)))


@dataclass
class RotatedSample:
    """Output of ``rotation_augment``; fields are None where no input was given."""

    angle_deg: float
    images: np.ndarray | None
    masks: np.ndarray | None
    grasp_index: tuple[np.ndarray, np.ndarray, np.ndarray] | None
    grasp_valid: np.ndarray | None
    push_index: tuple[np.ndarray, np.ndarray, np.ndarray] | None
    push_valid: np.ndarray | None
    grasp_pose: tuple[np.ndarray, np.ndarray, np.ndarray] | None


def _rotate_index(space: ActionSpace, index, angle_deg: float, n: int, step_deg: float):
    k, row, col = (np.asarray(v) for v in index)
    shift = angle_deg / step_deg
    if not np.isclose(shift, round(shift)):
        raise ValueError(f"rotation of {angle_deg} deg is not a multiple of the {step_deg} deg channel step")
    x, y = space.pixel_to_xy(row, col)
    xr, yr, _ = space.rotate_pose(x, y, 0.0, np.deg2rad(angle_deg))
    row_r, col_r = space.xy_to_pixel(xr, yr)
    return ((k + int(round(shift))) % n, row_r, col_r), space.in_image(row_r, col_r)


def rotation_augment(space: ActionSpace, angle_deg: float, images: np.ndarray | None = None,
                     masks: np.ndarray | None = None, grasp_index=None, push_index=None,
                     grasp_pose=None) -> RotatedSample:
    """Rotate a training sample counter-clockwise by ``angle_deg`` about the workspace centre.

    Args:
        images: ``(..., H, W)`` continuous images (height maps), bilinear for non-90 angles.
        masks: ``(..., H, W)`` masks or integer label images, nearest-neighbour.
        grasp_index: ``(k, row, col)`` arrays of grasp-map indices (k over ``space.n_grasp``, 180 / n_grasp steps).
        push_index: ``(k, row, col)`` arrays of push-map indices (360 / n_push steps).
        grasp_pose: ``(x, y, theta)`` continuous grasp poses (metres, radians), e.g. to redraw CriticNet's grasp
            image with ``draw_grasp`` instead of interpolating it; theta is not wrapped.

    Returns:
        a ``RotatedSample``; ``*_valid`` flags the labels whose rotated pixel stays inside the image.
    """
    grasp, grasp_valid, push, push_valid, pose = None, None, None, None, None
    if grasp_index is not None:
        grasp, grasp_valid = _rotate_index(space, grasp_index, angle_deg, space.n_grasp, 180.0 / space.n_grasp)
    if push_index is not None:
        push, push_valid = _rotate_index(space, push_index, angle_deg, space.n_push, 360.0 / space.n_push)
    if grasp_pose is not None:
        pose = space.rotate_pose(*grasp_pose, np.deg2rad(angle_deg))
    return RotatedSample(
        angle_deg=angle_deg,
        images=None if images is None else rotate_image(images, angle_deg),
        masks=None if masks is None else rotate_image(masks, angle_deg, interpolation=cv2.INTER_NEAREST),
        grasp_index=grasp, grasp_valid=grasp_valid, push_index=push, push_valid=push_valid, grasp_pose=pose)


def window_px(size: int) -> int:
    """The side of the window that a ``size`` crop is cut from after a rotation: at least its diagonal (so no
    rotation brings the window's empty corners into the crop), with the same parity (so both share a centre)."""
    extra = int(np.ceil(size * (np.sqrt(2.0) - 1.0) / 2.0))
    return size + 2 * extra


@dataclass
class RotatedCrop:
    images: np.ndarray  # (..., size, size)
    masks: np.ndarray | None
    grasp_index: tuple[np.ndarray, np.ndarray, np.ndarray] | None  # in the crop's frame
    grasp_valid: np.ndarray | None  # the labels that land inside the crop


def rotated_crop(images: np.ndarray, row: int, col: int, size: int, angle_deg: float, pixel_size_m: float,
                 masks: np.ndarray | None = None, grasp_index=None) -> RotatedCrop:
    """The ``size`` crop centred on pixel (row, col) (``crop_window``'s convention) of the scene rotated
    counter-clockwise by ``angle_deg`` about the crop's centre, labels rotated with it.

    The crop is cut from a rotated window of ``window_px(size)`` of the whole image (``images``, ``masks``:
    ``(..., H, W)``; ``grasp_index``: (k, row, col) in the image's frame), so the neighbours the rotation brings
    into the crop are the scene's, not the empty corners of a rotated crop, and a label keeps the scene it was
    measured in; only what lies outside the image is the empty table (0). At multiples of 90 degrees it equals
    the crop of the rotated scene exactly.
    """
    from epg.models.inputs import crop_window

    big = window_px(size)
    off = (big - size) // 2
    space = ActionSpace(image_size=big, workspace_m=big * pixel_size_m)
    win = crop_window(images, row, col, big)
    win_masks = None if masks is None else crop_window(masks, row, col, big)
    index = None
    if grasp_index is not None:
        k, r, c = (np.asarray(v) for v in grasp_index)
        index = (k, r - (row - big // 2), c - (col - big // 2))
    rot = rotation_augment(space, angle_deg, images=win, masks=win_masks, grasp_index=index)
    cut = (..., slice(off, off + size), slice(off, off + size))
    grasp, valid = None, None
    if index is not None:
        k, r, c = rot.grasp_index
        r, c = r - off, c - off
        grasp, valid = (k, r, c), rot.grasp_valid & (r >= 0) & (r < size) & (c >= 0) & (c < size)
    return RotatedCrop(rot.images[cut], None if masks is None else rot.masks[cut], grasp, valid)
