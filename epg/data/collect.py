"""Step-1 data: random clutter scenes, random grasps sampled around every object mask, labelled in simulation.

Paper (Sec. IV-A): scenes of 2-15 objects, 600 random grasps per mask, 3.6M labels. Here the grasp distribution
is: centre = a pixel drawn uniformly from the target's mask, moved by Gaussian noise of ``center_jitter_m``;
angle uniform over [0, pi). The paper does not state its distribution; sampling on the mask keeps positives common.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from epg.data.store import GRASP_REASONS, MAX_OBJECTS, Batch
from epg.execution import ExecutorSettings, run_ordered
from epg.sim.config import SimSettings
from epg.sim.objects import catalog

REASON_CODE = {r: i for i, r in enumerate(GRASP_REASONS)}


@dataclass(frozen=True)
class CollectSettings:
    n_scenes: int = 120
    """Number of random clutter scenes (the unit of work and of resumption)."""
    min_objects: int = 2
    max_objects: int = 15
    """Object count drawn uniformly in [min_objects, max_objects] per scene (paper: 2-15)."""
    grasps_per_mask: int = 40
    """Random grasps tried on every visible object mask per observation (paper: 600)."""
    center_jitter_m: float = 0.004
    """Std of the Gaussian noise added to a grasp centre drawn on the mask."""
    observations_per_scene: int = 2
    """1 = one observation per scene; more: after each, a successful grasp is executed, its object taken out and
    the scene observed again (the paper's O_t per step)."""
    split: str = "train"
    """Object split the scenes are made of (the test split never appears in training data)."""
    workers: int = 0  # 0 = all cores; the store does not depend on it
    """Worker processes; 0 = all cores. The result does not depend on it."""
    commit_every: int = 4
    """Scenes per append+commit: a killed run loses at most this many scenes' work."""
    rgb: bool = False
    """Store RGB images too (the networks use only depth and masks)."""
    seed: int = 0
    min_mask_px: int = 10
    """Masks smaller than this (hidden objects) get no grasps."""

    def validate(self) -> CollectSettings:
        if self.n_scenes < 1:
            raise ValueError(f"n_scenes must be >= 1 (got {self.n_scenes})")
        if not 1 <= self.min_objects <= self.max_objects <= MAX_OBJECTS:
            raise ValueError(f"need 1 <= min_objects <= max_objects <= {MAX_OBJECTS} "
                             f"(got {self.min_objects}, {self.max_objects})")
        if self.grasps_per_mask < 1 or self.observations_per_scene < 1 or self.commit_every < 1:
            raise ValueError("grasps_per_mask, observations_per_scene and commit_every must be >= 1")
        if self.split not in ("train", "test"):
            raise ValueError(f"split must be 'train' or 'test' (got {self.split!r})")
        if self.workers < 0:
            raise ValueError(f"workers must be >= 0 (got {self.workers})")
        return self

    @property
    def n_workers(self) -> int:
        return self.workers or os.cpu_count() or 1


def scene_seed(seed: int, scene_id: int) -> int:
    """Independent seed stream per scene, derived from the stage seed: results do not depend on the workers."""
    return int(np.random.SeedSequence([seed, scene_id]).generate_state(1)[0])


def sample_grasps(label: np.ndarray, k: int, n: int, space, jitter_m: float, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) grasp poses (x, y, theta) around mask k of the label image."""
    rows, cols = np.nonzero(label == k)
    pick = rng.integers(len(rows), size=n)
    x, y = space.pixel_to_xy(rows[pick], cols[pick])
    x = x + rng.normal(0, jitter_m, n)
    y = y + rng.normal(0, jitter_m, n)
    return np.stack([x, y, rng.uniform(0, np.pi, n)], axis=1)


def collect_scene(sim, cs: CollectSettings, scene_id: int) -> dict:
    """All observations and labelled grasps of one scene, as arrays ready for the store."""
    seed = scene_seed(cs.seed, scene_id)
    rng = np.random.default_rng(seed)
    n_objects = int(rng.integers(cs.min_objects, cs.max_objects + 1))
    sim.reset_scene(n_objects, seed=seed, split=cs.split)
    space, names = sim.space, {s.name: i for i, s in enumerate(catalog())}
    obs_rows, grasp_rows = [], []
    for step in range(cs.observations_per_scene):
        obs = sim.observe()
        state = sim.save_state()
        objects = np.full(MAX_OBJECTS, -1, np.int16)
        for k, o in sim.objects.items():
            objects[k - 1] = names.get(o.spec.name, -1)
        obs_rows.append(dict(height=obs.height_m, label=obs.label, rgb=obs.rgb, objects=objects, scene=scene_id,
                             step=step, seed=seed, n_objects=len(sim.objects)))
        successes = []
        for k in sorted(sim.objects):
            if (obs.label == k).sum() < cs.min_mask_px:
                continue
            for x, y, th in sample_grasps(obs.label, k, cs.grasps_per_mask, space, cs.center_jitter_m, rng):
                r = sim.grasp(float(x), float(y), float(th), target=k, obs=obs, execute=False)
                if r.physics_steps:
                    sim.restore_state(state)
                ki, ri, ci = space.grasp_pose_to_index(x, y, th)
                grasp_rows.append((step, k, x, y, th % np.pi, ki, ri, ci, r.success, r.lifted, REASON_CODE[r.reason]))
                if r.success:
                    successes.append((x, y, th, k))
        sim.release_state(state)
        if step + 1 < cs.observations_per_scene:
            if not successes:
                break
            x, y, th, k = successes[rng.integers(len(successes))]
            sim.grasp(float(x), float(y), float(th), target=k, obs=obs, execute=True)
            if not sim.objects:
                break
    g = np.array(grasp_rows, dtype=np.float64).reshape(-1, 11)
    return dict(
        obs={name: np.stack([np.asarray(o[name]) for o in obs_rows]) for name in obs_rows[0] if
             not (name == "rgb" and obs_rows[0]["rgb"] is None)},
        grasp={"obs": g[:, 0].astype(np.int64), "target": g[:, 1], "pose": g[:, 2:5], "index": g[:, 5:8],
               "label": g[:, 8], "lifted": g[:, 9], "reason": g[:, 10]},
    )


# ------------------------------------------------------------------------------------------------ parallel running
_WORKER: dict = {}


def _init_worker(sim_settings: SimSettings, cs: CollectSettings) -> None:
    import torch  # noqa: F401  (keep each worker to one thread if torch got imported by the parent)

    from epg.sim.env import PushGraspSim

    torch.set_num_threads(1)
    _WORKER["sim"] = PushGraspSim(sim_settings)
    _WORKER["cs"] = cs


def _close_worker() -> None:
    _WORKER.pop("sim").close()


def _run_scene(scene_id: int) -> tuple[int, dict]:
    return scene_id, collect_scene(_WORKER["sim"], _WORKER["cs"], scene_id)


def iter_scenes(sim_settings: SimSettings, cs: CollectSettings, start: int,
                executor: ExecutorSettings | None = None) -> Iterator[tuple[int, dict]]:
    """Yield (scene_id, arrays) for scenes start..n_scenes-1, in order, from cs.n_workers workers (the local pool
    or Ray: ``executor``); each scene draws from its own seed stream, so the arrays do not depend on either."""
    yield from run_ordered(_run_scene, range(start, cs.n_scenes), cs.workers, _init_worker, (sim_settings, cs),
                           executor, teardown=_close_worker)


def to_batch(results: list[dict], rgb: bool) -> Batch:
    obs_keys = ["height", "label", "objects", "scene", "step", "seed", "n_objects"] + (["rgb"] if rgb else [])
    obs = {k: np.concatenate([r["obs"][k] for r in results]) for k in obs_keys}
    offsets = np.cumsum([0] + [len(r["obs"]["scene"]) for r in results[:-1]])
    grasp = {k: np.concatenate([r["grasp"][k] for r in results]) for k in results[0]["grasp"]}
    grasp["obs"] = np.concatenate([r["grasp"]["obs"] + off for r, off in zip(results, offsets, strict=False)])
    return Batch(scenes=len(results), obs=obs, grasp=grasp)
