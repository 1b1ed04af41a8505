"""DVC stage `train_push_wang_grasp`: our PushNet trained by our bandit (step 2) against a baseline's grasp module
(Table I's "Wang (grasp) + ours (push)" row): Wang et al. 2022's grasp net proposes the grasp on the target, its
Q value is the score in the reward, the simulator tries the grasp. The baseline's grasp net is not fine-tuned (the
paper fine-tunes CriticNet, which this grasp module does not have)."""

from __future__ import annotations

from dataclasses import asdict, replace
from pathlib import Path

import torch

from epg.baselines.nets import BaselineNets
from epg.baselines.policy import QGraspModule
from epg.baselines.settings import BaselineSettings
from epg.models.checkpoint import save_checkpoint
from epg.sim.env import PushGraspSim
from epg.train.push_train import train_push
from pipeline.common import finish, stage_parser, tracked
from pipeline.params import load_params, section
from pipeline.train_push import bandit_env, bandit_sections, new_bandit, push_metrics, write_curve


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
    sim_s, ps, ms = bandit_sections(params)
    bs = section(params, "baselines", BaselineSettings)
    ps = replace(ps, steps=bs.mixed_push_steps)
    torch.set_num_threads(ps.threads)
    nets = BaselineNets.load(args.grasp)
    pushnet, (env_rng, act_rng, learn_rng, _) = new_bandit(ps, ms)  # on the CPU, as the baseline's nets
    reports = Path(args.reports)
    reports.mkdir(parents=True, exist_ok=True)
    settings = {"push": asdict(ps), "sim": asdict(sim_s), "model": asdict(ms), "grasp_module": args.grasp}
    tags = {"profile": str(params.get("profile", "default")), "method": "wang_grasp_epg_push"}
    with tracked("train_push_wang_grasp", settings, not args.no_mlflow, tags) as run, PushGraspSim(sim_s) as sim:
        env, learner = bandit_env(sim, QGraspModule(nets, sim.space), pushnet, ps, ms, env_rng, learn_rng)
        history = train_push(env, learner, _NoFineTuning(), ps, sim_s.push_distance_m, act_rng) if ps.max else []
        save_checkpoint(args.out, pushnet, ms)
        write_curve(history, reports)
        finish("train_push_wang_grasp", run, push_metrics(history, {"targets": 0}), reports, settings,
               artifacts=(args.out,))


if __name__ == "__main__":
    main()
