"""The object library: pybullet_data's random_urdfs scaled to fit the gripper, plus primitive shapes.

The paper trains and tests on the object sets of its reference work (3DNet / GraspNet-1B meshes); none of them can
be installed here, so this library is built from what pybullet ships. The split is fixed and by object: in every
family, every fifth object (index % 5 == 0) is a test object and never appears in training data.

Users' own objects: ``objects_of("<folder>")`` (setting ``evaluate.objects``) reads every .obj / .stl mesh and
every .urdf in a folder and scales each by the same rule as the shipped meshes (``scale_for_extents``). Meshes
become single rigid bodies whose collision shape is the mesh's convex hull (PyBullet's rule for moving meshes).
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p
import pybullet_data

N_RANDOM_URDFS = 1000
N_PRIMITIVES = {"box": 40, "cylinder": 30, "prism": 30}
# The shipped random_urdfs are 8-19 cm across; scale each so that its middle extent is this long (the side it is
# usually grasped across when it lies on its largest face), and its longest at most MAX_EXTENT_M.
TARGET_MIDDLE_EXTENT_M = 0.05
MAX_EXTENT_M = 0.10
MASS_RANGE_KG = (0.05, 0.2)
URDF_SCALE_RANGE = (0.2, 1.2)


@dataclass(frozen=True)
class ObjectSpec:
    """One object of the library. ``dims_m``: box half-extents (x, y, z); cylinder (radius, height);
    prism (triangle side, height); empty for random_urdfs."""

    name: str
    family: str  # "urdf", "box", "cylinder", "prism"; users' objects: "mesh", "user_urdf"
    split: str  # "train" or "test", or the users' folder
    dims_m: tuple[float, ...] = ()
    mass_kg: float = 0.1
    path: str = ""  # users' objects: the mesh or URDF file
    scale: float = 1.0  # users' objects: the scaling that gives the library size


def _split(index: int) -> str:
    return "test" if index % 5 == 0 else "train"


@functools.lru_cache(maxsize=1)
def catalog() -> tuple[ObjectSpec, ...]:
    """All objects, in a fixed order that does not depend on the machine (primitives from a fixed seed)."""
    rng = np.random.default_rng(20240917)
    masses = rng.uniform(*MASS_RANGE_KG, size=N_RANDOM_URDFS)
    # A few shipped meshes are flat sheets or slivers; they would need scaling up by 3-7x to fit the rule above.
    specs = [ObjectSpec(f"urdf_{i:03d}", "urdf", _split(i), (), float(masses[i]))
             for i in range(N_RANDOM_URDFS)
             if URDF_SCALE_RANGE[0] <= urdf_scale(f"urdf_{i:03d}") <= URDF_SCALE_RANGE[1]]
    for i in range(N_PRIMITIVES["box"]):
        # half extents: one short side that fits between the jaws, the others 1.5-5 cm
        hx, hy = rng.uniform(0.012, 0.03), rng.uniform(0.012, 0.045)
        hz = rng.uniform(0.012, 0.03)
        specs.append(ObjectSpec(f"box_{i:02d}", "box", _split(i), (hx, hy, hz), float(rng.uniform(*MASS_RANGE_KG))))
    for i in range(N_PRIMITIVES["cylinder"]):
        radius, height = rng.uniform(0.012, 0.03), rng.uniform(0.03, 0.08)
        specs.append(ObjectSpec(f"cylinder_{i:02d}", "cylinder", _split(i), (radius, height),
                                float(rng.uniform(*MASS_RANGE_KG))))
    for i in range(N_PRIMITIVES["prism"]):
        side, height = rng.uniform(0.03, 0.065), rng.uniform(0.02, 0.05)
        specs.append(ObjectSpec(f"prism_{i:02d}", "prism", _split(i), (side, height),
                                float(rng.uniform(*MASS_RANGE_KG))))
    return tuple(specs)


def objects_of(split: str, family: str | None = None) -> list[ObjectSpec]:
    """The library's "train", "test" or "all" objects, or the objects in a users' folder (any other string)."""
    if split not in ("train", "test", "all"):
        if not Path(split).is_dir():
            raise ValueError(f"object split must be 'train', 'test', 'all' or a folder of meshes/URDFs, got {split!r}")
        return [s for s in folder_objects(split) if family is None or s.family == family]
    return [s for s in catalog() if (split == "all" or s.split == split) and (family is None or s.family == family)]


MESH_SUFFIXES = (".obj", ".stl")


def scale_for_extents(extents_m) -> float:
    """The library's size rule: scale so that the middle extent is TARGET_MIDDLE_EXTENT_M and the longest at most
    MAX_EXTENT_M (inf for a flat sheet, whose middle extent is 0)."""
    ext = np.sort(np.asarray(extents_m, dtype=float))
    if ext[1] <= 0:
        return float("inf")
    return float(min(TARGET_MIDDLE_EXTENT_M / ext[1], MAX_EXTENT_M / ext[2]))


def mesh_vertices(path: str | Path) -> np.ndarray:
    """(N, 3) vertices of an .obj or .stl (ASCII or binary) file, in the file's units.

    A malformed file (a vertex without three numbers, a face with fewer than three corners or pointing at a vertex
    the file does not have, an ASCII STL whose vertex lines do not come in threes, a binary STL cut short) or a mesh
    without faces is a ValueError that names the file, the line and what is wrong."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".obj":
        lines = path.read_text(errors="replace").splitlines()
        verts = _vertex_rows(path, [(i, line) for i, line in enumerate(lines, 1) if line.startswith("v ")])
        faces = [(i, line) for i, line in enumerate(lines, 1) if line.startswith("f ")]
        if not faces:
            raise ValueError(f"{path}: has no faces ('f' lines), only {len(verts)} vertices; an object needs a "
                             f"solid mesh")
        for i, line in faces:
            _check_face(path, i, line.split()[1:], len(verts))
    elif suffix == ".stl":
        raw = path.read_bytes()
        if raw[:5].lower() == b"solid" and b"vertex" in raw[:2000]:
            lines = raw.decode(errors="replace").splitlines()
            verts = _vertex_rows(path, [(i, line) for i, line in enumerate(lines, 1)
                                        if line.strip().startswith("vertex")])
            if len(verts) % 3:
                raise ValueError(f"{path}: has {len(verts)} vertex lines; an ASCII STL's facets have three each "
                                 f"(one triangle per 'outer loop')")
        else:
            if len(raw) < 84:
                raise ValueError(f"{path}: is {len(raw)} bytes, shorter than a binary STL's 84 bytes of header "
                                 f"and triangle count (and not an ASCII STL: no 'solid ... vertex')")
            n = int(np.frombuffer(raw[80:84], dtype="<u4")[0])
            if n == 0:
                raise ValueError(f"{path}: a binary STL with no triangles (faces); an object needs a solid mesh")
            if len(raw) < 84 + 50 * n:
                raise ValueError(f"{path}: a binary STL of {n} triangles needs {84 + 50 * n} bytes, has {len(raw)}")
            tri = np.frombuffer(raw[84:84 + 50 * n], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)),
                                                                      ("a", "<u2")]))
            verts = tri["v"].reshape(-1, 3).astype(float)
    else:
        raise ValueError(f"{path}: not a mesh this library reads ({', '.join(MESH_SUFFIXES)})")
    if len(verts) < 4:
        raise ValueError(f"{path}: has {len(verts)} vertices; an object needs a solid mesh")
    return verts


