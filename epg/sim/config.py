"""Settings of the simulated workspace, camera, gripper motions and physics."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

from epg.action_space import ActionSpace
from epg.gripper_geometry import GripperGeometry


@dataclass(frozen=True)
class SimSettings:
    image_size: int = 128  # 3.125 mm per pixel over the 0.4 m workspace
    """Height map side in pixels (the paper's workspace at 3.125 mm/pixel for 128)."""
    workspace_m: float = 0.4
    """Side of the square workspace on the table, metres (paper: 40 cm)."""
    push_distance_m: float = 0.10
    """Length of a push (paper: 10 cm)."""
    solver_iterations: int = 20
    """PyBullet's default is 50; 20 halves the time of a grasp trial with no visible change in outcomes."""
    primitive_fraction: float = 0.35
    """Share of primitive shapes (boxes, cylinders, triangular prisms) among a scene's objects; the rest are
    pybullet_data's random_urdfs, scaled to fit the gripper."""
    render_rgb: bool = True
    """Also render an RGB image with every observation (GraspNet/CriticNet/PushNet only use depth and masks)."""
    push_height_m: float = 0.012
    """Height of the fingertips above the table during a push."""
    push_speed_m_s: float = 0.25
    grasp_depth_m: float = 0.025
    """How far below the highest point between the jaws the fingertips go (but at least min_tip_height_m above
    the table)."""
    min_tip_height_m: float = 0.004
    lift_height_m: float = 0.10
    """How high the gripper lifts after closing; an object is lifted if it rose by at least half of this and is
    still touched by both fingers."""
    grip_force_n: float = 40.0
    timestep_s: float = 1.0 / 240.0  # 1/240 s
    object_friction: float = 0.8
    finger_friction: float = 1.2
    rolling_friction: float = 0.0005
    """Without rolling friction, cylinders and blobs roll out of the workspace."""
    rest_check_s: float = 1.0
    """The rest check's window after a reset, a layout or an executed grasp: a scene is called settled only if no
    object moves more than ``rest_tol_m`` over this long and none still drifts at its end (over the window's last
    0.25 s, at most 0.4 mm/s: ``epg.sim.env.REST_END_*``)."""
    push_rest_check_s: float = 0.25
    """The rest check's window after a push (resets, layouts and executed grasps use ``rest_check_s``). Measured
    with ``python -m epg.bench.rest_check`` (61 pushes on 15-object test scenes): 0.25 s gives 1.5x the pushes per
    second of 1 s, and the pushed scenes stay within the tests' 2 mm when woken (worst 1.6 mm; 2.0 mm at 1 s). At 0.25 s
    or less the end test spans the whole window, so it is the stricter test at the window's end: at most 0.1 mm from
    the window's start (0.4 mm/s); ``rest_tol_m`` still bounds every chunk in between."""
    rest_tol_m: float = 0.0005
    """A quarter of the 2 mm the tests allow over a further second with every object awake: a slow creep or the
    start of a topple moves a few tenths of a millimetre in the first second (measured). It bounds the whole window;
    the drift at the window's end is judged separately (see ``rest_check_s``)."""
    gripper: GripperGeometry = field(default_factory=GripperGeometry)

    def validate(self) -> SimSettings:
        problems = []
        if self.image_size < 16 or self.image_size % 2:
            problems.append(f"sim.image_size must be an even number >= 16 (got {self.image_size})")
        for name in ("workspace_m", "push_distance_m", "push_height_m", "lift_height_m", "grip_force_n", "timestep_s",
                     "rest_check_s", "push_rest_check_s", "rest_tol_m"):
            if getattr(self, name) <= 0:
                problems.append(f"sim.{name} must be positive (got {getattr(self, name)})")
        if not 0.0 <= self.primitive_fraction <= 1.0:
            problems.append(f"sim.primitive_fraction must be in [0, 1] (got {self.primitive_fraction})")
        if self.solver_iterations < 1:
            problems.append(f"sim.solver_iterations must be >= 1 (got {self.solver_iterations})")
        if problems:
            raise ValueError("; ".join(problems))
        return self

    @property
    def action_space(self) -> ActionSpace:
        return ActionSpace(image_size=self.image_size, workspace_m=self.workspace_m)

    @classmethod
    def field_names(cls) -> list[str]:
        return [f.name for f in fields(cls)]
