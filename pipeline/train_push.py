"""DVC stage `train_push`: PushNet as a contextual bandit against the Grasp Imagination Module (GraspNet proposes,
CriticNet scores, the simulator tries), CriticNet fine-tuned on the way (paper Sec. III-C step 2, eq. 3); then the
push-gain check on held-out scenes of test objects: trained PushNet against random pushes and no push."""

from __future__ import annotations

import csv
import os
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch

from epg.devices import resolve_device
from epg.evaluation.push_gain_tasks import PUSHERS, CheckSetup, run_check
from epg.execution import ExecutorSettings, resolved_workers
from epg.models.checkpoint import critic_crop_px, load_checkpoint, save_checkpoint
from epg.models.configuration import ModelSettings
from epg.models.factory import build_pushnet
from epg.policy.episodes import PushEpisodes
from epg.policy.grasp_module import EPGGraspModule
from epg.policy.imagination import GraspImagination
from epg.report.draw import save_png
from epg.report.episodes import bandit_episode_pair
from epg.report.push_curves import plot_push_curves
from epg.sim.config import SimSettings
from epg.sim.env import PushGraspSim
from epg.sim.masks import mask_source
from epg.train.push_learner import CriticFineTuner, PushLearner
from epg.train.push_settings import PushSettings
from epg.train.push_train import train_push
from epg.train.seeding import seed_everything
from pipeline.common import finish, stage_parser, tracked, write_json
from pipeline.params import load_params, model_settings, section

N_PICTURES = 6


def main(argv: list[str] | None = None) -> None:
    args = stage_parser(__doc__, graspnet="data/models/graspnet.pt", criticnet="data/models/criticnet.pt",
                        out="data/models/pushnet.pt", critic_out="data/models/criticnet_finetuned.pt",
                        reports="reports/train_push").parse_args(argv)
    params = load_params(args.params)
    sim_s, ps, ms = bandit_sections(params)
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


# ------------------------------------------------------------------ shared with pipeline/train_push_baseline_grasp.py
def bandit_sections(params: dict) -> tuple[SimSettings, PushSettings, ModelSettings]:
    """The ``sim``, ``push`` and ``model`` sections a bandit stage reads (the nets' image size is ``sim``'s)."""
    sim_s = section(params, "sim", SimSettings)
    return sim_s, section(params, "push", PushSettings), model_settings(params, sim_s.image_size)


def new_bandit(ps: PushSettings, ms: ModelSettings, device: torch.device | None = None
               ) -> tuple[torch.nn.Module, tuple[np.random.Generator, ...]]:
    """A new PushNet, its initial weights seeded by ``push.seed`` (on ``device``; None: where it was built), and
    the bandit's four random streams: scenes, actions, PushNet's learner, CriticNet's fine-tuning."""
    seed_everything(ps.seed)  # before PushNet is built: its initial weights are seeded
    pushnet = build_pushnet(ms)
    if device is not None:
        pushnet = pushnet.to(device)
    # separate streams: the twin's augmentation draws must not change the scenes the bandit sees
    return pushnet, tuple(np.random.default_rng([ps.seed, k]) for k in range(4))


def bandit_env(sim: PushGraspSim, grasp, pushnet: torch.nn.Module, ps: PushSettings, ms: ModelSettings,
               env_rng: np.random.Generator, learn_rng: np.random.Generator) -> tuple[PushEpisodes, PushLearner]:
    """The bandit's environment (training scenes of ``push.min_objects``-``push.max_objects`` objects, ``push.masks``'
    masks, the Grasp Imagination Module over the grasp module ``grasp``) and PushNet's learner (rotation
    augmentation for a non-equivariant twin)."""
    env = PushEpisodes(sim, GraspImagination(sim, grasp), mask_source(ps.masks), ps.max, ps.min_objects,
                       ps.max_objects, "train", env_rng)
    learner = PushLearner(pushnet, sim.space, ps.lr, ps.huber_delta, ps.batch_size, ps.replay_size,
                          augment=not ms.equivariant, rng=learn_rng, rotations=ps.twin_rotations)
    return env, learner


def _mean(rows: list[dict], key: str) -> float | None:
    v = [r[key] for r in rows if np.isfinite(r[key])]
    return float(np.mean(v)) if v else None  # None: JSON null, not NaN


def push_metrics(history: list[dict], gain: dict) -> dict:
    """A bandit stage's metrics.json: the training curve's quarters and the push-gain check's counts (``gain``:
    ``{"targets": 0}`` without a check)."""
    q = len(history) // 4 or 1
    wall = history[-1]["wall_s"] if history else 0.0
    m = {"steps": len(history), "train_wall_s": wall, "steps_per_s": len(history) / wall if wall else 0.0,
         "reward_first_quarter": _mean(history[:q], "reward"), "reward_last_quarter": _mean(history[-q:], "reward"),
         "success_after_push_first_quarter": _mean(history[:q], "success_after"),
         "success_after_push_last_quarter": _mean(history[-q:], "success_after"),
         "critic_mse_last_quarter": _mean(history[-q:], "critic_mse"),
         "episodes_without_candidates": history[-1].get("skipped_episodes", 0) if history else 0,
         "eval_targets": gain["targets"], "eval_start_mismatches": gain.get("start_mismatches", 0)}
    for name in ("none", "random", "pushnet"):
        if name in gain:
            m[f"eval_success_{name}"] = gain[name]["rate"]
            m[f"eval_successes_{name}"] = gain[name]["successes"]
    if "paired" in gain:
        m.update({f"eval_{k}": v for k, v in gain["paired"].items()})
    return m


def write_curve(history: list[dict], reports: Path) -> None:
    """Per-step rows for `dvc plots` and the curve picture (a header only when nothing was trained)."""
    keys = ["step", "reward", "epsilon", "push_loss", "critic_mse", "score_before", "score_after", "success_after",
            "explored", "wall_s"]
    with (reports / "curve.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        w.writerows(history)
    plot_push_curves(history, reports / "curve.png")


if __name__ == "__main__":
    main()