def _vertex_rows(path: Path, lines: list[tuple[int, str]]) -> np.ndarray:
    """(N, 3) floats from numbered vertex lines ("v x y z ..." or "vertex x y z"): the first three numbers after
    the keyword; a line with fewer, or with something else than a number, is named."""
    rows = []
    for i, line in lines:
        fields = line.split()[1:4]
        if len(fields) < 3:
            raise ValueError(f"{path}: line {i}: a vertex needs 3 coordinates (x y z), has {len(fields)}: "
                             f"{line.strip()!r}")
        rows.append(fields)
    try:
        return np.array(rows, dtype=float).reshape(-1, 3)
    except ValueError:  # which line: numpy's message names neither
        for (i, line), fields in zip(lines, rows, strict=True):
            try:
                np.array(fields, dtype=float)
            except ValueError:
                raise ValueError(f"{path}: line {i}: a vertex coordinate is not a number: {line.strip()!r}") from None
        raise


def _check_face(path: Path, i: int, corners: list[str], n_vertices: int) -> None:
    """An OBJ face ("f a b c ...", each corner "v", "v/t", "v//n" or "v/t/n", 1-based or negative = from the end):
    at least three corners, each an index of one of the file's vertices."""
    if len(corners) < 3:
        raise ValueError(f"{path}: line {i}: a face needs at least 3 vertices, has {len(corners)}")
    for c in corners:
        try:
            k = int(c.split("/")[0])
        except ValueError:
            raise ValueError(f"{path}: line {i}: {c!r} is not a vertex index (a face corner is v, v/t, v//n or "
                             f"v/t/n)") from None
        if k == 0 or abs(k) > n_vertices:
            raise ValueError(f"{path}: line {i}: the face refers to vertex {k}; the file has {n_vertices} vertices")


