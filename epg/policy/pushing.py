"""Choosing pushes from PushNet's Q-maps: which pushes are worth trying, the best one, and epsilon-greedy.

Candidate pushes (a departure from the paper, which does not say how it restricts its 128 x 128 x 18 push
actions): the start pixel lies on free table (no object within the closed fingers' half-width, so the fingers can
get down to push height), within ``reach_m`` of the target's centre, and the 10 cm path from it hits an object
(a push through empty space cannot help). The same candidates serve PushNet, the random-push baseline and
exploration, so the comparisons between them are fair.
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


@dataclass
class PushChoice:
    x: float
    y: float
    theta: float  # direction of motion, radians
    index: tuple[int, int, int]  # channel, row, col of the push map
    q: float  # PushNet's value of it (nan for a random push)


def push_candidates(height: np.ndarray, target_mask: np.ndarray, space: ActionSpace, push_distance_m: float,
                    clearance_m: float = 0.014, reach_m: float = 0.12,
                    exclude: set | frozenset = frozenset()) -> np.ndarray:
    """(n_push, H, W) bool: pushes that start on free table near the target and run into some object.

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
        out[k] = start_ok & cv2.dilate(hit_area, _path_kernel(float(space.push_index_to_angle(k)), n_steps),
                                       borderType=cv2.BORDER_CONSTANT, borderValue=0).astype(bool)
    for k, r, c in exclude:
        out[k, r, c] = False
    return out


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
