"""train_push's push-gain check as tasks: the same summary in one process, on the pool and on Ray, and the same as
the sequential check on the same nets, also when the last scene's targets are cut off."""

import numpy as np
import pytest

from epg.evaluation.push_gain import compare_pushers, pushnet_pusher, random_pusher
from epg.evaluation.push_gain_tasks import CheckSetup, run_check
from epg.execution import ExecutorSettings
from epg.sim.config import SimSettings

SIM = SimSettings(image_size=32)  # the tiny nets of conftest.py


def _setup(paths, **kw):
    return CheckSetup(SIM, paths["graspnet"], paths["criticnet"], paths["pushnet"], 16, "sim", 2, 0.12, (4, 5), **kw)


def _same(a, b):
    (sa, pa), (sb, pb) = a, b
    return sa == sb and [n for n, _ in pa] == [n for n, _ in pb] and \
        all(np.array_equal(x, y) for (_, x), (_, y) in zip(pa, pb, strict=True))


def _sequential(paths, n_targets):
    from epg.models.checkpoint import load_checkpoint
    from epg.policy.episodes import PushEpisodes
    from epg.policy.grasp_module import EPGGraspModule
    from epg.policy.imagination import GraspImagination
    from epg.report.episodes import bandit_episode_pair
    from epg.sim.env import PushGraspSim
    from epg.sim.masks import SimMasks

    # as pipeline/train_push.py left the nets before this change: PushNet and CriticNet in train mode
    graspnet, criticnet = load_checkpoint(paths["graspnet"])[0], load_checkpoint(paths["criticnet"])[0]
    pushnet = load_checkpoint(paths["pushnet"], train=True)[0]
    with PushGraspSim(SIM) as sim:
        grasp = EPGGraspModule(graspnet, criticnet, sim.space, 16)
        criticnet.train()
        env = PushEpisodes(sim, GraspImagination(sim, grasp), SimMasks(), 2, 1, 1, "test", np.random.default_rng(0))
        d = SIM.push_distance_m
        pushers = {"random": random_pusher(sim.space, d, 0.12), "pushnet": pushnet_pusher(sim.space, d, 0.12)}
        return compare_pushers(env, pushnet, pushers, n_targets, (4, 5), n_pictures=3,
                               picture=lambda ep, title: bandit_episode_pair(sim.space, ep, d, title))


def test_the_check_is_the_same_on_every_executor_and_as_the_sequential_one(tiny_checkpoints, local_ray):
    # scenes of 4 and 5 objects: the last scene's targets are cut off (tests/conftest.py runs every test on one
    # torch thread, as the check's workers)
    n = 6
    setup = _setup(tiny_checkpoints)
    one = run_check(setup, n, workers=1)
    assert one[0]["targets"] == n and one[0]["pushnet"]["pushes"] > 0
    assert _same(one, _sequential(tiny_checkpoints, n))
    assert _same(one, run_check(setup, n, workers=2))
    assert _same(one, run_check(setup, n, workers=2, executor=ExecutorSettings(kind="ray")))


