"""DVC stage `train_push_wang_grasp`: our PushNet trained by our bandit (step 2) against a baseline's grasp module
(Table I's "Wang (grasp) + ours (push)" row): Wang et al. 2022's grasp net proposes the grasp on the target, its
Q value is the score in the reward, the simulator tries the grasp. The baseline's grasp net is not fine-tuned (the
paper fine-tunes CriticNet, which this grasp module does not have). Then train_push's push-gain check against the
same grasp module: this PushNet against random pushes and no push, on held-out scenes of test objects."""

from __future__ import annotations

import os
from dataclasses import asdict, replace
from pathlib import Path

import torch

from epg.baselines.factory import q_grasp_module
from epg.baselines.nets import BaselineNets
from epg.baselines.policy import QGraspModule
from epg.baselines.settings import BaselineSettings
from epg.evaluation.push_gain_tasks import PUSHERS, CheckSetup, run_check
from epg.execution import ExecutorSettings, resolved_workers
from epg.models.checkpoint import save_checkpoint
from epg.report.draw import save_png
from epg.sim.config import SimSettings
from epg.sim.env import PushGraspSim
from epg.train.bandit import bandit_env, new_bandit, push_metrics, write_curve
from epg.train.push_settings import PushSettings
from epg.train.push_train import train_push
from pipeline.common import finish, stage_parser, tracked, write_json
from pipeline.params import load_params, model_settings, section


class _NoFineTuning:
    """Stands in for CriticFineTuner: a baseline's grasp scorer stays as its training left it."""

    def add(self, *item) -> None:
        pass

    def update(self) -> None:
        return None


def main(argv: list[str] | None = None) -> None:
    args = stage_parser(__doc__, grasp="data/models/baselines/wang2022.pt",
                        out="data/models/baselines/pushnet_wang_grasp.pt",
                        reports="reports/baselines/pushnet_wang_grasp").parse_args(argv)
    params = load_params(args.params)
    sim_s = section(params, "sim", SimSettings)
    ps, ms = section(params, "push", PushSettings), model_settings(params, sim_s.image_size)
    bs = section(params, "baselines", BaselineSettings)
    ex = section(params, "executor", ExecutorSettings)  # read now: a bad value fails before the training, not after
    ps = replace(ps, steps=bs.mixed_push_steps)
    torch.set_num_threads(ps.threads)
    loader = f"{q_grasp_module.__module__}:{q_grasp_module.__name__}"  # how the check's workers load it
    nets = BaselineNets.load(args.grasp)
    pushnet, (env_rng, act_rng, learn_rng, _) = new_bandit(ps, ms)  # on the CPU, as the baseline's nets
    reports = Path(args.reports)
    (reports / "episodes").mkdir(parents=True, exist_ok=True)
    settings = {"push": asdict(ps), "sim": asdict(sim_s), "model": asdict(ms), "grasp_module": args.grasp}
    tags = {"profile": str(params.get("profile", "default")), "method": "wang_grasp_epg_push"}
    with tracked("train_push_wang_grasp", settings, not args.no_mlflow, tags) as run, PushGraspSim(sim_s) as sim:
        env, learner = bandit_env(sim, QGraspModule(nets, sim.space), pushnet, ps, ms, env_rng, learn_rng)
        history = train_push(env, learner, _NoFineTuning(), ps, sim_s.push_distance_m, act_rng) if ps.max else []
        save_checkpoint(args.out, pushnet, ms)
        write_curve(history, reports)
        # the push-gain check, as train_push's (same scenes; the targets are those whose first grasp, imagined
        # with Wang's grasp module, fails)
        setup = CheckSetup(sim_s, "", "", os.path.abspath(args.out), 0, ps.masks, ps.max, ps.reach_m,
                           tuple(ps.eval_objects), pushers=PUSHERS if ps.max > 0 else (),
                           grasp_from=(loader, os.path.abspath(args.grasp)))
        gain, shots = run_check(setup, ps.eval_targets, ps.workers, ex) \
            if ps.eval_targets else ({"targets": 0, "episodes": []}, [])
        gain["executor"], gain["workers"] = ex.kind, resolved_workers(ps.workers, ex)
        write_json(reports / "push_gain.json", gain)
        for name in {n for n, _ in shots}:
            for i, img in enumerate([im for n, im in shots if n == name], 1):
                save_png(reports / "episodes" / f"eval_{name}_{i}.png", img)
        finish("train_push_wang_grasp", run, push_metrics(history, gain), reports, settings, artifacts=(args.out,))


if __name__ == "__main__":
    main()
