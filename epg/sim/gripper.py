"""A floating parallel-jaw gripper: a palm with two prismatic fingers, moved by a fixed constraint.

The paper used a real arm; only the gripper matters for top-down grasps and pushes, so it floats (the README's
list of differences says so).
"""

from __future__ import annotations

import numpy as np
import pybullet as p

from epg.gripper_geometry import GripperGeometry

PARK_POSITION = (1.5, 0.0, 0.5)  # outside the camera's view and away from every object
FINGER_SPEED_M_S = 0.5  # each finger: an open gripper closes in ~0.085 s


class FloatingGripper:
    def __init__(self, client: int, geometry: GripperGeometry, finger_friction: float, grip_force_n: float):
        self.client, self.g, self.force = client, geometry, grip_force_n
        g = geometry
        palm_half = [g.span_m / 2, g.finger_width_m / 2, g.palm_height_m / 2]
        finger_half = [g.finger_thickness_m / 2, g.finger_width_m / 2, g.finger_length_m / 2]
        kw = dict(physicsClientId=client)
        palm_col = p.createCollisionShape(p.GEOM_BOX, halfExtents=palm_half, **kw)
        palm_vis = p.createVisualShape(p.GEOM_BOX, halfExtents=palm_half, rgbaColor=[0.3, 0.3, 0.3, 1], **kw)
        fcol = p.createCollisionShape(p.GEOM_BOX, halfExtents=finger_half, **kw)
        fvis = p.createVisualShape(p.GEOM_BOX, halfExtents=finger_half, rgbaColor=[0.1, 0.8, 0.1, 1], **kw)
        x0 = g.opening_m / 2 + g.finger_thickness_m / 2
        z0 = -(g.palm_height_m / 2 + g.finger_length_m / 2)
        # Joint q = 0 is fully open; q = opening/2 closes each finger onto the centre line.
        self.body = p.createMultiBody(
            baseMass=0.5, baseCollisionShapeIndex=palm_col, baseVisualShapeIndex=palm_vis,
            basePosition=PARK_POSITION,
            linkMasses=[0.05, 0.05], linkCollisionShapeIndices=[fcol, fcol], linkVisualShapeIndices=[fvis, fvis],
            linkPositions=[[x0, 0, z0], [-x0, 0, z0]], linkOrientations=[[0, 0, 0, 1]] * 2,
            linkInertialFramePositions=[[0, 0, 0]] * 2, linkInertialFrameOrientations=[[0, 0, 0, 1]] * 2,
            linkParentIndices=[0, 0], linkJointTypes=[p.JOINT_PRISMATIC] * 2,
            linkJointAxis=[[-1, 0, 0], [1, 0, 0]], **kw)
        for j in (0, 1):
            p.changeDynamics(self.body, j, lateralFriction=finger_friction, jointLowerLimit=0.0,
                             jointUpperLimit=g.opening_m / 2, **kw)
        p.changeDynamics(self.body, -1, lateralFriction=finger_friction, **kw)
        self.constraint = p.createConstraint(self.body, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0], [0, 0, 0],
                                             PARK_POSITION, **kw)
        self.park()

    # The gripper's reference point is the middle of the fingertips; the base (palm centre) sits above it.
    def _base_z(self, tip_z: float) -> float:
        return tip_z + self.g.finger_length_m + self.g.palm_height_m / 2

    def teleport(self, x: float, y: float, tip_z: float, yaw: float, opening: float = 0.0) -> None:
        """Place the gripper instantly (no physics) with fingers at joint position ``opening`` (0 = open)."""
        pos, orn = [x, y, self._base_z(tip_z)], p.getQuaternionFromEuler([0, 0, yaw])
        p.resetBasePositionAndOrientation(self.body, pos, orn, physicsClientId=self.client)
        p.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)
        for j in (0, 1):
            p.resetJointState(self.body, j, opening, 0.0, physicsClientId=self.client)
        self.hold(pos, orn)
        self.set_fingers(opening)

    def hold(self, pos, orn) -> None:
        p.changeConstraint(self.constraint, pos, orn, maxForce=500.0, physicsClientId=self.client)

    def move_tip(self, x: float, y: float, tip_z: float, yaw: float) -> None:
        """Set the constraint target; the move happens while the world is stepped."""
        self.hold([x, y, self._base_z(tip_z)], p.getQuaternionFromEuler([0, 0, yaw]))

    def set_fingers(self, q: float) -> None:
        for j in (0, 1):
            p.setJointMotorControl2(self.body, j, p.POSITION_CONTROL, targetPosition=q, force=self.force,
                                    maxVelocity=FINGER_SPEED_M_S, physicsClientId=self.client)

    def close(self) -> None:
        self.set_fingers(self.g.opening_m / 2)

    def finger_positions(self) -> np.ndarray:
        return np.array([s[0] for s in p.getJointStates(self.body, [0, 1], physicsClientId=self.client)])

    def finger_speeds(self) -> np.ndarray:
        return np.array([s[1] for s in p.getJointStates(self.body, [0, 1], physicsClientId=self.client)])

    def touching(self, body: int) -> tuple[bool, bool]:
        """Whether each finger touches the body."""
        return tuple(bool(p.getContactPoints(self.body, body, j, -1, physicsClientId=self.client)) for j in (0, 1))

    def penetrates(self, bodies) -> bool:
        """Whether the gripper, where it stands now, overlaps any of the bodies (exact collision query, no step)."""
        for b in bodies:
            if p.getClosestPoints(self.body, b, 0.0, physicsClientId=self.client):
                return True
        return False

    def park(self) -> None:
        self.teleport(PARK_POSITION[0], PARK_POSITION[1], PARK_POSITION[2], 0.0, 0.0)
