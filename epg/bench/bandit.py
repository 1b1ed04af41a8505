"""Bandit benchmark: `train_push` steps per second (EPG's C6 nets or the non-equivariant twins), with freshly built
nets of the default sizes, so that it runs without a trained pipeline (the work per step is the same; what a
trained PushNet chooses changes only which pushes the simulator runs). Prints the steps/s and where the time went.

Run: ``python -m epg.bench.bandit --steps 40`` (``--twin`` for the twins, ``--profile`` for the 25 costliest
functions). Every run prints where a step's time went: PushNet's update (forward and backward on the batch),
CriticNet's fine-tuning step, PushNet's maps for a greedy choice, and the push with its imagined grasp (simulation,
GraspNet, CriticNet).
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import pstats
import time

import numpy as np
import torch

from epg.models.factory import build_criticnet, build_graspnet
from epg.policy.grasp_module import EPGGraspModule
from epg.sim.config import SimSettings
from epg.sim.env import PushGraspSim
from epg.train.bandit import bandit_env, new_bandit
from epg.train.push_learner import CriticFineTuner, PushLearner
from epg.train.push_settings import PushSettings
from epg.train.push_train import train_push
from epg.train.settings import CriticTrainSettings


def main(argv: list[str] | None = None) -> None:
    from pipeline.params import load_params, model_settings, section

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--twin", action="store_true", help="the non-equivariant twins (model.equivariant=false)")
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args(argv)
    params = load_params(args.params)
    sim_s, ps = section(params, "sim", SimSettings), section(params, "push", PushSettings)
    ms = model_settings(params, sim_s.image_size)
    if args.twin:
        ms = dataclasses.replace(ms, equivariant=False)
    # epsilon decays over the benchmark as over a run: the share of greedy steps (PushNet's forward) is the run's
    ps = dataclasses.replace(ps, steps=args.steps,
                             epsilon_decay_steps=max(1, round(args.steps * ps.epsilon_decay_steps / ps.steps)))
    crop = section(params, "train_critic", CriticTrainSettings).crop_px
    torch.set_num_threads(ps.threads)
    graspnet, criticnet = build_graspnet(ms).eval(), build_criticnet(ms)
    with PushGraspSim(sim_s) as sim:
        grasp = EPGGraspModule(graspnet, criticnet, sim.space, crop)
        criticnet.train()
        pushnet, (env_rng, act_rng, learn_rng, critic_rng) = new_bandit(ps, ms)
        env, learner = bandit_env(sim, grasp, pushnet, ps, ms, env_rng, learn_rng)
        critic = CriticFineTuner(criticnet, sim.space, crop, ps.critic_lr, ps.critic_batch_size, ps.replay_size,
                                 critic_rng)
        prof = cProfile.Profile()
        t = time.perf_counter()
        prof.enable()
        history = train_push(env, learner, critic, ps, sim_s.push_distance_m, act_rng)
        prof.disable()
        dt = time.perf_counter() - t
    explored = np.mean([h["explored"] for h in history])
    print(f"{'twin' if args.twin else 'C6'} bandit: {len(history) / dt:.2f} steps/s over {len(history)} steps "
          f"({explored:.0%} exploration steps; GraspNet passes {grasp.graspnet_passes}; {torch.get_num_threads()} "
          f"threads)")
    stats = pstats.Stats(prof)
    print(step_breakdown(stats, len(history), dt))
    if args.profile:
        stats.sort_stats("cumulative").print_stats(25)


def _phases() -> dict[tuple[str, int, str], str]:
    """(file, first line, function) as cProfile keys them -> the phase of a bandit step."""
    from epg.policy.episodes import PushEpisodes
    from epg.policy.pushing import push_q_maps

    named = {PushLearner.update: "PushNet update (forward + backward on the batch)",
             CriticFineTuner.update: "CriticNet fine-tuning step",
             push_q_maps: "PushNet maps for a greedy choice",
             PushEpisodes.push: "push, settle and imagined grasp (sim, GraspNet, CriticNet)"}
    return {(f.__code__.co_filename, f.__code__.co_firstlineno, f.__code__.co_name): name for f, name in named.items()}


def step_breakdown(stats: pstats.Stats, steps: int, wall_s: float) -> str:
    """Seconds per step in each phase of ``train_push`` (cumulative times from the profile)."""
    phases = _phases()
    found = {phases[key]: ct for key, (_, _, _, ct, _) in stats.stats.items() if key in phases}
    steps = max(steps, 1)
    rest = wall_s - sum(found.values())
    rows = [f"  {name}: {t / steps:.3f} s/step ({t / wall_s:.0%})" for name, t in found.items()]
    rows.append(f"  the rest: {rest / steps:.3f} s/step ({rest / wall_s:.0%})")
    return "\n".join(["where a step's time went (under cProfile, which slows Python-heavy parts a little):", *rows])


if __name__ == "__main__":
    main()
