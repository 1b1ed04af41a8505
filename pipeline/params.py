"""Reading params.yaml: the active profile's overrides applied onto the base sections.

params.yaml holds the default settings, a ``profiles:`` mapping (``smoke``, ``paper``) of overrides, and
``profile:`` naming the one in force (``default`` applies none). ``dvc exp run -S profile=smoke`` switches; a
key set with ``-S`` on a base section is overridden by the active profile only if that profile sets the same key.
"""

from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Any, TypeVar

import yaml

from epg.settings import from_mapping

T = TypeVar("T")


def _merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else copy.deepcopy(v)
    return out


def load_params(path: str | os.PathLike = "params.yaml") -> dict[str, Any]:
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no params file here (run the stage from the repository root)")
    raw = yaml.safe_load(path.read_text()) or {}
    profile = raw.get("profile", "default")
    profiles = raw.get("profiles", {}) or {}
    if profile != "default" and profile not in profiles:
        raise ValueError(f"{path}: profile {profile!r} is not one of default, {', '.join(profiles)}")
    merged = _merge({k: v for k, v in raw.items() if k not in ("profile", "profiles")}, profiles.get(profile, {}))
    merged["profile"] = profile
    return merged


def section(params: dict[str, Any], name: str, cls: type[T]) -> T:
    """The typed, validated settings of one section (errors name params.yaml and the key)."""
    return from_mapping(cls, params.get(name, {}), f"params.yaml ({params.get('profile', 'default')} profile): {name}")
