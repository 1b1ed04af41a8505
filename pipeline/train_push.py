"""DVC stage `train_push`: PushNet as a contextual bandit against the Grasp Imagination Module (GraspNet proposes,
CriticNet scores, the simulator tries), CriticNet fine-tuned on the way (paper Sec. III-C step 2, eq. 3); then the
push-gain check on held-out scenes of test objects: trained PushNet against random pushes and no push."""

from __future__ import annotations

import os
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch

from epg.devices import resolve_device
from epg.evaluation.push_gain_tasks import PUSHERS, CheckSetup, run_check
from epg.execution import ExecutorSettings, resolved_workers
from epg.models.checkpoint import critic_crop_px, load_checkpoint, save_checkpoint
from epg.policy.grasp_module import EPGGraspModule
from epg.report.draw import save_png
from epg.report.episodes import bandit_episode_pair
from epg.sim.config import SimSettings
from epg.sim.env import PushGraspSim
from epg.train.bandit import bandit_env, new_bandit, push_metrics, write_curve
from epg.train.push_learner import CriticFineTuner
from epg.train.push_settings import PushSettings
from epg.train.push_train import train_push
from pipeline.common import finish, stage_parser, tracked, write_json
from pipeline.params import load_params, model_settings, section

N_PICTURES = 6


def main(argv: list[str] | None = None) -> None:
    args = stage_parser(__doc__, graspnet="data/models/graspnet.pt", criticnet="data/models/criticnet.pt",
                        out="data/models/pushnet.pt", critic_out="data/models/criticnet_finetuned.pt",
                        reports="reports/train_push").parse_args(argv)
    params = load_params(args.params)
    sim_s = section(params, "sim", SimSettings)
    ps, ms = section(params, "push", PushSettings), model_settings(params, sim_s.image_size)
    ex = section(params, "executor", ExecutorSettings)  # read now: a bad value fails before the training, not after
    for path in (args.graspnet, args.criticnet):
        if not Path(path).exists():
            raise FileNotFoundError(f"{path}: no step-1 checkpoint; run `dvc repro train_grasp train_critic` first")
    crop = critic_crop_px(args.criticnet)  # the crop CriticNet was trained on
    torch.set_num_threads(ps.threads)
    device = resolve_device(ps.accelerator)
    graspnet, g_settings = load_checkpoint(args.graspnet)
    criticnet, c_settings = load_checkpoint(args.criticnet, train=True)
    for path, st in ((args.graspnet, g_settings), (args.criticnet, c_settings)):
        if st.image_size != sim_s.image_size:
            raise ValueError(f"{path} was trained on {st.image_size} px images, sim.image_size is {sim_s.image_size}")
    graspnet, criticnet = graspnet.to(device), criticnet.to(device)
    pushnet, (env_rng, act_rng, learn_rng, critic_rng) = new_bandit(ps, ms, device)
    reports = Path(args.reports)
    (reports / "episodes").mkdir(parents=True, exist_ok=True)
    settings = {"push": asdict(ps), "sim": asdict(sim_s), "model": asdict(ms), "critic_crop_px": crop}
    with tracked("train_push", settings, not args.no_mlflow, {"profile": str(params.get("profile", "default"))}) \
            as run, PushGraspSim(sim_s) as sim:
        grasp = EPGGraspModule(graspnet, criticnet, sim.space, crop)
        criticnet.train()  # stays in train mode (acts under no_grad): see epg/train/push_learner.py
        env, learner = bandit_env(sim, grasp, pushnet, ps, ms, env_rng, learn_rng)
        critic = CriticFineTuner(criticnet, sim.space, crop, ps.critic_lr, ps.critic_batch_size, ps.replay_size,
                                 critic_rng)
        pictures = []

        def on_episode(ep) -> None:
            if len(pictures) < N_PICTURES and ep.history:
                pictures.append(ep)

        def on_step(row: dict) -> None:
            if run is not None and row["step"] % 10 == 0:
                import mlflow

                mlflow.log_metrics({k: v for k, v in row.items() if np.isfinite(v)}, step=row["step"])

        if ps.max == 0:  # never push: nothing to learn; the nets are written as they are, for later stages
            print("[train_push] push.max = 0: never push; PushNet stays untrained and CriticNet as step 1 left it")
            history = []
        else:
            history = train_push(env, learner, critic, ps, sim_s.push_distance_m, act_rng, on_episode, on_step)
        save_checkpoint(args.out, pushnet, ms)
        save_checkpoint(args.critic_out, criticnet, c_settings, crop)
        write_curve(history, reports)
        for i, ep in enumerate(pictures):
            save_png(reports / "episodes" / f"train_{i + 1}.png",
                     bandit_episode_pair(sim.space, ep, sim_s.push_distance_m, f"training episode {i + 1}"))
        # the push-gain check: held-out scenes of test objects, the same targets for every pusher; scenes run as
        # tasks on the executor (each worker loads the checkpoints just written)
        setup = CheckSetup(sim_s, os.path.abspath(args.graspnet), os.path.abspath(args.critic_out),
                           os.path.abspath(args.out), crop, ps.masks, ps.max, ps.reach_m, tuple(ps.eval_objects),
                           pushers=PUSHERS if ps.max > 0 else ())
        gain, shots = run_check(setup, ps.eval_targets, ps.workers, ex) \
            if ps.eval_targets else ({"targets": 0, "episodes": []}, [])
        gain["executor"], gain["workers"] = ex.kind, resolved_workers(ps.workers, ex)  # how the check ran
        write_json(reports / "push_gain.json", gain)
        for name in {n for n, _ in shots}:
            for i, img in enumerate([im for n, im in shots if n == name], 1):
                save_png(reports / "episodes" / f"eval_{name}_{i}.png", img)
        metrics = push_metrics(history, gain)
        finish("train_push", run, metrics, reports, settings, artifacts=(args.out, args.critic_out))


if __name__ == "__main__":
    main()
