"""Generated constrained spaces: seeded tight layouts beside the eight hand-made cases (``epg.sim.constrained``).

A generated layout is a yellow box target among other objects in one of ``KINDS``, with random sizes, gaps and
pose, no two objects overlapping as placed (tested: interpenetrating boxes fly apart when the scene settles).
It is kept only when its settle ends at rest and simulation shows the two things the eight cases are built to
show (``check_layout``): no direct grasp on the target succeeds (every pixel of its mask x all 18 orientations), and
some push makes one succeed (pushes from ``candidate_pushes``: 8 directions x 3 lines, each starting behind
whatever lies on its line). The generator is not tuned to the policy: the kinds and ranges are fixed here, and
the check alone decides what is kept.

Kinds (u: the layout's own axis, v across it):
- ``grid``: the target in a 2-3 x 2-3 grid of blocks, at a random cell;
- ``corner``: the target in the corner of two long bars (an L), with 0-2 blocks on its open sides;
- ``corridor``: the target between two long bars, with blocks before and behind it at random gaps;
- ``taller``: the target lower than the four blocks walling it in (the kind the eight cases lack);
- ``round``: the target among 5-7 upright cylinders.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from epg.sim.constrained import YELLOW, direct_grasp_successes
from epg.sim.env import Placement
from epg.sim.objects import ObjectSpec

KINDS = ("grid", "corner", "corridor", "taller", "round")
PUSH_DIRECTIONS = 8  # candidate push directions of the check, 45 degrees apart
PUSH_START_BEHIND_M = 0.02  # a candidate push starts this far behind the last object on its line
MIN_TARGET_M2 = 4e-4  # the target must show at least this much of its top (its smallest is 34 x 34 mm)


@dataclass(frozen=True)
class Layout:
    kind: str
    seed: int
    placements: list[Placement]  # the target first (label 1 once loaded)

    @property
    def name(self) -> str:
        return f"{self.kind}-{self.seed}"


def _box(name: str, hx: float, hy: float, hz: float) -> ObjectSpec:
    return ObjectSpec(name, "box", "test", (hx, hy, hz), 0.1)


def _cylinder(name: str, r: float, h: float) -> ObjectSpec:
    return ObjectSpec(name, "cylinder", "test", (r, h), 0.1)


def _parts(kind: str, rng: np.random.Generator, s: float, hz: float, g) -> list[tuple]:
    """Neighbours as (spec kind, u, v, yaw offset, dims) around a target of half-size ``s`` at the origin;
    ``g()`` draws one gap."""
    u = rng.uniform
    if kind == "grid":
        rows, cols = rng.integers(2, 4), rng.integers(2, 4)
        ti, tj = rng.integers(rows), rng.integers(cols)
        # one gap between consecutive rows and one between consecutive columns (a gap drawn per block let two
        # neighbours of one row overlap); neighbours no larger than the target, so cells 2s + gap apart never touch
        ru = np.concatenate([[0.0], np.cumsum([2 * s + g() for _ in range(rows - 1)])])
        cv = np.concatenate([[0.0], np.cumsum([2 * s + g() for _ in range(cols - 1)])])
        out = []
        for i in range(rows):
            for j in range(cols):
                if (i, j) == (ti, tj):
                    continue
                n = s * u(0.85, 1.0)
                out.append(("box", float(ru[i] - ru[ti]), float(cv[j] - cv[tj]), 0.0, (n, n, hz * u(0.9, 1.15))))
        return out
    if kind == "corner":
        w, length = u(0.012, 0.02), u(0.06, 0.1)
        gu, gv = g(), g()
        # the bar beside the target (u < 0) runs on past the other bar's outer face and closes the corner; the
        # other bar starts 1.5 mm clear of its inner face (the two shared their corner square, and such
        # interpenetrating boxes fly apart when the scene settles)
        v0, v1 = -(s + gv + 2 * w), length - s - 0.01
        u0, u1 = -(s + gu) + 0.0015, length - s - 0.01
        out = [("box", -(s + gu + w), (v0 + v1) / 2, 0.0, (w, (v1 - v0) / 2, hz * u(0.9, 1.2))),
               ("box", (u0 + u1) / 2, -(s + gv + w), 0.0, ((u1 - u0) / 2, w, hz * u(0.9, 1.2)))]
        for side in rng.permutation([(1, 0), (0, 1)])[: rng.integers(0, 3)]:
            n = s * u(0.85, 1.0)
            d = s + g() + n
            out.append(("box", side[0] * d, side[1] * d, 0.0, (n, n, hz * u(0.9, 1.15))))
        return out
    if kind == "corridor":
        w, half = u(0.012, 0.02), u(0.05, 0.08)
        out = [("box", 0.0, sgn * (s + g() + w), 0.0, (half, w, hz * u(0.9, 1.2))) for sgn in (-1, 1)]
        for sgn in (-1, 1):
            if rng.random() < 0.8:
                n = s * u(0.85, 1.0)  # within the walls' inner faces (s + gap)
                out.append(("box", sgn * (s + u(0.002, 0.012) + n), 0.0, 0.0, (n, n, hz * u(0.9, 1.15))))
        return out
    if kind == "taller":
        out = []
        for a in np.arange(4) * np.pi / 2:
            n = s * u(0.9, 1.1)  # with yaw within 0.05 rad, neighbouring blocks' corners stay apart
            d = s + u(0.004, 0.016) + n
            out.append(("box", d * np.cos(a), d * np.sin(a), u(-0.05, 0.05), (n, n, u(0.035, 0.05))))
        return out
    if kind == "round":
        k_max = int(rng.integers(5, 8))
        r = u(0.014, 0.022)
        a0 = u(0, 2 * np.pi)
        gaps = [g() for _ in range(7)]
        heights = [2 * hz * u(0.9, 1.3) for _ in range(7)]
        # each cylinder a gap from the target's side in its direction: the square's support distance
        # s (|cos a| + |sin a|) + r clears it; then as many as fit around without touching (they overlapped
        # the target's corners and each other before)
        for k in range(k_max, 2, -1):
            a = a0 + 2 * np.pi * np.arange(k) / k
            d = s * (np.abs(np.cos(a)) + np.abs(np.sin(a))) + r + np.array(gaps[:k])
            xy = np.stack([d * np.cos(a), d * np.sin(a)], 1)
            if (np.linalg.norm(xy - np.roll(xy, -1, 0), axis=1) >= 2 * r + 0.001).all():
                break
        else:
            raise RuntimeError(f"round layout: no ring of 3 or more cylinders of radius {r:.3f} m fits")
        return [("cylinder", float(x), float(y), 0.0, (r, heights[i])) for i, (x, y) in enumerate(xy)]
    raise ValueError(f"unknown layout kind {kind!r}; kinds: {KINDS}")


def generated_layout(kind: str, seed: int, center_xy: tuple[float, float] = (0.0, 0.0)) -> Layout:
    """One layout of ``kind`` at ``seed`` (same kind and seed, same layout), before any check."""
    if kind not in KINDS:
        raise ValueError(f"unknown layout kind {kind!r}; kinds: {KINDS}")
    rng = np.random.default_rng([seed, KINDS.index(kind), 7])
    s = rng.uniform(0.017, 0.024)
    hz = rng.uniform(0.01, 0.016) if kind == "taller" else rng.uniform(0.018, 0.03)
    rot = rng.uniform(0, 2 * np.pi)
    c, sn = np.cos(rot), np.sin(rot)
    cu, cv = rng.uniform(-0.02, 0.02, 2)

    def world(u: float, v: float) -> tuple[float, float]:
        u, v = u + cu, v + cv
        return center_xy[0] + c * u - sn * v, center_xy[1] + sn * u + c * v

    gap = lambda: rng.uniform(0.002, 0.008)  # noqa: E731  narrower than a finger (12 mm)
    parts = _parts(kind, rng, s, hz, gap)
    out = [Placement(_box("target_box", s, s, hz), *world(0.0, 0.0), rot, YELLOW)]
    for k, (shape, u, v, dyaw, dims) in enumerate(parts):
        spec = _box(f"block_{k}", *dims) if shape == "box" else _cylinder(f"cylinder_{k}", *dims)
        out.append(Placement(spec, *world(u, v), rot + dyaw, (*rng.uniform(0.2, 0.7, 3), 1.0)))
    return Layout(kind, seed, out)


def _reach(pl: Placement) -> float:
    """Half the diagonal of a placement's footprint (a bound on how far it reaches from its centre)."""
    d = pl.spec.dims_m
    return float(np.hypot(d[0], d[1])) if pl.spec.family == "box" else float(d[0])


