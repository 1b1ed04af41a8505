"""Reading params.yaml: every stage's settings, as composed from pipeline/conf (see epg/tools/compose.py).

params.yaml holds concrete values only: the size (``profile``) was applied when it was composed, by
`dvc exp run -S profile=...` or `python -m epg.tools.compose profile=...`, and any explicit `-S` override after it.
Each stage reads only its own sections, which are the params its dvc.yaml entry lists.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any, TypeVar

import yaml

from epg.settings import from_mapping

T = TypeVar("T")


def load_params(path: str | os.PathLike = "params.yaml") -> dict[str, Any]:
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no params file here (run the stage from the repository root, or write "
                                f"one with `python -m epg.tools.compose`)")
    raw = yaml.safe_load(path.read_text()) or {}
    if not isinstance(raw, dict):
        raise ValueError(f"{path}: expected a mapping of sections, got {type(raw).__name__}")
    if "profiles" in raw:
        raise ValueError(f"{path}: has a 'profiles' section: sizes now live in pipeline/conf/profile/; rewrite "
                         f"params.yaml with `python -m epg.tools.compose [profile=smoke|paper]`")
    raw["_path"] = str(path)
    return raw


def section(params: dict[str, Any], name: str, cls: type[T]) -> T:
    """The typed, validated settings of one section (errors name the file, the profile and the key).

    ``cls`` is the section's class in ``epg.tools.settings_yaml.SECTIONS`` (a test checks the stages' classes
    against it); it is passed, not looked up there, so that a stage imports (and depends on) only its own
    sections' settings code.
    """
    where = f"{params.get('_path', 'params.yaml')} ({params.get('profile', 'default')} profile): {name}"
    return from_mapping(cls, params.get(name, {}), where)


def model_settings(params: dict[str, Any], sim_image_size: int):
    """The ``model`` section, with the nets' image size taken from ``sim.image_size`` (one source of truth)."""
    from epg.models.configuration import ModelSettings

    if "image_size" in (params.get("model") or {}):
        raise ValueError(f"{params.get('_path', 'params.yaml')}: model.image_size is not a setting: the nets take "
                         f"sim.image_size ({sim_image_size}); remove model.image_size")
    return dataclasses.replace(section(params, "model", ModelSettings), image_size=sim_image_size)
