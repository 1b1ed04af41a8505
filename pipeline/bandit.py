"""What the two bandit stages (``train_push``, ``train_push_wang_grasp``) share around the training itself
(``epg.train.bandit``): their settings, their MLflow curve, and the push-gain check with its outputs."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from epg.evaluation.push_gain_tasks import CheckSetup, run_check
from epg.execution import ExecutorSettings, resolved_workers
from epg.models.configuration import ModelSettings
from epg.report.draw import save_png
from epg.sim.config import SimSettings
from epg.train.push_settings import PushSettings
from pipeline.common import write_json
from pipeline.params import model_settings, section


def bandit_settings(params: dict) -> tuple[SimSettings, PushSettings, ModelSettings, ExecutorSettings]:
    """The sim, push, model and executor sections; the executor's is read now, so that a bad value fails before
    the training, not after it."""
    sim_s = section(params, "sim", SimSettings)
    ps, ms = section(params, "push", PushSettings), model_settings(params, sim_s.image_size)
    return sim_s, ps, ms, section(params, "executor", ExecutorSettings)


def episodes_folder(reports: str | Path) -> Path:
    """The stage's reports folder, with its ``episodes`` pictures folder made."""
    reports = Path(reports)
    (reports / "episodes").mkdir(parents=True, exist_ok=True)
    return reports


def mlflow_steps(run):
    """``train_push``'s ``on_step``: every 10th step's row as MLflow metrics (None without a run)."""
    if run is None:
        return None

    def on_step(row: dict) -> None:
        if row["step"] % 10 == 0:
            import mlflow

            mlflow.log_metrics({k: v for k, v in row.items() if np.isfinite(v)}, step=row["step"])

    return on_step


def push_gain_check(setup: CheckSetup, ps: PushSettings, ex: ExecutorSettings, reports: Path) -> dict:
    """The push-gain check on ``ps.eval_targets`` held-out targets (none: an empty check), run as tasks on the
    executor; writes ``push_gain.json`` (with how it ran) and the check's episode pictures; returns it."""
    gain, shots = run_check(setup, ps.eval_targets, ps.workers, ex) \
        if ps.eval_targets else ({"targets": 0, "episodes": []}, [])
    gain["executor"], gain["workers"] = ex.kind, resolved_workers(ps.workers, ex)  # how the check ran
    write_json(reports / "push_gain.json", gain)
    for name in {n for n, _ in shots}:
        for i, img in enumerate([im for n, im in shots if n == name], 1):
            save_png(reports / "episodes" / f"eval_{name}_{i}.png", img)
    return gain
