"""What every stage script shares: its command line, its MLflow run and writing its metrics (the step-1 stages'
training block is in ``pipeline/training.py``)."""

from __future__ import annotations

import argparse
import contextlib
import json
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
