"""Malformed meshes in a users' object folder (``evaluate.objects``): a ValueError that names the file and what is
wrong with it, never numpy's own error (which names neither), and no mesh accepted without faces."""

import numpy as np
import pytest

from epg.sim.objects import folder_objects, mesh_vertices

TETRA = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
TETRA_FACES = "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"


def _stl_ascii(vertex_lines: list[str]) -> str:
    body = "".join(f"facet normal 0 0 1\nouter loop\n{''.join(vertex_lines[i:i + 3])}endloop\nendfacet\n"
                   for i in range(0, len(vertex_lines), 3))
    return f"solid part\n{body}endsolid part\n"


@pytest.mark.parametrize("name, text, what", [
    ("two_coords.obj", "v 0 0\nv 1 0\nv 0 1\nv 1 1\nv 0 0\nv 1 1\nf 1 2 3\n", r"line 1: .*3 coordinates"),
    ("ragged.obj", "v 0 0 0\nv 1 0\n" + TETRA[16:] + "v 1 1 1\nf 1 2 3\n", r"line 2: .*3 coordinates"),
    ("word.obj", "v 0 0 0\nv 1 0 x\nv 0 1 0\nv 0 0 1\nf 1 2 3\n", r"line 2: .*not a number"),
    ("no_faces.obj", TETRA, r"no faces"),
    ("bad_index.obj", TETRA + "f 1 2 9\n", r"line 5: .*vertex 9.*4 vertices"),
    ("two_corner_face.obj", TETRA + "f 1 2\n", r"line 5: .*at least 3 vertices"),
    ("word_index.obj", TETRA + "f 1 a 3\n", r"line 5: .*vertex index"),
])
def test_a_malformed_obj_names_the_file_and_the_fault(tmp_path, name, text, what):
    (tmp_path / name).write_text(text)
    with pytest.raises(ValueError, match=rf"{name}: .*{what}"):
        mesh_vertices(tmp_path / name)
    with pytest.raises(ValueError, match=rf"{name}: "):  # the folder reader passes the same error on
        folder_objects(str(tmp_path))


def test_a_malformed_ascii_stl_names_the_file_and_the_fault(tmp_path):
    good = ["vertex 0 0 0\n", "vertex 1 0 0\n", "vertex 0 1 0\n", "vertex 0 0 0\n", "vertex 0 0 1\n",
            "vertex 1 0 0\n"]
    (tmp_path / "short_vertex.stl").write_text(_stl_ascii([*good[:4], "vertex 0 0\n", good[5]]))
    with pytest.raises(ValueError, match=r"short_vertex.stl: .*3 coordinates"):
        mesh_vertices(tmp_path / "short_vertex.stl")
    (tmp_path / "word.stl").write_text(_stl_ascii([*good[:4], "vertex 0 zero 1\n", good[5]]))
    with pytest.raises(ValueError, match=r"word.stl: .*not a number"):
        mesh_vertices(tmp_path / "word.stl")
    (tmp_path / "incomplete.stl").write_text(_stl_ascii(good[:5]))
    with pytest.raises(ValueError, match=r"incomplete.stl: .*5 vertex lines.*three"):
        mesh_vertices(tmp_path / "incomplete.stl")


def test_a_binary_stl_without_triangles_or_header_is_refused(tmp_path):
    (tmp_path / "empty.stl").write_bytes(b"\0" * 80 + np.uint32(0).tobytes())
    with pytest.raises(ValueError, match=r"empty.stl: .*no triangles"):
        mesh_vertices(tmp_path / "empty.stl")
    (tmp_path / "cut.stl").write_bytes(b"\0" * 50)
    with pytest.raises(ValueError, match=r"cut.stl: .*50 bytes.*84"):
        mesh_vertices(tmp_path / "cut.stl")


def test_well_formed_meshes_read_as_before(tmp_path):
    # optional w / vertex colours after x y z, relative (negative) and slashed face indices, other records
    (tmp_path / "tetra.obj").write_text("# a comment\no tetra\n" + TETRA.replace("v 0 0 1", "v 0 0 1 1.0 0.5 0.5")
                                        + "vn 0 0 1\nvt 0 0\nusemtl a\ns off\n"
                                        + "f 1/1/1 3/1/1 2/1/1\nf 1//1 2//1 4//1\nf -4 -1 -2\nf 2 3 4\n")
    v = mesh_vertices(tmp_path / "tetra.obj")
    assert v.shape == (4, 3) and np.array_equal(v, np.eye(4, 3, -1))
    (tmp_path / "tri.stl").write_text(_stl_ascii(["vertex 0 0 0\n", "vertex 1 0 0\n", "vertex 0 1 0\n",
                                                  "vertex 0 0 0\n", "vertex 0 0 1\n", "vertex 1 0 0\n"]))
    assert mesh_vertices(tmp_path / "tri.stl").shape == (6, 3)