def _urdf_mesh(urdf: Path) -> tuple[Path, float]:
    """The (first) mesh of a URDF and its scale attribute (1 if none)."""
    text = urdf.read_text(errors="replace")
    m = re.search(r'filename="([^"]+)"', text)
    if m is None:
        raise ValueError(f"{urdf}: has no mesh (<mesh filename=...>); only mesh URDFs are read, as in the library")
    scale = re.search(r'<mesh[^>]*scale="([0-9.eE+-]+)', text)
    return urdf.parent / m.group(1).replace("package://", ""), float(scale.group(1)) if scale else 1.0


@functools.lru_cache(maxsize=8)
def folder_objects(folder: str) -> tuple[ObjectSpec, ...]:
    """A users' object set: every .obj/.stl mesh and .urdf directly in ``folder`` (sorted by name), scaled by the
    library's rule; a URDF's own meshes are not listed twice. Errors name the file that cannot be used."""
    root = Path(folder)
    files = sorted(f for f in root.iterdir() if f.suffix.lower() in (*MESH_SUFFIXES, ".urdf"))
    used_by_urdf = set()
    for f in files:
        if f.suffix.lower() == ".urdf":
            used_by_urdf.add(_urdf_mesh(f)[0].resolve())
    specs = []
    for f in files:
        if f.suffix.lower() == ".urdf":
            mesh, mesh_scale = _urdf_mesh(f)
            if not mesh.exists():
                raise ValueError(f"{f}: its mesh {mesh} does not exist")
            family, ext = "user_urdf", np.ptp(mesh_vertices(mesh) * mesh_scale, axis=0)
        elif f.resolve() in used_by_urdf:
            continue
        else:
            family, ext = "mesh", np.ptp(mesh_vertices(f), axis=0)
        scale = scale_for_extents(ext)
        if not np.isfinite(scale) or ext.min() <= 1e-6 * ext.max():
            raise ValueError(f"{f}: flat (extents {np.round(ext, 6).tolist()}); a sheet is not a solid object")
        specs.append(ObjectSpec(f.stem, family, str(root), (), 0.1, str(f.resolve()), scale))
    if not specs:
        raise ValueError(f"{folder}: no .obj, .stl or .urdf files in this folder")
    return tuple(specs)


def spec_by_name(name: str) -> ObjectSpec:
    for s in catalog():
        if s.name == name:
            return s
    raise KeyError(f"no object named {name!r} in the library")


def _urdf_path(name: str) -> Path:
    idx = name.split("_")[1]
    return Path(pybullet_data.getDataPath()) / "random_urdfs" / idx / f"{idx}.urdf"


@functools.cache
def urdf_scale(name: str) -> float:
    """globalScaling that gives the object its library size, from the mesh's vertex extents (no PyBullet needed)."""
    urdf = _urdf_path(name)
    text = urdf.read_text()
    mesh_scale = float(re.search(r'scale="([0-9.eE+-]+)', text).group(1))
    mesh_file = urdf.parent / re.search(r'filename="([^"]+)"', text).group(1)
    verts = np.array([line.split()[1:4] for line in mesh_file.read_text().splitlines() if line.startswith("v ")],
                     dtype=float) * mesh_scale
    return scale_for_extents(verts.max(0) - verts.min(0))


