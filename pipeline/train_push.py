"""DVC stage `train_push`: PushNet as a contextual bandit against the Grasp Imagination Module (GraspNet proposes,
CriticNet scores, the simulator tries), CriticNet fine-tuned on the way (paper Sec. III-C step 2, eq. 3); then the
push-gain check on held-out scenes of test objects: trained PushNet against random pushes and no push."""

from __future__ import annotations

import csv
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch

from epg.devices import resolve_device
from epg.evaluation.push_gain import compare_pushers, pushnet_pusher, random_pusher
from epg.models.checkpoint import load_checkpoint, save_checkpoint
from epg.models.factory import build_pushnet
from epg.policy.grasp_module import EPGGraspModule
from epg.policy.imagination import GraspImagination
from epg.report.draw import save_png
from epg.report.episodes import episode_picture
from epg.report.push_curves import plot_push_curves
from epg.sim.config import SimSettings
from epg.sim.env import PushGraspSim
from epg.sim.masks import DepthEdgeMasks, SimMasks
from epg.train.bandit import PushEpisodes
from epg.train.fit import seed_everything
from epg.train.push_learner import CriticFineTuner, PushLearner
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
    ps = section(params, "push", PushSettings)
    ms = model_settings(params, sim_s.image_size)
    crop = int((params.get("train_critic") or {}).get("crop_px", 48))
    if ps.max == 0:
        raise ValueError(f"{args.params}: push.max = 0 means never push; train_push has nothing to learn (the "
                         f"evaluation runs without PushNet at push.max = 0)")
    for path in (args.graspnet, args.criticnet):
        if not Path(path).exists():
            raise FileNotFoundError(f"{path}: no step-1 checkpoint; run `dvc repro train_grasp train_critic` first")
    torch.set_num_threads(ps.threads)
    device = resolve_device(ps.accelerator)
    graspnet, g_settings = load_checkpoint(args.graspnet)
    criticnet, _ = load_checkpoint(args.criticnet, train=True)
    if g_settings.image_size != sim_s.image_size:
        raise ValueError(f"{args.graspnet} was trained on {g_settings.image_size} px images, sim.image_size is "
                         f"{sim_s.image_size}")
    graspnet, criticnet = graspnet.to(device), criticnet.to(device)
    seed_everything(ps.seed)  # before PushNet is built: its initial weights are seeded
    pushnet = build_pushnet(ms).to(device)
    rng = np.random.default_rng(ps.seed)
    reports = Path(args.reports)
    (reports / "episodes").mkdir(parents=True, exist_ok=True)
    settings = {"push": asdict(ps), "sim": asdict(sim_s), "model": asdict(ms), "critic_crop_px": crop}
    masks = SimMasks() if ps.masks == "sim" else DepthEdgeMasks()
    with tracked("train_push", settings, not args.no_mlflow, {"profile": str(params.get("profile", "default"))}) \
            as run, PushGraspSim(sim_s) as sim:
        grasp = EPGGraspModule(graspnet, criticnet, sim.space, crop)
        criticnet.train()  # stays in train mode (acts under no_grad): see epg/train/push_learner.py
        env = PushEpisodes(sim, GraspImagination(sim, grasp), masks, ps.max, ps.min_objects, ps.max_objects,
                           "train", rng)
        learner = PushLearner(pushnet, sim.space, ps.lr, ps.huber_delta, ps.batch_size, ps.replay_size,
                              augment=not ms.equivariant, rng=rng)
        critic = CriticFineTuner(criticnet, sim.space, crop, ps.critic_lr, ps.critic_batch_size, ps.replay_size, rng)
        pictures = []

        def on_episode(ep) -> None:
            if len(pictures) < N_PICTURES and ep.history:
                pictures.append(ep)

        def on_step(row: dict) -> None:
            if run is not None and row["step"] % 10 == 0:
                import mlflow

                mlflow.log_metrics({k: v for k, v in row.items() if np.isfinite(v)}, step=row["step"])

        history = train_push(env, learner, critic, ps, sim_s.push_distance_m, rng, on_episode, on_step)
        save_checkpoint(args.out, pushnet, ms)
        save_checkpoint(args.critic_out, criticnet, ms)
        _write_curve(history, reports)
        for i, ep in enumerate(pictures):
            _, _, after = ep.history[-1]
            height, labels, target = ep.start
            img = episode_picture(sim.space, height, labels, target, [(c.x, c.y, c.theta) for c, _, _ in ep.history],
                                  sim_s.push_distance_m, after.choice, after.success,
                                  title=f"training episode {i + 1}: reward " +
                                        ", ".join(f"{r:.2f}" for _, r, _ in ep.history))
            save_png(reports / "episodes" / f"train_{i + 1}.png", img)
        # the push-gain check: held-out scenes of test objects, the same targets for every pusher
        eval_env = PushEpisodes(sim, GraspImagination(sim, grasp), masks, ps.max, ps.min_objects, ps.max_objects,
                                "test", np.random.default_rng(ps.seed + 1), remove_fallen=False)
        pushers = {"random": random_pusher(sim.space, sim_s.push_distance_m, ps.reach_m),
                   "pushnet": pushnet_pusher(sim.space, sim_s.push_distance_m, ps.reach_m)}
        gain = compare_pushers(eval_env, pushnet, pushers, ps.eval_targets, ps.eval_objects) if ps.eval_targets \
            else {"targets": 0, "episodes": []}
        write_json(reports / "push_gain.json", gain)
        q = len(history) // 4 or 1
        wall = history[-1]["wall_s"]
        metrics = {"steps": len(history), "train_wall_s": wall, "steps_per_s": len(history) / max(wall, 1e-6),
                   "reward_first_quarter": float(np.mean([h["reward"] for h in history[:q]])),
                   "reward_last_quarter": float(np.mean([h["reward"] for h in history[-q:]])),
                   "success_after_push_first_quarter": float(np.mean([h["success_after"] for h in history[:q]])),
                   "success_after_push_last_quarter": float(np.mean([h["success_after"] for h in history[-q:]])),
                   "critic_mse_last_quarter": float(np.nanmean([h["critic_mse"] for h in history[-q:]])),
                   "episodes_without_candidates": history[-1].get("skipped_episodes", 0),
                   "eval_targets": gain["targets"]}
        for name in ("none", "random", "pushnet"):
            if name in gain:
                metrics[f"eval_success_{name}"] = gain[name]["rate"]
                metrics[f"eval_successes_{name}"] = gain[name]["successes"]
        finish("train_push", run, metrics, reports, settings, artifacts=(args.out, args.critic_out))


def _write_curve(history: list[dict], reports: Path) -> None:
    keys = ["step", "reward", "epsilon", "push_loss", "critic_mse", "score_before", "score_after", "success_after",
            "explored", "wall_s"]
    with (reports / "curve.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        w.writerows(history)
    plot_push_curves(history, reports / "curve.png")


if __name__ == "__main__":
    main()
