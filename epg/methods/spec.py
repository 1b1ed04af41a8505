"""What a row of the paper's tables is, and what a pipeline stage is, as plain data.

Nothing here imports a method's code: a row names its policy builder and its nets' loaders as ``"module:function"``
strings, resolved only when the row is evaluated. So looking a row up never imports another method's code, and
``epg.tools.pipeline_yaml`` can give each DVC stage exactly the code it runs (its import closure) as its deps.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field


def resolve(ref: str):
    """The object a ``"package.module:attribute"`` reference names."""
    module, sep, attr = ref.partition(":")
    if not sep:
        raise ValueError(f"{ref!r}: expected 'package.module:attribute'")
    obj = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


@dataclass(frozen=True)
class Net:
    """A checkpoint a row loads: the role the policy builder knows it by, its path (a stage output), and the
    ``"module:function"`` that loads it for inference (path -> net)."""

    role: str
    path: str
    loader: str


@dataclass(frozen=True)
class Row:
    """One method of the paper's tables: how it is evaluated and reported.

    Evaluated configurations (``epg.evaluation.tasks.Config``), by name: ``<name>`` with ``push.max`` pushes,
    ``<name>_no_push`` on ``no_push_tasks`` (Table II's "without", the push-gain chart), and on the goal task
    ``<name>_<masks>`` for each further mask source of ``evaluate.masks`` when ``mask_variants``.
    """

    name: str
    label: str  # in the report and on pictures
    paper_label: str  # the paper's name for it
    order: int  # position in the report's tables (the paper's order)
    tasks: tuple[str, ...]  # evaluated on these of goal, clearing, constrained
    nets: tuple[Net, ...]
    policy: str  # "module:function" (config, nets: {role: net}, space, push_distance_m) -> policy
    threshold: str = "push.tau"  # the params key of its grasp threshold (``section.key``)
    threshold_settings: str = "epg.train.push_settings:PushSettings"  # the class of that key's section
    threshold_net: str = ""  # the role of the net whose checkpoint holds the threshold its training calibrated
    # (key "threshold"; the baselines': on held-out training scenes); "": the params key ``threshold``
    no_push_tasks: tuple[str, ...] = ()
    mask_variants: bool = False
    gain_reference: str = ""  # the configuration its push gain is measured against (default: <name>_no_push)
    paper_table_i: dict = field(default_factory=dict)  # {objects: (GSR %, ME %)}
    paper_table_ii: dict = field(default_factory=dict)  # {objects: ((GSR without, with), (DR without, with))}
    paper_table_iii: tuple[int, ...] = ()  # successes of 10 per case 1-8 (real robot in the paper)
    trained_by: tuple[str, ...] = ()  # the DVC stages that train its nets (named in a missing checkpoint's error)
    config_method: str = ""  # the ``Config.method`` of its configurations (default: its name): whose policy runs
    border_occupancy: float | None = None  # constrained task: push while the goal's border occupancy is above it
    # (Xu's and Wang's codes on arranged scenes, ``epg.baselines.occupancy``); None: no such gate
    main: bool = False  # the paper's method: results in reports/evaluate/<task>, in bold, its push gain first
    notes: str = ""  # "module:function" (row, metrics: {stage: its metrics.json}) -> its line in the report's
    # training notes ("": none)
    gated: bool = False  # its first ``trained_by`` stage runs the learning gate (``epg.baselines.gate``); a row that
    # fails it, and every row grasping with its net (``threshold_net``), is reported as failed to train
    push_check: str = ""  # its label in the report's table of PushNets against random pushes ("": not in it); the
    # check is its ``trained_by`` stage that writes push_gain.json
    pictures: int = 0  # goal-task episode pictures of it in the report's Episodes (the main row's have their own)

    @property
    def method(self) -> str:
        return self.config_method or self.name

    def config_label(self, config: str) -> str:
        """A configuration's label: the row's, and what differs (no push, mask source)."""
        if config == self.name:
            return self.label
        if config == f"{self.name}_no_push":
            return f"{self.label}, no push"
        masks = config.removeprefix(f"{self.name}_")
        return f"{self.label}, {'depth-only' if masks == 'depth' else 'exact' if masks == 'sim' else masks} masks"

    def owns(self, config: str) -> bool:
        """Whether ``config`` is one of this row's configurations."""
        return config == self.name or config.startswith(f"{self.name}_")

    @property
    def gain_pair(self) -> tuple[str, str] | None:
        """(configuration with pushes, without) of its push-gain series, or None."""
        if "goal" not in self.tasks:
            return None
        return self.name, self.gain_reference or f"{self.name}_no_push"


@dataclass(frozen=True)
class Keys:
    """Params of a stage: a whole section, or its keys but some (``Keys("push", but=("tau",))``)."""

    section: str
    but: tuple[str, ...] = ()


@dataclass(frozen=True)
class Stage:
    """A DVC stage: ``python -m <module> <args>``, its params, data deps and outputs. Its code deps are not listed
    here: ``epg.tools.pipeline_yaml`` computes them from the import closure of ``module`` (and ``imports``, the
    modules it loads by name at run time)."""

    name: str
    module: str
    args: tuple[str, ...]
    params: tuple[str | Keys, ...]
    data: tuple[str, ...] = ()  # deps that are other stages' outputs
    outs: tuple[str, ...] = ()  # cached (data/)
    reports: tuple[str, ...] = ()  # not cached (small files kept in git)
    metrics: tuple[str, ...] = ()
    plots: tuple[str, ...] = ()
    persist: tuple[str, ...] = ()  # outs kept when the stage reruns (a resumable store)
    imports: tuple[str, ...] = ()
    comment: str = ""
    wrapper: tuple[str, ...] = ()  # a module and its args run before ``module`` (pipeline.variant ... --)


def results_dir(row: Row, task: str) -> str:
    """Where a row's evaluation on a task writes (the main row, EPG: ``reports/evaluate/<task>``)."""
    return f"reports/evaluate/{task}" if row.main else f"reports/evaluate/{row.name}/{task}"
