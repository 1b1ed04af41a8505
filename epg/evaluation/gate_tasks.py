"""The learning gate and threshold calibration (``epg.evaluation.gate``) as tasks on the local pool or Ray
(``epg.execution``): one training pile per task.

Each worker loads the grasp module from its checkpoints and builds its own simulator; pile ``i`` draws from its own
stream (``scene_rng(seed, i)``) and the driver keeps the first ``n_targets`` goals in pile order, so the trials are
those of ``run_gate`` in one process with the same seed, for every executor and number of workers.
"""

from __future__ import annotations

from dataclasses import dataclass

from epg.evaluation.gate import MAX_SCENES_PER_TARGET, MIN_MASK_PX, GateResult, gate_result, scene_rng, scene_trials
from epg.execution import ExecutorSettings, run_ordered


@dataclass(frozen=True)
class GateSetup:
    """What a worker needs to try the grasps of a pile (paths absolute: a Ray worker runs elsewhere)."""

    sim: object  # SimSettings
    loader: str  # "module:function" of (*checkpoints, space) -> grasp module
    checkpoints: tuple[str, ...]
    masks: str  # "sim" or "depth"
    min_objects: int
    max_objects: int
    seed: int
    score_with_module: bool = False  # record the module's ``score`` (EPG: CriticNet's), not the proposal's q
    min_mask_px: int = MIN_MASK_PX


def epg_grasp_module(graspnet: str, criticnet: str, space):
    """GraspNet proposes, CriticNet (eval mode, as the evaluation scores) scores: EPG's calibration."""
    from epg.models.checkpoint import critic_crop_px, load_checkpoint
    from epg.policy.grasp_module import EPGGraspModule

    g, _ = load_checkpoint(graspnet)
    c, _ = load_checkpoint(criticnet)
    return EPGGraspModule(g, c, space, critic_crop_px(criticnet))


_W: dict = {}


def _init(setup: GateSetup) -> None:
    import torch

    from epg.methods.spec import resolve
    from epg.sim.env import PushGraspSim
    from epg.sim.masks import mask_source

    torch.set_num_threads(1)  # one thread per worker, also in-process: results must not depend on the workers
    sim = PushGraspSim(setup.sim)
    grasp = resolve(setup.loader)(*setup.checkpoints, sim.space)
    _W.update(setup=setup, sim=sim, grasp=grasp, masks=mask_source(setup.masks))


def _close() -> None:
    _W.pop("sim").close()


def _scene(scene: int) -> list[tuple[float, bool, bool]]:
    s, grasp = _W["setup"], _W["grasp"]
    return scene_trials(_W["sim"], grasp, _W["masks"], scene_rng(s.seed, scene), s.min_objects, s.max_objects,
                        grasp.score if s.score_with_module else None, s.min_mask_px)


def run_gate_tasks(setup: GateSetup, n_targets: int, workers: int = 1, executor: ExecutorSettings | None = None,
                   desc: str = "gate") -> GateResult:
    """The gate's trials on the first ``n_targets`` goals, piles run as tasks (``workers`` 0: every core)."""
    per_scene = run_ordered(_scene, range(MAX_SCENES_PER_TARGET * n_targets), workers, _init, (setup,), executor,
                            teardown=_close)
    try:
        return gate_result(per_scene, n_targets, desc)
    finally:
        per_scene.close()  # stop the workers' remaining piles