def candidate_pushes(placements: list[Placement], directions: int = PUSH_DIRECTIONS) -> list[tuple[float, float,
                                                                                                   float]]:
    """Pushes (x, y, direction) the check tries: for each direction, along three lines (through the target's
    centre and one target half-size to either side), each starting ``PUSH_START_BEHIND_M`` behind the farthest
    object whose footprint reaches the line, on the side the push comes from."""
    t = placements[0]
    half = t.spec.dims_m[0]
    out = []
    for k in range(directions):
        th = 2 * np.pi * k / directions
        d, n = np.array([np.cos(th), np.sin(th)]), np.array([-np.sin(th), np.cos(th)])
        for off in (-half, 0.0, half):
            origin = np.array([t.x, t.y]) + off * n
            back = half + 0.0
            for pl in placements:
                rel = np.array([pl.x, pl.y]) - origin
                if abs(rel @ n) < _reach(pl) and rel @ d < 0:
                    back = max(back, -(rel @ d) + _reach(pl))
            x, y = origin - (back + PUSH_START_BEHIND_M) * d
            out.append((float(x), float(y), float(th)))
    return out


def check_layout(sim, layout: Layout, stride: int = 1) -> dict:
    """Load the layout and test it: ``direct`` = direct grasps on the target that succeed (every ``stride``-th
    mask pixel x every orientation; must be 0), then each candidate push from the loaded scene until one leaves
    the target on the table with some grasp on it succeeding (``freeing_push``; None if none does).
    ``kept``: the layout's settle ended at rest (``settled``), no direct grasp succeeds and a freeing push exists."""
    sim.load_layout(layout.placements)
    settled = bool(sim.last_settle_ok)  # a layout still moving after its settle is not the layout generated
    visible_m2 = (sim.observe().label == 1).sum() * sim.space.pixel_size_m ** 2
    on_table = settled and sim.outside_workspace() == [] and visible_m2 >= MIN_TARGET_M2
    direct = direct_grasp_successes(sim, stride=stride, limit=1) if on_table else -1
    freeing, tried = None, 0
    if on_table and direct == 0:
        state = sim.save_state()
        try:
            for push in candidate_pushes(layout.placements):
                tried += 1
                res = sim.push(*push)
                ok = (not res.blocked and 1 in sim.objects and 1 not in sim.outside_workspace()
                      and direct_grasp_successes(sim, stride=2, limit=1) > 0)
                sim.restore_state(state)
                if ok:
                    freeing = push
                    break
        finally:
            sim.release_state(state)
    return {"kind": layout.kind, "seed": layout.seed, "settled": settled, "on_table": bool(on_table),
            "direct": int(direct),
            "pushes_tried": tried, "freeing_push": freeing,
            "kept": bool(on_table and direct == 0 and freeing is not None)}
