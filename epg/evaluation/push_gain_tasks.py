"""train_push's push-gain check as tasks on the local pool or Ray (epg/execution.py): one held-out scene per task.

Each worker loads the trained nets from their checkpoints and builds its own simulator and bandit environment;
a scene's targets depend only on (seed, scene, object), and the driver keeps the first ``n_targets`` of them in
scene order. So the summary is the same for every executor and number of workers, and the same as
``compare_pushers`` in one process on nets loaded from the same checkpoints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from epg.evaluation.push_gain import (
    PUSH_GAIN_SCENES_SEED,
    first_targets,
    pushnet_pusher,
    random_pusher,
    scene_targets,
    summarize_targets,
)
from epg.execution import ExecutorSettings, run_ordered

PUSHERS = ("random", "pushnet")


@dataclass(frozen=True)
class CheckSetup:
    """What a worker needs to run a scene of the check (paths are absolute: a Ray worker runs elsewhere)."""

    sim: object  # SimSettings
    graspnet: str  # "" with ``grasp_from``
    criticnet: str  # the fine-tuned CriticNet ("" with ``grasp_from``)
    pushnet: str
    critic_crop_px: int
    masks: str  # "sim" or "depth"
    max_pushes: int
    reach_m: float
    object_counts: tuple[int, ...]
    n_pictures: int = 3
    seed: int = PUSH_GAIN_SCENES_SEED
    pushers: tuple[str, ...] = ("random", "pushnet")  # () with push.max = 0: only the no-push reference
    grasp_from: tuple[str, str] = ()  # another grasp module: ("module:function" of (checkpoint, space) -> module,
    # its checkpoint), e.g. a baseline's for the "Wang (grasp) + EPG (push)" row; (): GraspNet and CriticNet


_W: dict = {}


def _init(setup: CheckSetup) -> None:
    import torch

    from epg.models.checkpoint import load_checkpoint
    from epg.policy.episodes import PushEpisodes
    from epg.policy.grasp_module import EPGGraspModule
    from epg.policy.imagination import GraspImagination
    from epg.sim.env import PushGraspSim
    from epg.sim.masks import mask_source

    torch.set_num_threads(1)  # one thread per worker, also in-process: results must not depend on the workers
    if not setup.grasp_from:
        graspnet, _ = load_checkpoint(setup.graspnet)
        criticnet, _ = load_checkpoint(setup.criticnet)
    pushnet, _ = load_checkpoint(setup.pushnet, train=True)  # PushNet acts in train mode, as in the bandit
    sim = PushGraspSim(setup.sim)
    masks = mask_source(setup.masks)
    if setup.grasp_from:
        from epg.methods.spec import resolve

        loader, path = setup.grasp_from
        grasp = resolve(loader)(path, sim.space)
    else:
        grasp = EPGGraspModule(graspnet, criticnet, sim.space, setup.critic_crop_px)
        criticnet.train()  # as in train_push: the fine-tuned CriticNet stays in train mode (it acts under no_grad)
    # scenes come with their own seeds: the generator only stands in for PushEpisodes' random scenes
    env = PushEpisodes(sim, GraspImagination(sim, grasp), masks, setup.max_pushes, 1, 1, "test",
                       np.random.default_rng(0))
    d = setup.sim.push_distance_m
    make = {"random": random_pusher, "pushnet": pushnet_pusher}
    pushers = {name: make[name](sim.space, d, setup.reach_m) for name in setup.pushers}
    _W.update(setup=setup, sim=sim, env=env, pushnet=pushnet, pushers=pushers)


def _close() -> None:
    _W.pop("sim").close()


def _scene(scene: int) -> list[dict]:
    from epg.report.episodes import bandit_episode_pair

    s = _W["setup"]

    def picture(ep, title):
        return bandit_episode_pair(_W["sim"].space, ep, s.sim.push_distance_m, title)

    n = s.object_counts[scene % len(s.object_counts)]
    return scene_targets(_W["env"], _W["pushnet"], _W["pushers"], scene, n, s.seed, picture, s.n_pictures)


def run_check(setup: CheckSetup, n_targets: int, workers: int = 1, executor: ExecutorSettings | None = None,
              max_scenes: int = 200) -> tuple[dict, list]:
    """``compare_pushers``' (summary, pictures) of the first ``n_targets`` targets, scenes run as tasks."""
    per_scene = run_ordered(_scene, range(max_scenes), workers, _init, (setup,), executor, teardown=_close)
    try:
        targets = first_targets(per_scene, n_targets)
    finally:
        per_scene.close()  # stop the workers' remaining scenes
    return summarize_targets(targets, list(setup.pushers), setup.n_pictures)
