"""Reading other stages' outputs (the report stages): a missing file is an error that says what to run."""

from __future__ import annotations

import json
from pathlib import Path


def read_json(path: str | Path, missing: str) -> dict:
    """The JSON file at ``path``; a missing one is a FileNotFoundError naming it and ``missing`` (what to run)."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: missing; {missing}")
    return json.loads(path.read_text())
