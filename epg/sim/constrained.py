"""Constrained-space scenes (the paper's third task, Fig. 7, done there on a real robot; here in simulation).

A yellow target box sits among other boxes in tight clusters and narrow gaps, so that the jaws cannot reach it
without pushing first. Eight layouts; a seed randomises the whole layout's rotation and position, the boxes' sizes
and the gaps.
"""

from __future__ import annotations

import numpy as np

from epg.sim.env import Placement
from epg.sim.objects import ObjectSpec

YELLOW = (0.95, 0.85, 0.1, 1.0)


def _box(name: str, hx: float, hy: float, hz: float) -> ObjectSpec:
    return ObjectSpec(name, "box", "test", (hx, hy, hz), 0.1)


def _cells(case: int, gap: float, s: float) -> list[tuple[float, float]]:
    """Neighbour centres (in units of metres, layout frame) around a target of half-size s at the origin."""
    d = 2 * s + gap
    if case == 1:  # flanked on both jaw sides
        return [(d, 0), (-d, 0)]
    if case == 2:  # boxed in on four sides
        return [(d, 0), (-d, 0), (0, d), (0, -d)]
    if case == 3:  # in the corner of an L
        return [(-d, 0), (-d, d), (0, d), (d, d)]
    if case == 4:  # middle of a row of five
        return [(d, 0), (2 * d, 0), (-d, 0), (-2 * d, 0)]
    if case == 5:  # centre of a 3 x 3 grid
        return [(i * d, j * d) for i in (-1, 0, 1) for j in (-1, 0, 1) if (i, j) != (0, 0)]
    if case == 6:  # ring of six
        return [(d * np.cos(a), d * np.sin(a)) for a in np.arange(6) * np.pi / 3]
    if case == 7:  # between two rows, narrow corridor
        return [(i * d, j * d) for i in (-1, 0, 1) for j in (-1, 1)]
    if case == 8:  # T-junction with a staggered cluster
        return [(-d, 0), (d, 0), (0, -d), (-d / 2, d), (d / 2, d), (1.5 * d, -d)]
    raise ValueError(f"constrained-space case must be 1..8, got {case}")


N_CASES = 8


def constrained_layout(case: int, seed: int, center_xy: tuple[float, float] = (0.0, 0.0)) -> list[Placement]:
    """Placements for one case; the target is the first placement (label 1 once loaded)."""
    rng = np.random.default_rng(seed * 100 + case)
    s = rng.uniform(0.018, 0.024)  # target half-size
    gap = rng.uniform(0.002, 0.008)  # narrower than a finger (12 mm): no direct grasp fits
    rot = rng.uniform(0, 2 * np.pi)
    c, sn = np.cos(rot), np.sin(rot)
    cx = center_xy[0] + rng.uniform(-0.03, 0.03)
    cy = center_xy[1] + rng.uniform(-0.03, 0.03)
    hz = rng.uniform(0.02, 0.03)
    out = [Placement(_box("target_box", s, s, hz), cx, cy, rot, YELLOW)]
    for k, (u, v) in enumerate(_cells(case, gap, s)):
        u, v = u + rng.uniform(-0.002, 0.002), v + rng.uniform(-0.002, 0.002)
        nh = s * rng.uniform(0.9, 1.0)
        color = (*rng.uniform(0.2, 0.7, 3), 1.0)
        out.append(Placement(_box(f"block_{k}", nh, nh, hz * rng.uniform(0.9, 1.1)), cx + c * u - sn * v,
                             cy + sn * u + c * v, rot + rng.uniform(-0.05, 0.05), color))
    return out
