"""The training block of the step-1 stages (GraspNet, CriticNet and their twins): seed, build, fit, write."""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
from pathlib import Path

from pipeline.common import finish, tracked


@dataclass
class Trained:
    """What a training block hands back: the LightningModule, the MLflow run (or None) and the metrics so far,
    which the stage may extend before they are written."""

    module: object
    run: object
    metrics: dict
    kept: int  # the index in ``module.history`` of the epoch whose net the checkpoint holds


@contextlib.contextmanager
def training_run(stage: str, args, params: dict, settings: dict, train_settings, model_settings, make_module,
                 data, metric_keys: tuple[str, ...]):
    """Seed, build the net (``make_module()``), fit, and on leaving write metrics/settings and log the checkpoint.

    Usage: ``with training_run(...) as t: t.metrics.update(...)``.
    """
    from epg.train.fit import fit, is_rank_zero, seed_everything

    reports = Path(args.reports)
    tags = {"profile": str(params.get("profile", "default"))}
    if getattr(train_settings, "train_labels", 0):  # the sample-efficiency study's runs, by size
        tags["train_labels"] = str(train_settings.train_labels)
    with tracked(stage, settings, not args.no_mlflow and is_rank_zero(), tags) as run:
        seed_everything(train_settings.seed)  # before the net is built: its initial weights are seeded too
        module = make_module()
        result = fit(module, data, train_settings, model_settings, Path(args.out), reports / "curve.csv",
                     run.info.run_id if run else None)
        # the epoch whose net the checkpoint holds: the last, or with early stopping the best
        index = result["best"] if result["best"] is not None else len(result["history"]) - 1
        kept = result["history"][index]
        metrics = {k: kept[k] for k in metric_keys}
        metrics.update(train_wall_s=result["wall_s"], epochs_done=len(result["history"]),
                       epoch_kept=kept["epoch"] + 1, steps_kept=kept["step"], steps_done=result["history"][-1]["step"],
                       epochs_cap=train_settings.epochs, patience=train_settings.patience,
                       stopped_early=bool(train_settings.patience and len(result["history"]) < train_settings.epochs),
                       stopped_on_nan=result["stopped_on_nan"])
        trained = Trained(module, run, metrics, index)
        yield trained
        finish(stage, run, trained.metrics, reports, settings, artifacts=(args.out,))
