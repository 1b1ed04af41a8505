"""DVC stage `train_push_wang_grasp`: our PushNet trained by our bandit (step 2) against a baseline's grasp module
(Table I's "Wang (grasp) + ours (push)" row): Wang et al. 2022's grasp net proposes the grasp on the target, its
Q value is the score in the reward, the simulator tries the grasp. The baseline's grasp net is not fine-tuned (the
paper fine-tunes CriticNet, which this grasp module does not have). Then train_push's push-gain check against the
same grasp module: this PushNet against random pushes and no push, on held-out scenes of test objects."""

from __future__ import annotations

import os
from dataclasses import asdict, replace

import torch

from epg.baselines.factory import q_grasp_module
from epg.baselines.nets import BaselineNets
from epg.baselines.policy import QGraspModule
from epg.baselines.settings import BaselineSettings
from epg.evaluation.push_gain_tasks import PUSHERS, CheckSetup
from epg.models.checkpoint import save_checkpoint
from epg.sim.env import PushGraspSim
from epg.train.bandit import bandit_env, new_bandit, push_metrics, write_curve
from epg.train.push_train import train_push
from pipeline.bandit import bandit_settings, episodes_folder, mlflow_steps, push_gain_check
from pipeline.common import finish, stage_parser, tracked
from pipeline.params import load_params, section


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
    sim_s, ps, ms, ex = bandit_settings(params)
    bs = section(params, "baselines", BaselineSettings)
    ps = replace(ps, steps=bs.mixed_push_steps)
    torch.set_num_threads(ps.threads)
    loader = f"{q_grasp_module.__module__}:{q_grasp_module.__name__}"  # how the check's workers load it
    nets = BaselineNets.load(args.grasp)
    pushnet, (env_rng, act_rng, learn_rng, _) = new_bandit(ps, ms)  # on the CPU, as the baseline's nets
    reports = episodes_folder(args.reports)
    settings = {"push": asdict(ps), "sim": asdict(sim_s), "model": asdict(ms), "grasp_module": args.grasp}
    tags = {"profile": str(params.get("profile", "default")), "method": "wang_grasp_epg_push"}
    with tracked("train_push_wang_grasp", settings, not args.no_mlflow, tags) as run, PushGraspSim(sim_s) as sim:
        env, learner = bandit_env(sim, QGraspModule(nets, sim.space), pushnet, ps, ms, env_rng, learn_rng)
        history = train_push(env, learner, _NoFineTuning(), ps, sim_s.push_distance_m, act_rng,
                             on_step=mlflow_steps(run)) if ps.max else []
        save_checkpoint(args.out, pushnet, ms)
        write_curve(history, reports)
        # the push-gain check, as train_push's (same scenes; the targets are those whose first grasp, imagined
        # with Wang's grasp module, fails)
        setup = CheckSetup(sim_s, "", "", os.path.abspath(args.out), 0, ps.masks, ps.max, ps.reach_m,
                           tuple(ps.eval_objects), pushers=PUSHERS if ps.max > 0 else (),
                           grasp_from=(loader, os.path.abspath(args.grasp)))
        gain = push_gain_check(setup, ps, ex, reports)
        finish("train_push_wang_grasp", run, push_metrics(history, gain), reports, settings, artifacts=(args.out,))


if __name__ == "__main__":
    main()
