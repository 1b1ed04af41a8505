"""What every stage script shares: its command line, its MLflow run, writing its metrics, and the training block
of the step-1 stages."""

from __future__ import annotations

import argparse
import contextlib
import json
from dataclasses import dataclass
from pathlib import Path


def stage_parser(doc: str, **paths: str) -> argparse.ArgumentParser:
    """``--params``, ``--no-mlflow`` and one ``--<name>`` option per stage path (default: the dvc.yaml path)."""
    ap = argparse.ArgumentParser(description=doc)
    ap.add_argument("--params", default="params.yaml")
    for name, default in paths.items():
        ap.add_argument(f"--{name.replace('_', '-')}", dest=name, default=default)
    ap.add_argument("--no-mlflow", action="store_true", help="do not log to MLflow (tests, quick tries)")
    return ap


def tracked(stage: str, settings: dict, enabled: bool, tags: dict | None = None):
    """An MLflow run for the stage, or a context that yields None."""
    if not enabled:
        return contextlib.nullcontext(None)
    from epg.tracking import mlflow_run

    return mlflow_run(stage, settings, tags)


def write_json(path: str | Path, obj) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(obj, indent=1) + "\n")


def finish(stage: str, run, metrics: dict, reports: str | Path, settings: dict | None = None,
           artifacts: tuple = ()) -> None:
    """Write ``metrics.json`` (and ``settings.json``) under reports, log both to the run, print a summary."""
    write_json(Path(reports) / "metrics.json", metrics)
    if settings is not None:
        write_json(Path(reports) / "settings.json", settings)
    if run is not None:
        import mlflow

        mlflow.log_metrics({k: float(v) for k, v in metrics.items() if isinstance(v, (int, float))})
        for a in artifacts:
            mlflow.log_artifact(str(a))
    print(f"[{stage}] " + ", ".join(f"{k}={v:.3f}" if isinstance(v, float) else f"{k}={v}"
                                    for k, v in metrics.items()))


@dataclass
class Trained:
    """What a training block hands back: the LightningModule, the MLflow run (or None) and the metrics so far,
    which the stage may extend before they are written."""

    module: object
    run: object
    metrics: dict


@contextlib.contextmanager
def training_run(stage: str, args, params: dict, settings: dict, train_settings, model_settings, make_module,
                 data, metric_keys: tuple[str, ...]):
    """Seed, build the net (``make_module()``), fit, and on leaving write metrics/settings and log the checkpoint.

    Usage: ``with training_run(...) as t: t.metrics.update(...)``.
    """
    from epg.train.fit import fit, is_rank_zero, seed_everything

    reports = Path(args.reports)
    tags = {"profile": str(params.get("profile", "default"))}
    with tracked(stage, settings, not args.no_mlflow and is_rank_zero(), tags) as run:
        seed_everything(train_settings.seed)  # before the net is built: its initial weights are seeded too
        module = make_module()
        result = fit(module, data, train_settings, model_settings, Path(args.out), reports / "curve.csv",
                     run.info.run_id if run else None)
        last = result["history"][-1]
        metrics = {k: last[k] for k in metric_keys}
        metrics.update(train_wall_s=result["wall_s"], epochs_done=len(result["history"]),
                       stopped_on_nan=result["stopped_on_nan"])
        trained = Trained(module, run, metrics)
        yield trained
        finish(stage, run, trained.metrics, reports, settings, artifacts=(args.out,))
