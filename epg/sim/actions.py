"""Grasps and pushes of the floating gripper (mixed into PushGraspSim).

Speed: a grasp is decided without physics whenever the height map already settles it (nothing between the jaws, a
finger or the palm landing on something on the way down, a pose off the image); the approach is not simulated (the
column above the fingers is known to be free, so the gripper is placed at the grasp height directly), and a grasp
whose fingers close on nothing ends before the lift.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as p

from epg.action_space import TABLE_HEIGHT_M
from epg.sim.camera import Observation
from epg.sim.footprint import labels_under, sample_max

CLEARANCE_M = 0.002  # how far above the tallest point under a finger its tip must stay on the way down
CLOSE_MAX_STEPS = 40
LIFT_STEPS = 30  # 0.10 m in 0.125 s
HOLD_STEPS = 6  # 25 ms; 10 gave the same label on 99.8 % of 800 trials, at 20 % more time


@dataclass
class GraspResult:
    success: bool  # the target (or, with no target, any object) was lifted and is still held by both fingers
    lifted: int  # label of the object held after the lift, 0 if none
    reason: str  # "lifted", "wrong_object", "empty", "collision", "outside", "missed", "slipped"
    physics_steps: int = 0


@dataclass
class PushResult:
    moved_m: dict  # label -> horizontal displacement of the object's centre, metres
    blocked: bool  # the fingertips could not get down to push height at the start: nothing was pushed
    left_workspace: list  # labels of objects whose centre is now outside the workspace
    physics_steps: int = 0


class SimActions:
    def grasp_precheck(self, x: float, y: float, theta: float, obs: Observation) -> tuple[str | None, float]:
        """(reason the grasp must fail, or None; fingertip height) from the height map alone."""
        fp, hm = self.footprints, obs.height_m
        top = sample_max(hm, self.space, fp.gap, x, y, theta)
        if np.isinf(top):
            return "outside", 0.0
        if top < TABLE_HEIGHT_M:
            return "empty", 0.0
        tip_z = max(top - self.s.grasp_depth_m, self.s.min_tip_height_m)
        finger_top = sample_max(hm, self.space, fp.fingers, x, y, theta, outside=0.0)
        if finger_top > tip_z - CLEARANCE_M:
            return "collision", tip_z
        palm_top = sample_max(hm, self.space, fp.palm, x, y, theta, outside=0.0)
        if palm_top > tip_z + self.s.gripper.finger_length_m - CLEARANCE_M:
            return "collision", tip_z
        return None, tip_z

    def grasp(self, x: float, y: float, theta: float, target: int | None = None, obs: Observation | None = None,
              execute: bool = True) -> GraspResult:
        """Top-down grasp at (x, y) metres with the jaws' closing axis at theta radians.

        ``execute=True`` is a real grasp: a lifted object is taken out of the scene (and saved states become
        unrestorable), the gripper leaves and the scene settles. ``execute=False`` is a trial: the scene is left as
        the lift left it, for the caller to restore (the Grasp Imagination Module and data collection do this).
        """
        obs = obs if obs is not None else self.observe()
        reason, tip_z = self.grasp_precheck(x, y, theta, obs)
        if reason is not None:
            return GraspResult(False, 0, reason)
        g = self.gripper
        g.teleport(x, y, tip_z, theta, 0.0)
        near = labels_under(obs.label, self.space, self.footprints.palm, x, y, theta)
        if g.penetrates([self.objects[k].body for k in near if k in self.objects]):
            g.park()  # the height map missed an overhang or a convex hull bulge: the approach collides
            return GraspResult(False, 0, "collision")
        steps = self._close_fingers()
        if (g.finger_positions() > self.s.gripper.opening_m / 2 - 0.0015).all():
            result = GraspResult(False, 0, "missed", steps)
        else:
            z0 = {k: p.getBasePositionAndOrientation(o.body, physicsClientId=self.client)[0][2]
                  for k, o in self.objects.items()}
            for i in range(1, LIFT_STEPS + 1):
                g.move_tip(x, y, tip_z + self.s.lift_height_m * i / LIFT_STEPS, theta)
                self.step()
            self.step(HOLD_STEPS)
            steps += LIFT_STEPS + HOLD_STEPS
            lifted, best_rise = 0, self.s.lift_height_m / 2
            for k, o in self.objects.items():
                rise = p.getBasePositionAndOrientation(o.body, physicsClientId=self.client)[0][2] - z0[k]
                if rise > best_rise and all(g.touching(o.body)):
                    lifted, best_rise = k, rise
            if lifted == 0:
                result = GraspResult(False, 0, "slipped", steps)
            elif target is not None and lifted != target:
                result = GraspResult(False, lifted, "wrong_object", steps)
            else:
                result = GraspResult(True, lifted, "lifted", steps)
        if execute:
            if result.lifted:
                self.remove_object(result.lifted)
            self.gripper.park()
            result.physics_steps += self.settle(max_steps=240)
        return result

    def _close_fingers(self) -> int:
        g = self.gripper
        g.close()
        last = g.finger_positions()
        for steps in range(1, CLOSE_MAX_STEPS + 1):
            self.step()
            now = g.finger_positions()
            if steps >= 4 and (np.abs(now - last) < 5e-5).all():  # both fingers stopped (on the object or closed)
                return steps
            last = now
        return CLOSE_MAX_STEPS

    def push(self, x: float, y: float, theta: float, obs: Observation | None = None) -> PushResult:
        """Push with the closed gripper from (x, y) along direction theta for push_distance_m at push_height_m."""
        obs = obs if obs is not None else self.observe()
        before = {k: np.array(pos[:2]) for k, (pos, _) in self.object_poses().items()}
        yaw = theta + np.pi / 2  # closing axis across the motion: the closed fingers' wider face pushes
        start_top = sample_max(obs.height_m, self.space, self.footprints.closed, x, y, yaw, outside=0.0)
        g, h = self.gripper, self.s.push_height_m
        g.teleport(x, y, h, yaw, self.s.gripper.opening_m / 2)
        near = labels_under(obs.label, self.space, self.footprints.palm, x, y, yaw)
        if start_top > h + 0.005 or g.penetrates([self.objects[k].body for k in near if k in self.objects]):
            g.park()
            return PushResult({k: 0.0 for k in before}, True, self.outside_workspace())
        n = int(np.ceil(self.s.push_distance_m / (self.s.push_speed_m_s * self.s.timestep_s)))
        c, s = np.cos(theta), np.sin(theta)
        for i in range(1, n + 1):
            d = self.s.push_distance_m * i / n
            g.move_tip(x + c * d, y + s * d, h, yaw)
            self.step()
        end = (x + c * self.s.push_distance_m, y + s * self.s.push_distance_m)
        g.move_tip(end[0], end[1], h + 0.08, yaw)
        self.step(15)
        g.park()
        steps = n + 15 + self.settle(max_steps=240, window_s=self.s.push_rest_check_s)
        after = self.object_poses()
        moved = {k: float(np.linalg.norm(np.array(after[k][0][:2]) - before[k])) for k in before if k in after}
        return PushResult(moved, False, self.outside_workspace(), steps)
