"""The object sets of the generalisation evaluation: written as folders users could bring, read by the library's
own rule, and solid in the simulator (compound collision that keeps a mug's handle open)."""

import numpy as np
import pybullet as p
import pytest

from epg.sim.everyday import HOUSEHOLD, KINDS, shape, write_everyday, write_household
from epg.sim.objects import MAX_EXTENT_M, TARGET_MIDDLE_EXTENT_M, folder_objects, mesh_vertices


def test_everyday_shapes_are_split_like_the_library_and_the_same_for_the_same_seed(tmp_path):
    a = write_everyday(tmp_path / "a", per_kind=6, seed=3)
    b = write_everyday(tmp_path / "b", per_kind=6, seed=3)
    assert a == b
    assert a["test"] == [f"{k}_{i:02d}" for k in KINDS for i in (0, 5)]  # index % 5 == 0
    assert len(a["train"]) == 4 * len(KINDS)
    for split in ("train", "test"):
        for name in a[split]:
            assert (tmp_path / "a" / split / f"{name}.urdf").read_text() == \
                (tmp_path / "b" / split / f"{name}.urdf").read_text()
    c = write_everyday(tmp_path / "c", per_kind=6, seed=4)
    assert (tmp_path / "a/test/mug_00.obj").read_text() != (tmp_path / "c/test/mug_00.obj").read_text()
    assert c["test"] == a["test"]


def test_rewriting_a_folder_leaves_no_object_of_the_previous_size(tmp_path):
    write_everyday(tmp_path, per_kind=10)
    write_everyday(tmp_path, per_kind=6)
    assert len(folder_objects(str(tmp_path / "train"))) == 4 * len(KINDS)


@pytest.mark.parametrize("folder", ["household", "everyday/test"])
def test_every_object_gets_the_library_size(tmp_path, folder):
    write_household(tmp_path / "household")
    write_everyday(tmp_path / "everyday", per_kind=5)
    specs = folder_objects(str(tmp_path / folder))
    assert len(specs) == (len(HOUSEHOLD) if folder == "household" else len(KINDS))
    for s in specs:
        mesh = s.path if s.family == "mesh" else s.path.replace(".urdf", ".obj")
        ext = np.sort(np.ptp(mesh_vertices(mesh), axis=0)) * s.scale
        # the library's rule: middle extent 5 cm unless that would make the longest over 10 cm
        assert ext[2] <= MAX_EXTENT_M + 1e-9 and ext[1] <= TARGET_MIDDLE_EXTENT_M + 1e-9, (s.name, ext)
        assert np.isclose(ext[1], TARGET_MIDDLE_EXTENT_M) or np.isclose(ext[2], MAX_EXTENT_M), (s.name, ext)


def test_every_generated_object_is_thicker_than_what_the_grasp_check_reads_as_table(tmp_path):
    """Once scaled, the thinnest side is at least 6 mm: the grasp check reads heights under 4 mm
    (``TABLE_HEIGHT_M``) as empty table (the first plates were 2.5-5 mm thick)."""
    from epg.action_space import TABLE_HEIGHT_M

    write_everyday(tmp_path, per_kind=10)
    for split in ("train", "test"):
        for s in folder_objects(str(tmp_path / split)):
            thin = np.ptp(mesh_vertices(s.path.replace(".urdf", ".obj")), axis=0).min() * s.scale
            assert thin >= 0.006 > TABLE_HEIGHT_M, (s.name, thin)


def test_a_mugs_handle_is_open_in_the_simulator(sim, tmp_path):
    """The collision is the union of the parts, not a convex hull: a ray through the gap between handle and
    body passes, one through the body is stopped."""
    write_everyday(tmp_path, per_kind=1)
    spec = next(s for s in folder_objects(str(tmp_path / "test")) if s.name == "mug_00")
    parts = shape("mug", np.random.default_rng([0, KINDS.index("mug")]))
    body_r = parts[0].size[0]
    reach = parts[3].xyz[0] - body_r  # the handle's upright bar sits this far out from the body
    from epg.sim.objects import spawn

    sim._reset_world()
    body = spawn(sim.client, spec, [0, 0, 0.2], [0, 0, 0, 1])
    s = spec.scale
    gap_x = (body_r + reach / 2) * s
    hit_gap = p.rayTest([gap_x, -0.2, 0.2], [gap_x, 0.2, 0.2], physicsClientId=sim.client)[0][0]
    hit_body = p.rayTest([0, -0.2, 0.2], [0, 0.2, 0.2], physicsClientId=sim.client)[0][0]
    assert hit_body == body and hit_gap != body
    sim._reset_world()


def test_piles_of_each_set_come_to_rest(sim, tmp_path):
    write_household(tmp_path / "household")
    write_everyday(tmp_path / "everyday", per_kind=5)
    for folder in ("household", "everyday/test"):
        sim.reset_scene(12, 1, str(tmp_path / folder))
        assert len(sim.objects) == 12 and sim.last_settle_ok
        assert len(np.unique(sim.observe().label)) > 8  # most of them visible from above
