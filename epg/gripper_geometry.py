"""Geometry of the floating parallel-jaw gripper, shared by the simulator and the grasp-drawing used by CriticNet.

The grasp frame: origin at the grasp centre, local x along the jaws' closing axis (the grasp angle), local y along
the fingers' width, z up. Each finger is a box ``finger_thickness_m`` (along x) by ``finger_width_m`` (along y) by
``finger_length_m`` (along z), whose inner face starts at ``+-opening_m / 2`` when the gripper is open.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GripperGeometry:
    # The paper used a real robot's parallel-jaw gripper; these sizes give a ~8.5 cm opening, as the issue asks
    # ("about 8-10 cm"), comparable to a Robotiq 2F-85.
    opening_m: float = 0.085
    finger_thickness_m: float = 0.012
    finger_width_m: float = 0.02
    finger_length_m: float = 0.05
    palm_height_m: float = 0.02

    @property
    def span_m(self) -> float:
        """Outer extent of the open gripper along the closing axis."""
        return self.opening_m + 2 * self.finger_thickness_m

    def finger_centres(self, x: float, y: float, theta: float, opening_m: float | None = None) -> np.ndarray:
        """World (x, y) centres of the two fingers, shape (2, 2), for a grasp at (x, y, theta)."""
        half = 0.5 * (self.opening_m if opening_m is None else opening_m) + 0.5 * self.finger_thickness_m
        d = np.array([np.cos(theta), np.sin(theta)])
        return np.array([[x, y]]) + np.array([[half], [-half]]) * d


DEFAULT_GRIPPER = GripperGeometry()
