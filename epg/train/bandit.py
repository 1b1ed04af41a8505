"""What the bandit stages share (``pipeline/train_push.py``, and ``pipeline/train_push_baseline_grasp.py`` for the
"Wang (grasp) + EPG (push)" row): a seeded new PushNet and the bandit's random streams, its environment and
learner, and its outputs (metrics, per-step curve)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import torch

from epg.models.configuration import ModelSettings
from epg.models.factory import build_pushnet
from epg.policy.episodes import PushEpisodes
from epg.policy.imagination import GraspImagination
from epg.report.push_curves import plot_push_curves
from epg.sim.env import PushGraspSim
from epg.sim.masks import mask_source
from epg.train.push_learner import PushLearner
from epg.train.push_settings import PushSettings
from epg.train.seeding import seed_everything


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
    batch = ps.batch_size if ms.equivariant else ps.twin_batch_size
    learner = PushLearner(pushnet, sim.space, ps.lr, ps.huber_delta, batch, ps.replay_size,
                          augment=not ms.equivariant, rng=learn_rng, rotations=ps.twin_rotations,
                          precision=ps.precision)
    return env, learner


STEP_TIMES = ("search_s", "choose_s", "push_s", "learn_s")  # where a step's wall time went (epg.train.push_train)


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
         **{f"train_{k}": float(sum(h.get(k, 0.0) for h in history)) for k in STEP_TIMES},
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
            "explored", "wall_s", *STEP_TIMES]
    with (reports / "curve.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        w.writerows(history)
    plot_push_curves(history, reports / "curve.png")
