"""MLflow tracking with an explicit sqlite backend at the repository root (absolute, so that runs made by
`dvc exp run --temp/--queue` inside DVC's temporary copies land in the same database)."""

from __future__ import annotations

import contextlib
import os
import subprocess
from pathlib import Path

EXPERIMENT = "epg"


def repo_root() -> Path:
    """The real repository root: DVC_ROOT when DVC runs us (experiments run in temp copies), else git's top."""
    if os.environ.get("EPG_MLFLOW_ROOT"):
        return Path(os.environ["EPG_MLFLOW_ROOT"]).resolve()
    if os.environ.get("DVC_ROOT"):
        root = Path(os.environ["DVC_ROOT"]).resolve()
        # a temp copy lives in <repo>/.dvc/tmp/exps/...: log into the original repository's database
        parts = root.parts
        if ".dvc" in parts:
            return Path(*parts[: parts.index(".dvc")])
        return root
    try:
        top = subprocess.run(["git", "rev-parse", "--show-toplevel"], capture_output=True, text=True, check=True)
        return Path(top.stdout.strip())
    except (OSError, subprocess.CalledProcessError):
        return Path.cwd()


def tracking_uri() -> str:
    return os.environ.get("MLFLOW_TRACKING_URI") or f"sqlite:///{repo_root() / 'mlflow.db'}"


def _git_revision() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


@contextlib.contextmanager
def mlflow_run(stage: str, params: dict | None = None, tags: dict | None = None):
    """An MLflow run for one pipeline stage, tagged so that it lines up with `dvc exp show`."""
    import logging

    import mlflow

    logging.getLogger("alembic").setLevel(logging.WARNING)
    mlflow.set_tracking_uri(tracking_uri())
    mlflow.set_experiment(EXPERIMENT)
    tags = {"dvc_stage": stage, "git_revision": _git_revision(),
            "dvc_exp_name": os.environ.get("DVC_EXP_NAME", "workspace"), **(tags or {})}
    with mlflow.start_run(run_name=f"{stage}:{tags['dvc_exp_name']}", tags=tags) as run:
        if params:
            mlflow.log_params(_flatten(params))
        yield run


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out
