"""PushGraspSim: clutter scenes, top-down observations, grasps, pushes and exact save/restore in PyBullet."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as p
import pybullet_data

from epg.sim.actions import SimActions
from epg.sim.camera import Observation, TopDownCamera
from epg.sim.config import SimSettings
from epg.sim.footprint import Footprints
from epg.sim.gripper import FloatingGripper
from epg.sim.objects import ObjectSpec, objects_of, spawn

WALL_HEIGHT_M = 0.3
REST_TRIES = 8  # speed phase + rest check, repeated while the check sees motion
PRIMITIVE_FAMILIES = ("box", "cylinder", "prism")
MAX_REDRAWS = 12  # new drops of a pile that will not come to rest (about 1 drop in 4 keeps creeping, measured)
# the end of a rest check: drift (m/s, over its last REST_END_S) and turning speed (rad/s) that still count as rest
REST_END_LIN_M_S, REST_END_ANG_RAD_S, REST_END_S = 0.0004, 0.05, 0.25


@dataclass(frozen=True)
class StateHandle:
    """A saved scene; ``epoch`` tells whether bodies were removed (or the scene reset) since it was saved."""

    state_id: int
    epoch: int


@dataclass
class SceneObject:
    label: int  # id in the label image, 1..N, fixed for the object's life in the scene
    body: int
    spec: ObjectSpec


@dataclass(frozen=True)
class Placement:
    """An object to place at (x, y) with yaw, resting on the table (used by the constrained-space layouts)."""

    spec: ObjectSpec
    x: float
    y: float
    yaw: float
    color: tuple[float, float, float, float] | None = None


class PushGraspSim(SimActions):
    """One PyBullet client in DIRECT mode holding one scene at a time; grasps and pushes come from SimActions."""

    def __init__(self, settings: SimSettings | None = None):
        self.s = (settings or SimSettings()).validate()
        self.space = self.s.action_space
        self.client = p.connect(p.DIRECT)
        self.footprints = Footprints.build(self.s.gripper, self.space.pixel_size_m)
        self.objects: dict[int, SceneObject] = {}
        self._states: list[int] = []
        self.last_settle_ok = True  # whether the last settle() ended with its rest check passed
        self.redraws = 0  # how often the last reset_scene dropped its pile again
        self._epoch = 0  # bumped whenever bodies are removed: states saved before cannot be restored
        self._reset_world()

    # ------------------------------------------------------------------------------------------------- world set-up
    def _reset_world(self) -> None:
        c = self.client
        p.resetSimulation(physicsClientId=c)
        self._states.clear()
        self._epoch += 1
        self.objects = {}
        p.setGravity(0, 0, -9.81, physicsClientId=c)
        # deterministicOverlappingPairs makes restoreState exact on stacked objects (NOTES).
        p.setPhysicsEngineParameter(fixedTimeStep=self.s.timestep_s, numSolverIterations=self.s.solver_iterations,
                                    deterministicOverlappingPairs=1, physicsClientId=c)
        p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=c)
        self.plane = p.loadURDF("plane.urdf", physicsClientId=c)
        p.changeDynamics(self.plane, -1, lateralFriction=self.s.object_friction, physicsClientId=c)
        p.changeVisualShape(self.plane, -1, textureUniqueId=-1, rgbaColor=[0.55, 0.55, 0.55, 1], physicsClientId=c)
        self.gripper = FloatingGripper(c, self.s.gripper, self.s.finger_friction, self.s.grip_force_n)
        self.camera = TopDownCamera(c, self.space, self.s.render_rgb)

    def _add(self, spec: ObjectSpec, pos, orn, color=None) -> SceneObject:
        body = spawn(self.client, spec, pos, orn, color)
        p.changeDynamics(body, -1, lateralFriction=self.s.object_friction, rollingFriction=self.s.rolling_friction,
                         spinningFriction=self.s.rolling_friction, physicsClientId=self.client)
        obj = SceneObject(label=len(self.objects) + 1, body=body, spec=spec)
        self.objects[obj.label] = obj
        return obj

    def _walls(self) -> list[int]:
        half, t = self.space.workspace_m / 2, 0.02
        walls = []
        for dx, dy, hx, hy in ((1, 0, t, half + t), (-1, 0, t, half + t), (0, 1, half + t, t), (0, -1, half + t, t)):
            col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[hx, hy, WALL_HEIGHT_M / 2],
                                         physicsClientId=self.client)
            cx, cy = self.space.center_xy
            pos = [cx + dx * (half + t), cy + dy * (half + t), WALL_HEIGHT_M / 2]
            walls.append(p.createMultiBody(0, col, -1, pos, physicsClientId=self.client))
        return walls

    def reset_scene(self, n_objects: int, seed: int, split: str = "train") -> None:
        """A dense pile of ``n_objects`` objects of the given split ("train", "test" or a folder of the user's
        objects, see ``objects_of``), dropped and settled; same seed, same scene.

        A pile that is still creeping after the rest checks of ``settle`` is dropped again from a seed derived
        from ``seed`` (deterministic; up to ``MAX_REDRAWS`` times: about 1 drop in 4 of a dense 25-object pile
        is dropped again, measured), so that every scene handed out is at rest; ``self.redraws`` counts how
        often that happened for this scene.
        """
        if not 1 <= n_objects <= 40:
            raise ValueError(f"n_objects must be in [1, 40], got {n_objects}")
        for attempt in range(MAX_REDRAWS + 1):
            self._drop_pile(n_objects, np.random.default_rng(seed if attempt == 0 else [seed, attempt]), split)
            if self.last_settle_ok:
                self.redraws = attempt
                return
        raise RuntimeError(f"reset_scene(n_objects={n_objects}, seed={seed}): no pile came to rest in "
                           f"{MAX_REDRAWS + 1} drops (sim.rest_tol_m={self.s.rest_tol_m})")

    def _drop_pile(self, n_objects: int, rng: np.random.Generator, split: str) -> None:
        self._reset_world()
        pool = objects_of(split)  # "train", "test", or a folder of the user's objects
        prims = [s for s in pool if s.family in PRIMITIVE_FAMILIES]
        urdfs = [s for s in pool if s.family not in PRIMITIVE_FAMILIES]  # shipped meshes, or the user's
        walls = self._walls()  # temporary: keep the pile inside the workspace while it settles
        r = min(0.13, 0.03 + 0.005 * n_objects)  # drop region half-size: denser piles for more objects
        for k in range(n_objects):
            draw_primitive = rng.random() < self.s.primitive_fraction  # drawn for every object: same stream
            if (draw_primitive and prims) or not urdfs:
                spec = prims[rng.integers(len(prims))]
                yaw = rng.uniform(0, 2 * np.pi)
                roll = np.pi / 2 if spec.family == "cylinder" and rng.random() < 0.5 else 0.0
                orn = p.getQuaternionFromEuler([roll, 0, yaw])
                color = [*rng.uniform(0.1, 0.9, 3), 1.0]
            else:
                spec = urdfs[rng.integers(len(urdfs))]
                q = rng.normal(size=4)
                orn, color = (q / np.linalg.norm(q)).tolist(), None
            pos = [self.space.center_xy[0] + rng.uniform(-r, r), self.space.center_xy[1] + rng.uniform(-r, r),
                   0.05 + 0.04 * k]
            self._add(spec, pos, orn, color)
        self.settle(max_steps=1500, rest_tries=1)  # inside the walls: the speed test is enough here
        for w in walls:
            p.removeBody(w, physicsClientId=self.client)
        self.settle(max_steps=240, wake_all=True)

    def load_layout(self, placements: list[Placement]) -> None:
        """A hand-made scene (constrained-space cases): objects placed resting on the table, then settled."""
        self._reset_world()
        for pl in placements:
            z = pl.spec.dims_m[2] + 1e-4 if pl.spec.family == "box" else 0.05
            self._add(pl.spec, [pl.x, pl.y, z], p.getQuaternionFromEuler([0, 0, pl.yaw]), pl.color)
        self.settle(max_steps=240, wake_all=True)

    # -------------------------------------------------------------------------------------------------- physics core
    def step(self, n: int = 1) -> None:
        for _ in range(n):
            p.stepSimulation(physicsClientId=self.client)

    def settle(self, max_steps: int = 480, lin_tol: float = 0.01, ang_tol: float = 0.2, chunk: int = 12,
               wake_all: bool = False, rest_tries: int | None = None, window_s: float | None = None) -> int:
        """Step until the scene is at rest, then put every object to sleep; returns the steps taken.

        At rest means: every speed is under ``lin_tol`` (m/s) / ``ang_tol`` (rad/s), and then a check window of
        ``window_s`` (default ``sim.rest_check_s``) in which no object moves more than ``sim.rest_tol_m`` and at
        whose end no object still drifts (``_still_at_end``: a creep or a topple that starts within the window;
        without it, scenes moved up to 6 mm when woken, measured). The speed test alone is not enough: an object
        balanced on an edge can be slow for a moment and then topple, and forcing it to sleep would freeze it
        mid-fall (measured before this check: 14 of 40 test scenes had an object move more than
        2 mm, up to 3.3 cm, when woken and stepped 1 s). ``wake_all`` wakes every object for the check (a new
        pile); otherwise only the objects Bullet keeps awake, those a push or grasp touched and whatever rests on
        them (Bullet wakes whole contact islands), are simulated, which keeps pushes cheap. ``max_steps`` bounds
        the speed phase of each try; a scene that fails ``REST_TRIES`` checks is left as it is (and said so by
        ``self.last_settle_ok``).
        """
        steps = 0
        self.last_settle_ok = False
        if window_s is None:
            window_s = self.s.rest_check_s
        if window_s <= 0:
            raise ValueError(f"settle: the rest check's window_s must be positive (got {window_s})")
        check_steps = max(1, int(round(window_s / self.s.timestep_s)))
        for _ in range(rest_tries or REST_TRIES):
            phase = 0
            while phase < max_steps:
                self.step(chunk)
                phase += chunk
                if self._speeds_below(lin_tol, ang_tol):
                    break
            steps += phase
            if wake_all:
                self.wake_objects()
            before = self._positions()
            trail = [(0, before)]  # (steps into the window, positions) after each chunk of it
            moved = 0.0
            for done in range(0, check_steps, chunk):
                self.step(min(chunk, check_steps - done))
                trail.append((done + min(chunk, check_steps - done), self._positions()))
                moved = max(moved, _max_displacement(trail[-1][1], before))
                if moved > self.s.rest_tol_m:
                    break
            steps += trail[-1][0]
            if moved <= self.s.rest_tol_m and self._still_at_end(trail):
                self.last_settle_ok = True
                break
        self.sleep_objects()
        return steps

    def _speeds_below(self, lin_tol: float, ang_tol: float) -> bool:
        return all(np.linalg.norm(v) < lin_tol and np.linalg.norm(w) < ang_tol
                   for v, w in (p.getBaseVelocity(o.body, physicsClientId=self.client) for o in self.objects.values()))

    def _positions(self) -> np.ndarray:
        return np.array([p.getBasePositionAndOrientation(o.body, physicsClientId=self.client)[0]
                         for o in self.objects.values()]).reshape(-1, 3)

    def _still_at_end(self, trail: list[tuple[int, np.ndarray]]) -> bool:
        """Whether the window ended at rest: no object drifting (its displacement over the window's last
        ``REST_END_S``, not its instantaneous speed, which jitters at rest) faster than ``REST_END_LIN_M_S``, and no
        object turning faster than ``REST_END_ANG_RAD_S``. A slow start of a topple or a roll can stay under the
        window's tolerance; it is still moving at the end of it (measured: every scene that moved more than 1 mm
        when woken after passing the window alone drifted at 0.5-1.4 mm/s at its end).

        ``trail``: (steps into the window, positions) from its start to its end. The drift is measured from the
        last entry at least ``REST_END_S`` before the end (the window's start if it is shorter), over the steps
        actually taken between the two, so a last chunk shorter than the others is timed as it is."""
        end_steps, end_pos = trail[-1]
        since = end_steps - int(round(REST_END_S / self.s.timestep_s))
        start_steps, start_pos = next((e for e in reversed(trail[:-1]) if e[0] <= since), trail[0])
        if end_steps == start_steps:
            return False  # a window without a step in it shows nothing about rest
        drift_m_s = _max_displacement(end_pos, start_pos) / ((end_steps - start_steps) * self.s.timestep_s)
        return drift_m_s <= REST_END_LIN_M_S and self._speeds_below(np.inf, REST_END_ANG_RAD_S)

    def wake_objects(self) -> None:
        for o in self.objects.values():
            p.changeDynamics(o.body, -1, activationState=p.ACTIVATION_STATE_WAKE_UP, physicsClientId=self.client)

    def sleep_objects(self) -> None:
        """Deactivate resting objects: Bullet then skips them until something touches them. This is what makes a
        grasp trial cost ~0.2 ms per step instead of ~1 ms in a 15-object pile; contacts wake objects as usual."""
        for o in self.objects.values():
            p.changeDynamics(o.body, -1, activationState=p.ACTIVATION_STATE_SLEEP, physicsClientId=self.client)

    def save_state(self) -> StateHandle:
        sid = p.saveState(physicsClientId=self.client)
        self._states.append(sid)
        return StateHandle(sid, self._epoch)

    def restore_state(self, handle: StateHandle) -> None:
        sid = handle.state_id
        if handle.epoch != self._epoch or sid not in self._states:
            raise RuntimeError("restore_state: this state was saved before objects were removed or the scene was "
                               "reset; PyBullet cannot restore it")
        p.restoreState(stateId=sid, physicsClientId=self.client)
        self.gripper.park()
        # constraint targets, motor settings and activation are not part of a saved state (saved from rest)
        self.sleep_objects()

    def release_state(self, handle: StateHandle) -> None:
        sid = handle.state_id
        if handle.epoch == self._epoch and sid in self._states:
            p.removeState(sid, physicsClientId=self.client)
            self._states.remove(sid)

    # -------------------------------------------------------------------------------------------------- observation
    def observe(self) -> Observation:
        return self.camera.capture({o.body: o.label for o in self.objects.values()})

    def object_poses(self) -> dict[int, tuple[tuple[float, float, float], tuple[float, float, float, float]]]:
        return {k: p.getBasePositionAndOrientation(o.body, physicsClientId=self.client)
                for k, o in self.objects.items()}

    def outside_workspace(self, margin_m: float = 0.0) -> list[int]:
        """Labels of objects whose centre left the workspace square (or fell below the table)."""
        half = self.space.workspace_m / 2 + margin_m
        cx, cy = self.space.center_xy
        return [k for k, (pos, _) in self.object_poses().items()
                if abs(pos[0] - cx) > half or abs(pos[1] - cy) > half or pos[2] < -0.05]

    def remove_object(self, label: int) -> None:
        obj = self.objects.pop(label)
        p.removeBody(obj.body, physicsClientId=self.client)
        for sid in self._states:
            p.removeState(sid, physicsClientId=self.client)
        self._states.clear()
        self._epoch += 1

    def close(self) -> None:
        if self.client is not None and p.isConnected(self.client):
            p.disconnect(self.client)
        self.client = None

    def __enter__(self) -> PushGraspSim:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _max_displacement(now: np.ndarray, before: np.ndarray) -> float:
    """Largest distance (m) between two position arrays ``(n_objects, 3)`` of the same objects."""
    return float(np.linalg.norm(now - before, axis=1).max()) if len(now) else 0.0
