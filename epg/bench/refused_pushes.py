"""How many of the pushes a trained policy chooses the simulator refuses (``PushResult.blocked``: the gripper does
not fit at the start, so nothing moves and the push is wasted).

    python -m epg.bench.refused_pushes                       # EPG's nets (data/models), 2 rounds at 15 and 25 objects
    python -m epg.bench.refused_pushes --folder data/models/twins --rounds 4 --objects 10 20

Runs the goal task's rounds (``epg.evaluation.tasks.goal_round``, the run's params.yaml, exact masks, ``push.max``
pushes) in this process and counts the pushes, the refused ones, and for each refused one the highest point of
the height map under the closed fingers and under the palm at its start. Prints the counts; writes nothing.
Measured on 2026-12-18, before the push candidates checked that the gripper fits (``StartCheck``): 8 of 25
pushes refused at 15 objects, 18 of 73 at 25 (17 of them with objects 60-70 mm high under the palm); after: 0 of
65.
"""

from __future__ import annotations

import argparse
import collections

import numpy as np


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--folder", default="data/models", help="graspnet.pt, criticnet_finetuned.pt, pushnet.pt")
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--rounds", type=int, default=2, help="rounds per object count")
    ap.add_argument("--objects", type=int, nargs="+", default=[15, 25])
    args = ap.parse_args(argv)

    import torch

    from epg.evaluation.settings import EvalSettings
    from epg.evaluation.tasks import Config, Context, Unit, goal_round
    from epg.models.checkpoint import critic_crop_px, load_for_inference
    from epg.sim.config import SimSettings
    from epg.sim.env import PushGraspSim
    from epg.sim.footprint import sample_max
    from epg.train.push_settings import PushSettings
    from pipeline.params import load_params, section

    torch.set_num_threads(1)
    params = load_params(args.params)
    sim = PushGraspSim(section(params, "sim", SimSettings))
    ps = section(params, "push", PushSettings)
    critic = f"{args.folder}/criticnet_finetuned.pt"
    nets = {"graspnet": load_for_inference(f"{args.folder}/graspnet.pt"), "criticnet": load_for_inference(critic),
            "pushnet": load_for_inference(f"{args.folder}/pushnet.pt"), "critic_crop_px": critic_crop_px(critic)}
    ctx = Context(sim, nets, section(params, "evaluate", EvalSettings))
    counts, refused = collections.Counter(), []
    push = sim.push

    def counted(x, y, theta, obs=None):
        o = obs if obs is not None else sim.observe()
        r = push(x, y, theta, obs=obs)
        counts["pushes"] += 1
        if r.blocked:
            yaw = theta + np.pi / 2
            refused.append(tuple(round(1000 * sample_max(o.height_m, sim.space, fp, x, y, yaw, 0.0))
                                 for fp in (sim.footprints.closed, sim.footprints.palm)))
        return r

    sim.push = counted
    from epg.methods import find
    from pipeline.evaluate import row_threshold

    # the evaluation's rule: the threshold train_push calibrated into the CriticNet checkpoint (push.tau without one)
    config = Config("epg", "sim", ps.max, row_threshold(params, find("epg"), {"criticnet": critic}), ps.reach_m, "epg")
    try:
        for n in args.objects:
            counts.clear()
            refused.clear()
            for rnd in range(args.rounds):
                goal_round(ctx, Unit("goal", config, n, 0, rnd))
            print(f"{n} objects, {args.rounds} rounds: {len(refused)} of {counts['pushes']} pushes refused"
                  + (f"; under the closed fingers / the palm (mm): {refused}" if refused else ""))
    finally:
        sim.close()


if __name__ == "__main__":
    main()
