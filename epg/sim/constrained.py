"""Constrained-space scenes (the paper's third task, Fig. 7 and Table III, done there on a real robot; here in
simulation, and these layouts are ours: the paper shows photographs, not dimensions).

A yellow target box is walled in by other boxes with gaps of 2-8 mm, narrower than a finger (12 mm), on every
side a jaw could use: no grasp on the target succeeds anywhere on its mask at any of the 18 orientations (checked
by simulating them: ``direct_grasp_successes``, and tests/sim/test_constrained.py over several seeds). Each case
is built along a row (the layout's +u axis): the target sits between blockers on its +-v sides, with a backer
behind it on -u. One push along +u from behind the last backer slides the row out of the blockers, after which a
grasp across v succeeds (``ConstrainedCase.freeing_push``; shown for every case by the same tests). A seed
randomises the whole layout's rotation and position, the boxes' sizes and the gaps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from epg.sim.env import Placement
from epg.sim.objects import ObjectSpec

YELLOW = (0.95, 0.85, 0.1, 1.0)
N_CASES = 8
NAMES = {1: "slot", 2: "row in a corridor", 3: "centre of a 3x3 grid", 4: "ring of six", 5: "corridor of blocks",
         6: "slot with two backers", 7: "pocket of a bar and blocks", 8: "staggered cluster"}
PUSH_START_BEHIND_M = 0.02  # the push starts this far behind the last backer's rear face (closed fingers: 1 cm)
LAYOUT_SHIFT_M = 0.035  # the layout starts this far back along -u, so that the pushed row ends near the centre


@dataclass(frozen=True)
class ConstrainedCase:
    case: int
    placements: list[Placement]  # the target first (label 1 once loaded)
    freeing_push: tuple[float, float, float]  # x, y (metres) and direction (radians) of one push that frees it


def _box(name: str, hx: float, hy: float, hz: float) -> ObjectSpec:
    return ObjectSpec(name, "box", "test", (hx, hy, hz), 0.1)


def _boxes(case: int, s: float, g: float, n: float, w: float) -> list[tuple[float, float, float, float]]:
    """Blockers (u, v, half-length along u, half-width along v) around a target of half-size s at the origin.

    g: gap; n: half-size of a square block; w: half-width of a bar. Blocks adjacent in a row are d apart.
    """
    d = s + g + n
    bar_v = s + g + w

    def bars(u_from: float, u_to: float) -> list[tuple[float, float, float, float]]:
        # two bars along u on either side of the target, from u_from to u_to (past the target's front by a finger)
        c, h = (u_from + u_to) / 2, (u_to - u_from) / 2
        return [(c, bar_v, h, w), (c, -bar_v, h, w)]

    front_edge = s + 0.012
    square = lambda u, v: (u, v, n, n)  # noqa: E731
    if case == 1:  # slot: bars on both sides, one backer, open front
        return [square(-d, 0), *bars(-d - n, front_edge)]
    if case == 2:  # row of three in a corridor: backer and front block
        return [square(-d, 0), square(d, 0), *bars(-d - n, front_edge)]
    if case == 3:  # centre of a 3 x 3 grid of blocks
        return [square(i * d, j * d) for i in (-1, 0, 1) for j in (-1, 0, 1) if (i, j) != (0, 0)]
    if case == 4:  # ring of six blocks (the target pushed out through the ring)
        return [square(d * np.cos(a), d * np.sin(a)) for a in np.arange(6) * np.pi / 3]
    if case == 5:  # corridor between two rows of two blocks, a backer, open front
        return [square(-d, 0)] + [square(i * d, j * d) for i in (-1, 0) for j in (-1, 1)]
    if case == 6:  # slot with two backers in a row
        return [square(-d, 0), square(-2 * d, 0), *bars(-2 * d - n, front_edge)]
    if case == 7:  # pocket: a bar on one side, a row of blocks on the other, a backer
        c, h = (-d - n + front_edge) / 2, (front_edge + d + n) / 2
        return [square(-d, 0), (c, bar_v, h, w), square(0, -d), square(-d, -d)]
    if case == 8:  # staggered cluster: blocks offset by half a block on both sides, backer and front
        return [square(-d, 0), square(d, 0)] + [square(k * d / 2, j * d) for k in (-1, 1) for j in (-1, 1)]
    raise ValueError(f"constrained-space case must be 1..{N_CASES}, got {case}")


def constrained_case(case: int, seed: int, center_xy: tuple[float, float] = (0.0, 0.0)) -> ConstrainedCase:
    """The placements of one case at one seed, and the push that frees its target."""
    if not 1 <= case <= N_CASES:
        raise ValueError(f"constrained-space case must be 1..{N_CASES}, got {case}")
    rng = np.random.default_rng([seed, case])
    s = rng.uniform(0.018, 0.024)  # target half-size
    g = rng.uniform(0.002, 0.008)  # narrower than a finger (12 mm)
    n = s * rng.uniform(0.9, 1.0)
    w = rng.uniform(0.015, 0.02)
    hz = rng.uniform(0.02, 0.03)
    rot = rng.uniform(0, 2 * np.pi)
    c, sn = np.cos(rot), np.sin(rot)
    cu = -LAYOUT_SHIFT_M + rng.uniform(-0.01, 0.01)
    cv = rng.uniform(-0.015, 0.015)

    def world(u: float, v: float) -> tuple[float, float]:
        u, v = u + cu, v + cv
        return center_xy[0] + c * u - sn * v, center_xy[1] + sn * u + c * v

    tx, ty = world(0.0, 0.0)
    out = [Placement(_box("target_box", s, s, hz), tx, ty, rot, YELLOW)]
    boxes = _boxes(case, s, g, n, w)
    for k, (u, v, hu, hv) in enumerate(boxes):
        u, v = u + rng.uniform(-0.001, 0.001), v + rng.uniform(-0.001, 0.001)
        x, y = world(u, v)
        color = (*rng.uniform(0.2, 0.7, 3), 1.0)
        out.append(Placement(_box(f"block_{k}", hu, hv, hz * rng.uniform(0.95, 1.1)), x, y,
                             rot + rng.uniform(-0.02, 0.02), color))
    rear = min(u - hu for u, v, hu, hv in boxes if abs(v) < 1e-9)  # the backer row's rear face
    px, py = world(rear - PUSH_START_BEHIND_M, 0.0)
    return ConstrainedCase(case, out, (px, py, float(rot % (2 * np.pi))))


def constrained_layout(case: int, seed: int, center_xy: tuple[float, float] = (0.0, 0.0)) -> list[Placement]:
    """Placements for one case; the target is the first placement (label 1 once loaded)."""
    return constrained_case(case, seed, center_xy).placements


def direct_grasp_successes(sim, target: int = 1, stride: int = 1, limit: int | None = None) -> int:
    """Simulated grasps on the target that succeed: every ``stride``-th pixel of its mask x every grasp channel,
    each tried in the simulator (height-map checks, then physics) from the current scene, which is restored.
    ``limit``: stop counting once this many succeeded."""
    obs = sim.observe()
    rows, cols = np.nonzero(obs.label == target)
    state = sim.save_state()
    hits = 0
    try:
        for r, c in list(zip(rows, cols, strict=True))[::stride]:
            for k in range(sim.space.n_grasp):
                x, y, th = sim.space.grasp_index_to_pose(k, r, c)
                res = sim.grasp(float(x), float(y), float(th), target=target, obs=obs, execute=False)
                if res.physics_steps:
                    sim.restore_state(state)
                hits += int(res.success)
                if limit is not None and hits >= limit:
                    return hits
    finally:
        sim.release_state(state)
    return hits
