"""Generated constrained spaces: seeded, and kept only when the eight cases' check holds in simulation."""

import numpy as np
import pytest

from epg.sim.constrained import direct_grasp_successes
from epg.sim.layouts import KINDS, candidate_pushes, check_layout, generated_layout


def test_layouts_are_the_same_for_the_same_kind_and_seed_and_differ_otherwise():
    a, b = generated_layout("grid", 3), generated_layout("grid", 3)
    assert a == b and a.placements[0].spec.name == "target_box"
    assert generated_layout("grid", 4).placements != a.placements
    assert generated_layout("corner", 3).placements != a.placements
    with pytest.raises(ValueError, match="unknown layout kind 'maze'"):
        generated_layout("maze", 0)


def test_taller_layouts_wall_a_low_target_in_with_taller_blocks():
    for seed in range(5):
        pl = generated_layout("taller", seed).placements
        target_h = pl[0].spec.dims_m[2]
        assert all(q.spec.dims_m[2] > 2 * target_h for q in pl[1:])


def _outline(pl, n: int = 48) -> np.ndarray:
    """A placement's footprint as a convex polygon (a cylinder's circle as a 48-gon around it)."""
    d = pl.spec.dims_m
    if pl.spec.family == "box":
        local = np.array([[-d[0], -d[1]], [d[0], -d[1]], [d[0], d[1]], [-d[0], d[1]]])
    else:
        a = np.arange(n) * 2 * np.pi / n
        local = d[0] / np.cos(np.pi / n) * np.stack([np.cos(a), np.sin(a)], 1)
    c, s = np.cos(pl.yaw), np.sin(pl.yaw)
    return local @ np.array([[c, s], [-s, c]]) + [pl.x, pl.y]


def _apart(a: np.ndarray, b: np.ndarray) -> bool:
    """Separating-axis test for two convex polygons: True when some edge normal separates them."""
    for poly in (a, b):
        edges = np.roll(poly, -1, 0) - poly
        for nx, ny in np.stack([-edges[:, 1], edges[:, 0]], 1):
            pa, pb = a @ (nx, ny), b @ (nx, ny)
            if pa.max() <= pb.min() or pb.max() <= pa.min():
                return True
    return False


@pytest.mark.parametrize("kind", KINDS)
def test_generated_objects_do_not_interpenetrate(kind):
    """Placed as generated, no two footprints overlap (interpenetrating boxes fly apart when the scene settles:
    measured on corner layouts, whose two bars shared their corner, and on some grid and round ones)."""
    for seed in range(40):
        pl = generated_layout(kind, seed).placements
        polys = [_outline(q) for q in pl]
        bad = [(i, j) for i in range(len(pl)) for j in range(i + 1, len(pl)) if not _apart(polys[i], polys[j])]
        names = [(pl[i].spec.name, pl[j].spec.name) for i, j in bad]
        assert not bad, f"{kind} seed {seed}: overlapping placements {names}"


def test_candidate_pushes_start_outside_every_object():
    layout = generated_layout("corridor", 1)
    for x, y, _ in candidate_pushes(layout.placements):
        for q in layout.placements:
            half = max(q.spec.dims_m[:2]) if q.spec.family == "box" else q.spec.dims_m[0]
            assert (x - q.x) ** 2 + (y - q.y) ** 2 > half ** 2


@pytest.mark.parametrize("kind", KINDS)
def test_a_kept_layout_has_no_direct_grasp_and_its_freeing_push_frees_it(sim, kind):
    """The check's verdict, replayed: the first kept seed of each kind has no successful direct grasp (all
    pixels), and its recorded push makes a grasp on the target succeed."""
    for seed in range(12):
        r = check_layout(sim, generated_layout(kind, seed, sim.space.center_xy))
        if r["kept"]:
            break
    else:
        pytest.fail(f"no {kind} layout kept in 12 seeds")
    sim.load_layout(generated_layout(kind, seed, sim.space.center_xy).placements)
    assert direct_grasp_successes(sim, stride=1) == 0
    res = sim.push(*r["freeing_push"])
    assert not res.blocked and 1 in sim.objects
    assert direct_grasp_successes(sim, stride=2, limit=1) == 1
