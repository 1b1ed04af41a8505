"""Object sets from outside the training library, for measuring generalisation (issue: held-out families).

The training library (``epg.sim.objects``) is pybullet_data's procedural ``random_urdfs`` plus boxes, cylinders and
prisms, split by index. Two further sources are written here as folders of the kind users bring
(``evaluate.objects`` / ``pipeline.evaluate --objects``), scaled by the library's own rule on load
(``objects.folder_objects``):

- ``household``: the everyday meshes pybullet_data ships and the library does not use (a mug, a LEGO brick, a duck,
  a teddy bear, a domino, the Stanford bunny, a torus, a football, a tray; zlib licence, as pybullet). No network
  source of household meshes is reachable here (GitHub and Hugging Face are not; PyPI has no mesh set of everyday
  objects but robosuite's six STLs), so this is the held-out family that nobody on this project designed.
- ``everyday``: a seeded generator of everyday shapes built from boxes and cylinders: bottles, mugs with handles,
  L- and T-shapes, plates and flat tools (a handle and a head). Each object is a URDF whose collision is the union
  of its parts (so a mug's handle and an L's inside corner stay concave, unlike a mesh's convex hull) and whose
  visual is an OBJ of the same parts (the mesh the scaling rule measures). Split by index as the library is:
  every fifth object of each kind is a test object (``<folder>/test``), the rest are training objects
  (``<folder>/train``).

Difference from the paper: the paper tests on its reference work's object sets (3DNet / GraspNet-1B meshes), which
cannot be installed here.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet_data

HOUSEHOLD = {  # name: the mesh, relative to pybullet_data (the meshes the library does not use; jenga and
    # stone are left out: a unit cube and an 8-vertex slab, i.e. boxes, a family the nets were trained on)
    "mug": "objects/mug.obj",
    "lego": "lego/lego.obj",
    "duck": "duck_vhacd.obj",
    "teddy": "teddy2_VHACD_CHs.obj",
    "domino": "domino/domino.obj",
    "bunny": "bunny.obj",
    "torus": "torus/torus_textured.obj",
    "football": "soccerball.obj",
    "tray": "toys/concave_box.obj",
}
KINDS = ("bottle", "mug", "l_shape", "t_shape", "plate", "tool")
CYLINDER_SIDES = 16  # the visual mesh's polygon for a cylinder (collision uses the true cylinder)
COLORS = {"bottle": (0.2, 0.6, 0.3), "mug": (0.85, 0.85, 0.8), "l_shape": (0.8, 0.4, 0.1),
          "t_shape": (0.3, 0.4, 0.8), "plate": (0.9, 0.9, 0.95), "tool": (0.5, 0.3, 0.2)}


def write_household(folder: str | Path) -> list[str]:
    """Copy the household meshes into ``folder`` as ``<name>.obj`` (any previous .obj there is replaced);
    returns the names. The meshes' collision is their convex hull once loaded (PyBullet's rule for moving meshes)."""
    root = Path(folder)
    root.mkdir(parents=True, exist_ok=True)
    src = Path(pybullet_data.getDataPath())
    for name, rel in HOUSEHOLD.items():
        if not (src / rel).is_file():
            raise FileNotFoundError(f"{src / rel}: pybullet_data has no {rel} (household object {name!r}); "
                                    f"this pybullet install differs from the one the project pins")
        shutil.copyfile(src / rel, root / f"{name}.obj")
    (root / "LICENSE.txt").write_text("Meshes from pybullet_data (bullet3/data), zlib licence; see "
                                      "https://github.com/bulletphysics/bullet3.\n")
    return list(HOUSEHOLD)


@dataclass(frozen=True)
class Part:
    """A box (``size`` = half extents x, y, z) or a cylinder along z (``size`` = radius, half-height), centred at
    ``xyz`` (metres, in the object's frame)."""

    kind: str
    size: tuple[float, ...]
    xyz: tuple[float, float, float]


def shape(kind: str, rng: np.random.Generator) -> list[Part]:
    """The parts of one object of ``kind`` at natural size (the scaling rule resizes it on load)."""
    u = rng.uniform
    if kind == "bottle":  # a body and a narrower neck
        r, h = u(0.025, 0.04), u(0.06, 0.1)
        rn, hn = r * u(0.3, 0.5), h * u(0.2, 0.35)
        return [Part("cylinder", (r, h), (0, 0, 0)), Part("cylinder", (rn, hn), (0, 0, h + hn))]
    if kind == "mug":  # a body and a handle of three bars, with a hole between handle and body
        r, h = u(0.03, 0.045), u(0.035, 0.05)
        t, reach = u(0.004, 0.007), u(0.015, 0.025)
        hz = h * u(0.5, 0.7)
        return [Part("cylinder", (r, h), (0, 0, 0)),
                Part("box", (reach / 2 + t, t, t), (r + reach / 2 - t, 0, hz)),
                Part("box", (reach / 2 + t, t, t), (r + reach / 2 - t, 0, -hz)),
                Part("box", (t, t, hz + t), (r + reach, 0, 0))]
    if kind in ("l_shape", "t_shape"):  # two bars of one thickness, at a right angle (T: the stem centred)
        a, b = u(0.04, 0.08), u(0.03, 0.07)  # half-lengths of the bar and the stem
        w, hz = u(0.008, 0.015), u(0.01, 0.02)
        bar = Part("box", (a, w, hz), (0, 0, 0))
        stem_x = -a + w if kind == "l_shape" else 0.0
        return [bar, Part("box", (w, b, hz), (stem_x, w + b, 0))]
    if kind == "plate":  # a flat disc or a flat rectangle, 8-12 mm thick once scaled: its thickness is set against
        # its width, which the scaling rule brings to 5 cm (first version: 4-8 mm at natural size, 2.5-5 mm once
        # scaled, at or under the 4 mm the grasp check reads as empty table: 8 of 185 held-out targets)
        if rng.random() < 0.5:
            r = u(0.04, 0.07)
            return [Part("cylinder", (r, r * u(0.16, 0.24)), (0, 0, 0))]
        hx = u(0.04, 0.07)
        hy = hx * u(0.55, 0.9)  # at least half the length: the width, not the length, sets the scale
        return [Part("box", (hx, hy, hy * u(0.16, 0.24)), (0, 0, 0))]
    if kind == "tool":  # a long thin handle and a flat, wider head (a spatula, a brush)
        hl, hr = u(0.05, 0.08), u(0.006, 0.01)
        head = (u(0.02, 0.035), u(0.015, 0.03), u(0.003, 0.008))
        return [Part("box", (hl, hr, hr), (0, 0, 0)), Part("box", head, (hl + head[0], 0, head[2] - hr))]
    raise ValueError(f"unknown everyday kind {kind!r}; kinds: {KINDS}")


def _box_mesh(size, xyz) -> tuple[np.ndarray, list[tuple[int, int, int]]]:
    hx, hy, hz = size
    v = np.array([[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) + xyz
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    return v, [t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))]


def _cylinder_mesh(size, xyz) -> tuple[np.ndarray, list[tuple[int, int, int]]]:
    r, h = size
    ang = np.arange(CYLINDER_SIDES) * 2 * np.pi / CYLINDER_SIDES
    ring = np.stack([r * np.cos(ang), r * np.sin(ang)], 1)
    v = np.concatenate([np.c_[ring, np.full(CYLINDER_SIDES, -h)], np.c_[ring, np.full(CYLINDER_SIDES, h)],
                        [[0, 0, -h], [0, 0, h]]]) + xyz
    n, bot, top = CYLINDER_SIDES, 2 * CYLINDER_SIDES, 2 * CYLINDER_SIDES + 1
    faces = []
    for i in range(n):
        j = (i + 1) % n
        faces += [(i, j, n + j), (i, n + j, n + i), (bot, j, i), (top, n + i, n + j)]
    return v, faces


def obj_text(parts: list[Part]) -> str:
    """The parts as one Wavefront OBJ (vertices in metres; 1-based faces)."""
    lines, offset = [], 0
    for part in parts:
        v, f = (_box_mesh if part.kind == "box" else _cylinder_mesh)(part.size, np.asarray(part.xyz, float))
        lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in v]
        lines += [f"f {a + offset + 1} {b + offset + 1} {c + offset + 1}" for a, b, c in f]
        offset += len(v)
    return "\n".join(lines) + "\n"