@pytest.mark.parametrize("grasp", ["epg", "baseline"])
def test_without_pushes_only_the_reference_is_counted(tiny_checkpoints, tmp_path, grasp):
    """The reference "none" has 0 successes because of which targets are taken: exactly the visible objects whose
    first imagined grasp fails, checked here on fresh drops of the scene with the Grasp Imagination Module alone,
    over EPG's GraspNet and CriticNet or (``grasp_from``, the "Wang (grasp) + EPG (push)" row) a baseline's grasp
    module."""
    from epg.models.checkpoint import load_checkpoint
    from epg.policy.grasp_module import EPGGraspModule
    from epg.policy.imagination import GraspImagination
    from epg.sim.env import PushGraspSim

    if grasp == "baseline":
        import torch

        from epg.baselines.factory import q_grasp_module
        from epg.baselines.nets import BaselineNets
        from epg.baselines.network import QNetSettings

        torch.manual_seed(0)
        path = str(BaselineNets("wang2022", False, QNetSettings(stem_width=4, growth=4, layers_per_block=(1,),
                                                                  head_width=4)).save(tmp_path / "wang.pt"))
        setup = CheckSetup(SIM, "", "", tiny_checkpoints["pushnet"], 0, "sim", 2, 0.12, (4, 5), pushers=(),
                           grasp_from=("epg.baselines.factory:q_grasp_module", path))
    else:
        setup = _setup(tiny_checkpoints, pushers=())
    summary, pictures = run_check(setup, 2, workers=1)
    assert summary["targets"] == len(summary["episodes"]) == 2 and pictures == []
    assert "pushnet" not in summary and "random" not in summary and summary["none"]["pushes"] == 0
    taken = {(e["scene"], e["object"]): e["before"] for e in summary["episodes"]}
    last = max(taken)
    with PushGraspSim(SIM) as sim:
        if grasp == "baseline":
            module = q_grasp_module(path, sim.space)
        else:
            graspnet, criticnet = (load_checkpoint(tiny_checkpoints[name])[0] for name in ("graspnet", "criticnet"))
            module = EPGGraspModule(graspnet, criticnet, sim.space, 16)
            criticnet.train()  # as the check's workers
        for scene in range(last[0] + 1):
            n = (4, 5)[scene % 2]
            sim.reset_scene(n, seed=setup.seed + scene, split="test")
            for obj in sorted(sim.objects):
                if (scene, obj) > last:
                    break
                sim.reset_scene(n, seed=setup.seed + scene, split="test")  # each target on a fresh drop
                obs = sim.observe()
                visible = (obs.label == obj).any()
                g = GraspImagination(sim, module).imagine(obj, obs) if visible else None
                assert ((scene, obj) in taken) == (visible and not g.success), (scene, obj)
                if (scene, obj) in taken:
                    assert g.score == pytest.approx(taken[scene, obj], abs=1e-6)
    assert summary["none"]["successes"] == 0


def test_bad_push_workers_are_named():
    from epg.train.push_settings import PushSettings

    with pytest.raises(ValueError, match="push.workers"):
        PushSettings(workers=-1).validate()


def test_a_budget_of_the_five_push_check_is_the_check_with_that_push_limit(tiny_checkpoints):
    """The report's push-budget table reads "freed within k pushes" off the check's episodes as what the check with
    ``push.max = k`` gives: each pusher's first k pushes do not depend on the limit (episodes stop at the first
    success, random pushes are drawn per target, the simulation is deterministic)."""
    from epg.models.checkpoint import load_checkpoint
    from epg.policy.episodes import PushEpisodes
    from epg.policy.grasp_module import EPGGraspModule
    from epg.policy.imagination import GraspImagination
    from epg.report.push_budget import budget_counts
    from epg.sim.env import PushGraspSim
    from epg.sim.masks import SimMasks

    graspnet, criticnet = load_checkpoint(tiny_checkpoints["graspnet"])[0], load_checkpoint(tiny_checkpoints[
        "criticnet"])[0]
    pushnet = load_checkpoint(tiny_checkpoints["pushnet"], train=True)[0]
    runs = {}
    with PushGraspSim(SIM) as sim:
        grasp = EPGGraspModule(graspnet, criticnet, sim.space, 16)
        criticnet.train()
        d = SIM.push_distance_m
        pushers = {"random": random_pusher(sim.space, d, 0.12), "pushnet": pushnet_pusher(sim.space, d, 0.12)}
        for limit in (1, 3):
            env = PushEpisodes(sim, GraspImagination(sim, grasp), SimMasks(), limit, 1, 1, "test",
                               np.random.default_rng(0))
            runs[limit] = compare_pushers(env, pushnet, pushers, 6, (4, 5))[0]
    full = runs[3]
    assert [(e["scene"], e["object"]) for e in runs[1]["episodes"]] == [(e["scene"], e["object"])
                                                                        for e in full["episodes"]]
    assert sum(len(e["random"]["pushes"]) for e in full["episodes"]) > full["targets"]  # some took more than one
    for arm in ("pushnet", "random"):
        assert [e[arm]["success"] for e in runs[1]["episodes"]] == [
            e[arm]["success"] and len(e[arm]["pushes"]) <= 1 for e in full["episodes"]]
        assert [e[arm]["pushes"][:1] for e in runs[1]["episodes"]] == [e[arm]["pushes"][:1] for e in full["episodes"]]
    one = budget_counts(full, 1)
    assert (one["pushnet"], one["random"]) == (runs[1]["pushnet"]["successes"], runs[1]["random"]["successes"])
