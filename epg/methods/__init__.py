"""The methods registry: every row of the paper's tables and every stage that trains one, by name.

A method family is a module with ``ROWS`` (name -> ``Row``) and ``STAGES`` (its training stages, in order):
``epg.methods.epg`` (EPG and its non-equivariant twins) and ``epg.methods.baselines`` (Xu et al. 2021, Wang et al.
2022 and the mixed rows). Families are imported by name, in order, and only as far as the row asked for: EPG's
evaluation never imports the baselines' family (nor their code). Adding a row: one ``Row`` in a family (and its
policy builder), then ``epg-pipeline-yaml`` writes its DVC stages.
"""

from __future__ import annotations

import importlib

from epg.methods.spec import Keys, Net, Row, Stage, resolve, results_dir

FAMILIES = ("epg.methods.epg", "epg.methods.baselines")
__all__ = ["FAMILIES", "Keys", "Net", "Row", "Stage", "all_rows", "all_stages", "family_of", "find", "main_row",
           "metrics_folder", "resolve", "results_dir", "stage_named"]


def family_of(name: str) -> str:
    """The family module that declares row ``name`` (importing the families before it, as ``find`` does)."""
    for family in FAMILIES:
        if name in importlib.import_module(family).ROWS:
            return family
    raise ValueError(f"unknown method {name!r}; known: {sorted(all_rows())}")


def find(name: str) -> Row:
    """The row called ``name``."""
    return importlib.import_module(family_of(name)).ROWS[name]


def all_rows() -> dict[str, Row]:
    """Every row, in the report's order."""
    rows = {}
    for family in FAMILIES:
        rows.update(importlib.import_module(family).ROWS)
    return dict(sorted(rows.items(), key=lambda kv: kv[1].order))


def all_stages() -> list[Stage]:
    """Every training stage of every family, in pipeline order."""
    return [s for family in FAMILIES for s in importlib.import_module(family).STAGES]


def main_row() -> Row:
    """The paper's method (the one row with ``main``): EPG."""
    mains = [r for r in all_rows().values() if r.main]
    if len(mains) != 1:
        raise ValueError(f"the registry needs exactly one main row, found {[r.name for r in mains]}")
    return mains[0]


def stage_named(name: str) -> Stage:
    """The training stage called ``name`` (importing the families only as far as the one that declares it, as
    ``find`` does: EPG's stages never import the baselines' family)."""
    for family in FAMILIES:
        for stage in importlib.import_module(family).STAGES:
            if stage.name == name:
                return stage
    raise ValueError(f"unknown stage {name!r}; known: {[s.name for s in all_stages()]}")


def metrics_folder(stage: Stage) -> str:
    """Where a training stage's metrics are, under reports/ (``reports/<folder>/metrics.json``)."""
    if not stage.metrics:
        raise ValueError(f"stage {stage.name!r} writes no metrics")
    return stage.metrics[0].removeprefix("reports/").removesuffix("/metrics.json")
