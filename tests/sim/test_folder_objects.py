"""Users' own objects: a folder of .obj / .stl meshes and URDFs, scaled by the library's rule, dropped as a pile."""

import numpy as np
import pytest

from epg.sim.config import SimSettings
from epg.sim.env import PushGraspSim
from epg.sim.objects import TARGET_MIDDLE_EXTENT_M, folder_objects, mesh_vertices, objects_of

BOX = np.array([[x, y, z] for x in (0, 2) for y in (0, 4) for z in (0, 6)], float)  # 2 x 4 x 6 units
FACES = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1), (2, 3, 7), (2, 7, 6), (0, 2, 6),
         (0, 6, 4), (1, 5, 7), (1, 7, 3)]


def _write_obj(path, verts, scale=1.0):
    lines = [f"v {x * scale} {y * scale} {z * scale}" for x, y, z in verts]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in FACES]
    path.write_text("\n".join(lines) + "\n")


def _write_binary_stl(path, verts):
    tri = np.zeros(len(FACES), dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    tri["v"] = verts[np.array(FACES)]
    path.write_bytes(b"\0" * 80 + np.uint32(len(FACES)).tobytes() + tri.tobytes())


@pytest.fixture()
def folder(tmp_path):
    _write_obj(tmp_path / "brick.obj", BOX)                  # metres? no: 2 x 4 x 6 "units", scaled anyway
    _write_binary_stl(tmp_path / "bar.stl", BOX * [1, 1, 3])  # 2 x 4 x 18: the longest side caps the scale
    _write_obj(tmp_path / "part_mesh.obj", BOX, 10.0)
    (tmp_path / "part.urdf").write_text(
        '<robot name="part"><link name="base"><inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" '
        'iyy="1e-4" iyz="0" izz="1e-4"/></inertial><visual><geometry><mesh filename="part_mesh.obj" scale="0.5"/>'
        '</geometry></visual><collision><geometry><mesh filename="part_mesh.obj" scale="0.5"/></geometry>'
        '</collision></link></robot>')
    (tmp_path / "notes.txt").write_text("not an object")
    return tmp_path


def test_folder_objects_are_scaled_by_the_library_rule(folder):
    specs = {s.name: s for s in folder_objects(str(folder))}
    assert set(specs) == {"bar", "brick", "part"}  # the URDF's own mesh is not listed twice
    assert specs["brick"].family == "mesh" and specs["part"].family == "user_urdf"
    assert specs["brick"].scale * 4 == pytest.approx(TARGET_MIDDLE_EXTENT_M)  # middle extent 4 units -> 5 cm
    assert specs["bar"].scale * 18 == pytest.approx(0.10)  # longest 18 units -> at most 10 cm
    assert specs["part"].scale * 4 * 10 * 0.5 == pytest.approx(TARGET_MIDDLE_EXTENT_M)  # through the URDF's scale
    assert np.ptp(mesh_vertices(folder / "bar.stl"), axis=0) == pytest.approx([2, 4, 18])


def test_a_pile_of_folder_objects_settles_in_the_workspace(folder):
    with PushGraspSim(SimSettings(image_size=64)) as sim:
        sim.reset_scene(5, seed=1, split=str(folder))
        assert len(sim.objects) == 5 and sim.last_settle_ok and not sim.outside_workspace()
        assert {o.spec.name for o in sim.objects.values()} <= {"bar", "brick", "part"}
        obs = sim.observe()
        assert len(np.unique(obs.label)) >= 3 and obs.height_m.max() < 0.12


def test_bad_object_folders_say_which_file(tmp_path):
    with pytest.raises(ValueError, match="no .obj, .stl or .urdf"):
        objects_of(str(tmp_path))
    (tmp_path / "flat.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\n")
    with pytest.raises(ValueError, match="flat.obj: flat"):
        folder_objects(str(tmp_path))
    with pytest.raises(ValueError, match="folder of meshes"):
        objects_of(str(tmp_path / "missing"))
