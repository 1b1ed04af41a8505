"""Choosing pushes from PushNet's Q-maps: which pushes are worth trying, the best one, and epsilon-greedy.

Candidate pushes (a departure from the paper, which does not say how it restricts its 128 x 128 x 18 push
actions): the start pixel lies on free table (no object within the closed fingers' half-width, so the fingers can
get down to push height), the gripper fits there (nothing under the closed fingers above push height, nothing
under the palm as high as the palm's underside: ``StartCheck``), it is within ``reach_m`` of the target's centre,
and the 10 cm path from it hits an object (a push through empty space cannot help); and it cannot carry the target
out of the workspace (``_keeps_target_in``, a bound from the image). The same candidates serve
PushNet, the random-push baseline and exploration, so the comparisons between them are fair.

Before the gripper check, 25-32 % of the pushes EPG chose in 15- and 25-object piles were refused by the simulator
(``PushResult.blocked``: an object 60-70 mm tall under the palm, whose underside is 62 mm up during a push), and
every push it chose next to blocks 7-10 cm tall was (measured, 2026-12-18). Before the edge rule, 11 of the 13
targets EPG lost in Table I's run were pushed out of the workspace (replayed, 2026-12-18): targets start up to
2 cm from its edge, and a push toward the edge carries them out of view.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np
import torch

from epg.action_space import TABLE_HEIGHT_M, ActionSpace
from epg.devices import device_of
from epg.gripper_geometry import GripperGeometry
from epg.sim.footprint import Footprints

PUSH_HEIGHT_M = 0.012  # sim.push_height_m's default: the fingertips' height during a push
START_MARGIN_M = 0.005  # height-map pixels sample an object's top; the simulator tests the exact shapes
FINGER_MARGIN_M = 0.003  # the closed fingers' footprint grows by this, rounded to pixels (see ``_max_under``)
PALM_MARGIN_M = 0.012  # the palm's: with 5 mm, 2 of 94 chosen or tall-side pushes were still refused (objects
# 51-57 mm high in the height map under a palm 62 mm up: mesh peaks between pixels, Bullet's collision margins)
KEEP_IN_MARGIN_M = 0.01  # the target's centre stays this far inside the workspace after a push (``_keeps_target_in``)
CHAIN_M = 0.03  # how far beside or beyond the fingers' reach a push may move the target (through a neighbour)
HIT_M = 0.012  # the closed fingers' reach beside the path's centre line (as the candidates' hit test)
CONE_RAD = np.radians(30.0)  # how far from the push's direction a neighbour in between may send the target


@dataclass(frozen=True)
class StartCheck:
    """Where the gripper can start a push, from the height map: the simulator refuses a start
    (``SimActions.push``) where an object is under the closed fingers above the fingertips (at ``push_height_m``)
    or reaches the palm (``finger_length_m`` above them). The gripper and push height are the simulator's
    defaults (``sim.gripper``, ``sim.push_height_m``); a run that changes them should build its own."""

    gripper: GripperGeometry = GripperGeometry()
    push_height_m: float = PUSH_HEIGHT_M

    def start_ok(self, height: np.ndarray, space: ActionSpace, theta: float) -> np.ndarray:
        """(H, W) bool: starts of pushes in direction ``theta`` where the gripper fits."""
        fp = _footprints(self.gripper, space.pixel_size_m)
        yaw = theta + np.pi / 2  # the simulator's: closing axis across the motion
        h = height.astype(np.float32)
        grow = int(round(FINGER_MARGIN_M / space.pixel_size_m))  # 1 pixel at 128 px, 0 at 64 px and coarser
        closed = _max_under(h, fp.closed, yaw, space.pixel_size_m, grow_px=grow)
        palm = _max_under(h, fp.palm, yaw, space.pixel_size_m)
        return ((closed <= self.push_height_m - START_MARGIN_M / 2)
                & (palm <= self.push_height_m + self.gripper.finger_length_m - PALM_MARGIN_M))


@functools.lru_cache(maxsize=8)
def _footprints(gripper: GripperGeometry, pixel_size_m: float) -> Footprints:
    return Footprints.build(gripper, pixel_size_m)


def _max_under(height: np.ndarray, points: np.ndarray, yaw: float, px: float, grow_px: int = 0) -> np.ndarray:
    """At every pixel, the max of ``height`` over the gripper-frame ``points`` placed there at ``yaw`` (the
    image's outside counts as table), as ``epg.sim.footprint.sample_max`` samples one pose; ``grow_px`` widens
    the footprint by that many pixels all round (the closed fingers, by ``FINGER_MARGIN_M``: at 128 px an object's
    edge within a pixel of them touched a finger, 2 of 30 tall-side pushes in a 25-object pile, measured)."""
    c, s = np.cos(yaw), np.sin(yaw)
    dr = np.rint(-(s * points[:, 0] + c * points[:, 1]) / px).astype(int)  # rows run against +y
    dc = np.rint((c * points[:, 0] - s * points[:, 1]) / px).astype(int)
    a = int(max(np.abs(dr).max(), np.abs(dc).max()))
    kernel = np.zeros((2 * a + 1, 2 * a + 1), np.uint8)
    kernel[a + dr, a + dc] = 1
    if grow_px:
        kernel = cv2.dilate(np.pad(kernel, grow_px), np.ones((2 * grow_px + 1,) * 2, np.uint8))
    return cv2.dilate(height, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=0)


@dataclass
class PushChoice:
    x: float
    y: float
    theta: float  # direction of motion, radians
    index: tuple[int, int, int]  # channel, row, col of the push map
    q: float  # PushNet's value of it (nan for a random push)


def push_candidates(height: np.ndarray, target_mask: np.ndarray, space: ActionSpace, push_distance_m: float,
                    clearance_m: float = 0.014, reach_m: float = 0.12,
                    exclude: set | frozenset = frozenset(), start: StartCheck = StartCheck()) -> np.ndarray:
    """(n_push, H, W) bool: pushes that start on free table near the target, where the gripper fits
    (``start``), and run into some object.

    ``exclude``: push-map indices (channel, row, col) that are never candidates, e.g. pushes that were just tried on
    this very scene and moved nothing (``epg.policy.episodes.futile_after``)."""
    occupied = (height > TABLE_HEIGHT_M).astype(np.uint8)
    px = space.pixel_size_m
    r_clear = max(1, int(np.ceil(clearance_m / px)))
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r_clear + 1, 2 * r_clear + 1))
    blocked = cv2.dilate(occupied, kernel).astype(bool)  # a start here would put the fingers on an object
    rows, cols = np.nonzero(target_mask)
    out = np.zeros((space.n_push, *height.shape), bool)
    if not len(rows):
        return out
    rr, cc = np.mgrid[: height.shape[0], : height.shape[1]]
    near = (rr - rows.mean()) ** 2 + (cc - cols.mean()) ** 2 <= (reach_m / px) ** 2
    start_ok = near & ~blocked
    n_steps = max(2, int(np.ceil(push_distance_m / px)))
    # an object closer to the path's centre line than half the closed fingers' width gets hit
    r_hit = max(1, int(round(0.012 / px)))
    hit_area = cv2.dilate(occupied, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r_hit + 1,) * 2))
    for k in range(space.n_push):
        # hits[r, c] = any over the path's pixels t of hit_area[r + sr_t, c + sc_t]: a dilation by the path
        theta = float(space.push_index_to_angle(k))
        hits = cv2.dilate(hit_area, _path_kernel(theta, n_steps), borderType=cv2.BORDER_CONSTANT, borderValue=0)
        out[k] = start_ok & start.start_ok(height, space, theta) & hits.astype(bool)
    for k, r, c in exclude:
        out[k, r, c] = False
    out &= _keeps_target_in(rows, cols, space, push_distance_m)
    return out


def _keeps_target_in(rows: np.ndarray, cols: np.ndarray, space: ActionSpace, push_distance_m: float) -> np.ndarray:
    """(n_push, H, W) bool: False where a push could carry the target's centre (from the target's pixels ``rows``,
    ``cols``) out of the workspace, which loses it.

    A start "reaches" the target when the target (radius R: its farthest pixel from its centre) lies ahead of it
    within the push distance + R + the fingers' half-width ``HIT_M`` + ``CHAIN_M`` along the push, and within
    R + ``HIT_M`` + ``CHAIN_M`` beside its path (a neighbour in the path can carry the target on). Such a push can
    move the target by at most what is left of the push once the fingers are within that reach of it, and, through
    a neighbour, along the contact's normal rather than straight ahead: the start is ruled out when that distance,
    in the push's direction or up to ``CONE_RAD`` to either side, would take the centre past ``KEEP_IN_MARGIN_M``
    inside the edge. A bound from the image alone, not a guarantee: a chain of several objects, or a target that
    rolls, can still go further."""
    n, (cx, cy) = space.image_size, space.center_xy
    keep = np.ones((space.n_push, n, n), bool)
    xs, ys = space.pixel_to_xy(rows, cols)
    xs, ys = xs - cx, ys - cy  # offsets from the workspace's centre
    xc, yc = float(xs.mean()), float(ys.mean())
    limit = space.workspace_m / 2 - KEEP_IN_MARGIN_M
    if max(abs(xc), abs(yc)) + push_distance_m <= limit:
        return keep  # no push can carry the centre out: the usual case, away from the edges
    reach = float(np.sqrt((xs - xc) ** 2 + (ys - yc) ** 2).max()) + space.pixel_size_m / 2 + HIT_M + CHAIN_M
    gx, gy = space.pixel_to_xy(np.arange(n), np.arange(n))
    dx = xc - (gx - cx)[None, :]  # target centre minus start, per pixel (x along columns, y against rows)
    dy = yc - (gy - cy)[:, None]
    for k in range(space.n_push):
        theta = float(space.push_index_to_angle(k))
        ux, uy = np.cos(theta), np.sin(theta)
        along = dx * ux + dy * uy
        near = (along >= -reach) & (along <= push_distance_m + reach) & (np.abs(dx * uy - dy * ux) <= reach)
        if not near.any():
            continue
        shift = np.clip(push_distance_m - np.maximum(along - reach, 0.0), 0.0, push_distance_m)
        exits = np.zeros_like(near)
        for phi in (theta - CONE_RAD, theta, theta + CONE_RAD):
            exits |= (np.abs(xc + shift * np.cos(phi)) > limit) | (np.abs(yc + shift * np.sin(phi)) > limit)
        keep[k] = ~(near & exits)
    return keep


@functools.lru_cache(maxsize=64)
def _path_kernel(theta: float, n_steps: int) -> np.ndarray:
    """Structuring element (anchor at its centre) holding the pixel offsets (row -sin, col cos) * t, t = 1..n_steps,
    of a push path in direction ``theta`` (rows run against +y)."""
    kernel = np.zeros((2 * n_steps + 1, 2 * n_steps + 1), np.uint8)
    for t in range(1, n_steps + 1):
        kernel[n_steps + int(round(-t * np.sin(theta))), n_steps + int(round(t * np.cos(theta)))] = 1
    return kernel


@torch.no_grad()
def push_q_maps(pushnet: torch.nn.Module, height: np.ndarray, labels: np.ndarray, target: int) -> np.ndarray:
    """PushNet's Q-maps (n_push, H, W) for one observation and target label."""
    dev = device_of(pushnet)
    h = torch.from_numpy(np.ascontiguousarray(height, dtype=np.float32))[None, None].to(dev)
    lab = torch.from_numpy(labels.astype(np.int64))[None].to(dev)
    tmask = (lab == target).to(torch.float32)[:, None]
    return pushnet(h, tmask, lab, torch.tensor([target], device=dev))[0].float().cpu().numpy()


def choose_push(q: np.ndarray | Callable[[], np.ndarray] | None, candidates: np.ndarray, space: ActionSpace,
                epsilon: float, rng: np.random.Generator) -> PushChoice | None:
    """The best candidate under ``q`` (or, with probability ``epsilon`` or without ``q``, a uniformly random
    candidate); None when there is no candidate. ``q`` may be a function that computes the Q-maps: it is called
    only when the choice is greedy (the bandit skips PushNet's forward pass on its exploration steps; the random
    draws are the same either way)."""
    idx = np.flatnonzero(candidates)
    if not len(idx):
        return None
    if q is None or rng.random() < epsilon:
        flat, value = int(idx[rng.integers(len(idx))]), float("nan")
    else:
        q = q() if callable(q) else q
        flat = int(idx[np.argmax(q.reshape(-1)[idx])])
        value = float(q.reshape(-1)[flat])
    k, r, c = np.unravel_index(flat, candidates.shape)
    x, y, th = space.push_index_to_pose(k, r, c)
    return PushChoice(float(x), float(y), float(th), (int(k), int(r), int(c)), value)
