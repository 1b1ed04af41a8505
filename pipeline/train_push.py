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
from epg.evaluation.gate import gate_metrics
from epg.evaluation.gate_tasks import GateSetup, epg_grasp_module, run_gate_tasks
from epg.evaluation.push_gain_tasks import PUSHERS, CheckSetup
from epg.models.checkpoint import critic_crop_px, load_checkpoint, save_checkpoint
from epg.policy.grasp_module import EPGGraspModule
from epg.report.draw import save_png
from epg.report.episodes import bandit_episode_pair
from epg.sim.env import PushGraspSim
from epg.train.bandit import bandit_env, new_bandit, push_metrics, write_curve
from epg.train.push_learner import CriticFineTuner
from epg.train.push_train import train_push
from pipeline.bandit import bandit_settings, episodes_folder, mlflow_steps, push_gain_check
from pipeline.common import finish, stage_parser, tracked
from pipeline.params import load_params

N_PICTURES = 6


def main(argv: list[str] | None = None) -> None:
    args = stage_parser(__doc__, graspnet="data/models/graspnet.pt", criticnet="data/models/criticnet.pt",
                        out="data/models/pushnet.pt", critic_out="data/models/criticnet_finetuned.pt",
                        reports="reports/train_push").parse_args(argv)
    params = load_params(args.params)
    sim_s, ps, ms, ex = bandit_settings(params)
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
    reports = episodes_folder(args.reports)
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

        if ps.max == 0:  # never push: nothing to learn; the nets are written as they are, for later stages
            print("[train_push] push.max = 0: never push; PushNet stays untrained and CriticNet as step 1 left it")
            history = []
        else:
            history = train_push(env, learner, critic, ps, sim_s.push_distance_m, act_rng, on_episode,
                                 mlflow_steps(run))
        save_checkpoint(args.out, pushnet, ms)
        # the calibration's workers load the fine-tuned CriticNet from a sibling file; the stage's output is written
        # once calibrated, so an interrupted run never leaves a CriticNet without its threshold
        calibrating = Path(f"{args.critic_out}.calibrating")
        try:
            save_checkpoint(calibrating, criticnet, c_settings, crop)
            calibration = calibrate_tau(calibration_setup(sim_s, ps, args.graspnet, str(calibrating)), ps, ex)
            add_to_checkpoint(calibrating, threshold=calibration["threshold"], calibration=calibration)
            os.replace(calibrating, args.critic_out)
        finally:
            calibrating.unlink(missing_ok=True)
        write_curve(history, reports)
        for i, ep in enumerate(pictures):
            save_png(reports / "episodes" / f"train_{i + 1}.png",
                     bandit_episode_pair(sim.space, ep, sim_s.push_distance_m, f"training episode {i + 1}"))
        # the push-gain check: held-out scenes of test objects, the same targets for every pusher; scenes run as
        # tasks on the executor (each worker loads the checkpoints just written)
        setup = CheckSetup(sim_s, os.path.abspath(args.graspnet), os.path.abspath(args.critic_out),
                           os.path.abspath(args.out), crop, ps.masks, ps.max, ps.reach_m, tuple(ps.eval_objects),
                           pushers=PUSHERS if ps.max > 0 else ())
        metrics = {**push_metrics(history, push_gain_check(setup, ps, ex, reports)), **calibration}
        finish("train_push", run, metrics, reports, settings, artifacts=(args.out, args.critic_out))


def calibrate_tau(gate: GateSetup, ps, ex) -> dict:
    """The decision rule's CriticNet threshold: on ``push.calibration_targets`` goals of held-out training piles,
    GraspNet's grasp on the goal (scored by the fine-tuned CriticNet, in eval mode as the evaluation scores) and a
    random grasp on its mask are tried (``epg.evaluation.gate``; piles as tasks on the executor ``ex``, with
    ``push.workers``); the lowest score whose fitted chance of success is at least ``push.tau`` is the
    threshold (a logistic curve fitted to the trials); where none reaches it, the highest score with 10 trials at or
    above it (as for the baselines). The same
    trials are EPG's learning gate (greedy against random grasps). ``push.tau`` itself where
    ``push.calibration_targets`` is 0, ``push.max`` is 0, or under 10 trials lie at or above any score."""
    if ps.calibration_targets == 0 or ps.max == 0:
        return {"tau": ps.tau, "threshold": ps.tau, "threshold_calibrated": False}
    result = run_gate_tasks(gate, ps.calibration_targets, ps.workers, ex, desc="calibrate tau")
    # under 10 trials at or above a score: push.tau itself (threshold_calibrated False); where no score reaches the
    # chance, the highest score with 10 trials at or above it, as for the baselines (epg.evaluation.gate.calibrate)
    m = {"tau": ps.tau, **gate_metrics(result, ps.tau, ps.tau)}
    fitted = m.get("threshold_fitted_chance")
    print(f"[train_push] CriticNet threshold {m['threshold']:.3f} (push.tau {ps.tau}; fitted chance of success "
          f"there {'-' if fitted is None else f'{fitted:.0%}'}); greedy grasps {m['gate_greedy_success']:.0%} vs "
          f"random {m['gate_random_success']:.0%} on {m['gate_targets']} training goals")
    return m


def calibration_setup(sim_s, ps, graspnet: str, critic: str) -> GateSetup:
    """The calibration's piles: GraspNet proposes, the fine-tuned CriticNet (``critic``) scores each greedy trial."""
    return GateSetup(sim_s, f"{epg_grasp_module.__module__}:{epg_grasp_module.__name__}",
                     (os.path.abspath(graspnet), os.path.abspath(critic)), ps.masks, ps.calibration_min_objects,
                     ps.calibration_max_objects, calibration_seed(ps.seed), score_with_module=True)


def calibration_seed(seed: int) -> int:
    """The calibration piles' seed: what ``run_gate`` draws from ``default_rng([push.seed, 7])`` in one process."""
    return int(np.random.default_rng([seed, 7]).integers(2**31))


def add_to_checkpoint(path: str, **items) -> None:
    """Add ``items`` to a written checkpoint's payload (the calibrated threshold beside CriticNet's weights)."""
    payload = torch.load(path, map_location="cpu", weights_only=True)
    payload.update(items)
    torch.save(payload, path)


if __name__ == "__main__":
    main()