def _prism_vertices(side: float, height: float) -> list[list[float]]:
    r = side / np.sqrt(3.0)  # circumradius of an equilateral triangle
    tri = [(r * np.cos(a), r * np.sin(a)) for a in (np.pi / 2, np.pi / 2 + 2 * np.pi / 3, np.pi / 2 + 4 * np.pi / 3)]
    return [[x, y, z] for z in (-height / 2, height / 2) for x, y in tri]


def spawn(client: int, spec: ObjectSpec, position, orientation, color=None) -> int:
    """Create one object in the given PyBullet client; returns its body id."""
    if spec.family in ("mesh", "user_urdf"):
        return _spawn_user(client, spec, position, orientation, color)
    if spec.family == "urdf":
        # maximal coordinates: single rigid bodies, which Bullet can put to sleep (5x cheaper steps in a pile)
        body = p.loadURDF(str(_urdf_path(spec.name)), position, orientation, globalScaling=urdf_scale(spec.name),
                          useMaximalCoordinates=True,
                          physicsClientId=client)
        p.changeDynamics(body, -1, mass=spec.mass_kg, physicsClientId=client)
        if color is not None:
            p.changeVisualShape(body, -1, rgbaColor=color, physicsClientId=client)
        return body
    if spec.family == "box":
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=spec.dims_m, physicsClientId=client)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=spec.dims_m, rgbaColor=color, physicsClientId=client)
    elif spec.family == "cylinder":
        radius, height = spec.dims_m
        col = p.createCollisionShape(p.GEOM_CYLINDER, radius=radius, height=height, physicsClientId=client)
        vis = p.createVisualShape(p.GEOM_CYLINDER, radius=radius, length=height, rgbaColor=color,
                                  physicsClientId=client)
    elif spec.family == "prism":
        verts = _prism_vertices(*spec.dims_m)
        col = p.createCollisionShape(p.GEOM_MESH, vertices=verts, physicsClientId=client)
        faces = [0, 2, 1, 3, 4, 5, 0, 1, 4, 0, 4, 3, 1, 2, 5, 1, 5, 4, 2, 0, 3, 2, 3, 5]
        vis = p.createVisualShape(p.GEOM_MESH, vertices=verts, indices=faces, rgbaColor=color,
                                  physicsClientId=client)
    else:
        raise ValueError(f"unknown object family {spec.family!r} for {spec.name}")
    return p.createMultiBody(spec.mass_kg, col, vis, position, orientation, useMaximalCoordinates=True,
                             physicsClientId=client)


def _spawn_user(client: int, spec: ObjectSpec, position, orientation, color=None) -> int:
    if spec.family == "user_urdf":
        body = p.loadURDF(spec.path, position, orientation, globalScaling=spec.scale, useMaximalCoordinates=True,
                          physicsClientId=client)
        p.changeDynamics(body, -1, mass=spec.mass_kg, physicsClientId=client)
    else:
        scale = [spec.scale] * 3
        col = p.createCollisionShape(p.GEOM_MESH, fileName=spec.path, meshScale=scale, physicsClientId=client)
        # a fixed colour per object name (no draw from the scene's random stream)
        tint = np.random.default_rng(sum(spec.name.encode())).uniform(0.2, 0.9, 3)
        vis = p.createVisualShape(p.GEOM_MESH, fileName=spec.path, meshScale=scale,
                                  rgbaColor=[*tint, 1.0] if color is None else color, physicsClientId=client)
        if col < 0:
            raise ValueError(f"{spec.path}: PyBullet could not build a collision shape from this mesh")
        body = p.createMultiBody(spec.mass_kg, col, vis, position, orientation, useMaximalCoordinates=True,
                                 physicsClientId=client)
    if color is not None and spec.family == "user_urdf":
        p.changeVisualShape(body, -1, rgbaColor=color, physicsClientId=client)
    return body
