"""The object library: pybullet_data's random_urdfs scaled to fit the gripper, plus primitive shapes.

The paper trains and tests on the object sets of its reference work (3DNet / GraspNet-1B meshes); none of them can
be installed here, so this library is built from what pybullet ships. The split is fixed and by object: in every
family, every fifth object (index % 5 == 0) is a test object and never appears in training data.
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
    family: str  # "urdf", "box", "cylinder", "prism"
    split: str  # "train" or "test"
    dims_m: tuple[float, ...] = ()
    mass_kg: float = 0.1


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
    if split not in ("train", "test", "all"):
        raise ValueError(f"object split must be 'train', 'test' or 'all', got {split!r}")
    return [s for s in catalog() if (split == "all" or s.split == split) and (family is None or s.family == family)]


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
    ext = np.sort(verts.max(0) - verts.min(0))
    if ext[1] <= 0:
        return float("inf")
    return float(min(TARGET_MIDDLE_EXTENT_M / ext[1], MAX_EXTENT_M / ext[2]))


def _prism_vertices(side: float, height: float) -> list[list[float]]:
    r = side / np.sqrt(3.0)  # circumradius of an equilateral triangle
    tri = [(r * np.cos(a), r * np.sin(a)) for a in (np.pi / 2, np.pi / 2 + 2 * np.pi / 3, np.pi / 2 + 4 * np.pi / 3)]
    return [[x, y, z] for z in (-height / 2, height / 2) for x, y in tri]


def spawn(client: int, spec: ObjectSpec, position, orientation, color=None) -> int:
    """Create one object in the given PyBullet client; returns its body id."""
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