def urdf_text(name: str, kind: str, parts: list[Part], mesh: str, mass_kg: float = 0.1) -> str:
    """One rigid link: the OBJ as its visual (first, so that the scaling rule measures it), each part as a
    collision primitive; inertia of a solid box around the parts."""
    v = np.concatenate([(_box_mesh if p.kind == "box" else _cylinder_mesh)(p.size, np.asarray(p.xyz, float))[0]
                        for p in parts])
    lo, hi = v.min(0), v.max(0)
    c, e = (lo + hi) / 2, hi - lo
    ixx, iyy, izz = (mass_kg / 12 * (e[1] ** 2 + e[2] ** 2), mass_kg / 12 * (e[0] ** 2 + e[2] ** 2),
                     mass_kg / 12 * (e[0] ** 2 + e[1] ** 2))
    rgb = " ".join(f"{x:.2f}" for x in COLORS[kind])
    cols = []
    for p in parts:
        geom = (f'<box size="{2 * p.size[0]:.6f} {2 * p.size[1]:.6f} {2 * p.size[2]:.6f}"/>' if p.kind == "box"
                else f'<cylinder radius="{p.size[0]:.6f}" length="{2 * p.size[1]:.6f}"/>')
        cols.append(f'    <collision><origin xyz="{p.xyz[0]:.6f} {p.xyz[1]:.6f} {p.xyz[2]:.6f}"/>'
                    f'<geometry>{geom}</geometry></collision>')
    return (f'<?xml version="1.0"?>\n<robot name="{name}">\n  <link name="base">\n'
            f'    <visual><geometry><mesh filename="{mesh}"/></geometry>'
            f'<material name="{kind}"><color rgba="{rgb} 1"/></material></visual>\n'
            + "\n".join(cols) + "\n"
            f'    <inertial><origin xyz="{c[0]:.6f} {c[1]:.6f} {c[2]:.6f}"/><mass value="{mass_kg}"/>'
            f'<inertia ixx="{ixx:.3e}" iyy="{iyy:.3e}" izz="{izz:.3e}" ixy="0" ixz="0" iyz="0"/></inertial>\n'
            f'  </link>\n</robot>\n')


def write_everyday(folder: str | Path, per_kind: int, seed: int = 0) -> dict[str, list[str]]:
    """``per_kind`` objects of every kind, as URDF + OBJ pairs in ``folder/train`` and ``folder/test`` (index % 5
    == 0: test, the library's split rule). Same seed, same files. Returns {split: names}."""
    if per_kind < 1:
        raise ValueError(f"per_kind must be >= 1 (got {per_kind})")
    root = Path(folder)
    out: dict[str, list[str]] = {"train": [], "test": []}
    for split in out:
        d = root / split
        d.mkdir(parents=True, exist_ok=True)
        for old in [*d.glob("*.urdf"), *d.glob("*.obj")]:
            old.unlink()
    for k, kind in enumerate(KINDS):
        rng = np.random.default_rng([seed, k])
        for i in range(per_kind):
            split = "test" if i % 5 == 0 else "train"
            name = f"{kind}_{i:02d}"
            parts = shape(kind, rng)
            (root / split / f"{name}.obj").write_text(obj_text(parts))
            (root / split / f"{name}.urdf").write_text(urdf_text(name, kind, parts, f"{name}.obj"))
            out[split].append(name)
    return out
