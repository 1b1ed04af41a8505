"""Settings of the evaluation tasks (params.yaml section ``evaluate``); the decision rule's ``tau`` and ``max``
come from the ``push`` section."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

MASK_SOURCES = ("sim", "depth")


@dataclass(frozen=True)
class EvalSettings:  # the paper's simulated tasks (Tables I-III) with the trained policy; push.tau, push.max
    # and push.reach_m come from the push section
    object_counts: tuple[int, ...] = (10, 15, 20, 25)
    """Object counts of the clutter tasks (Tables I and II)."""
    seeds: int = 1  # paper: 4
    """Evaluation seeds per object count (paper: 4)."""
    targets_per_seed: int = 50  # rounds per seed = round(50 / objects), at least 1 (paper: 300)
    """Rounds per seed are round(targets_per_seed / objects), at least 1 (paper: 300, e.g. 30 rounds of 10)."""
    masks: tuple[str, ...] = ("sim", "depth")  # the goal task's mask sources: exact (main row), and the depth-only
    # segmenter row
    """Mask sources of the goal-conditioned task: the first is the main row (and the one Tables II, III use); the
    others add rows ("sim": the simulator's exact masks; "depth": the depth-only segmenter)."""
    objects: str = "test"  # test, train, or a folder of your own meshes (.obj/.stl) or URDFs
    """Objects of every task's clutter: "test" (the library's held-out objects), "train", or a folder of the
    user's meshes (.obj/.stl) or URDFs, scaled by the library's rule (epg/sim/objects.py)."""
    clearing_max_failures: int = 5
    """Clutter clearing ends after this many grasp failures in a row (or when the table is clear)."""
    clearing_actions_per_object: int = 3
    """... or after this many actions per object of the scene."""
    constrained_cases: tuple[int, ...] = (1, 2, 3, 4, 5, 6, 7, 8)
    constrained_iterations: int = 10
    """Iterations per constrained case (paper: 10), each a layout seed (rotation, sizes, gaps)."""
    everyday_per_kind: int = 10  # pipeline.objects: every fifth of each kind is a test object
    """Objects per kind of the generated everyday set (``epg.sim.everyday``; a fifth of them, index % 5 == 0, are
    its test objects, the ones the generalisation stage evaluates on)."""
    layouts_per_kind: int = 8
    """Generated constrained spaces kept per kind (``epg.sim.layouts``; 5 kinds)."""
    layout_tries: int = 40
    """Seeds tried per kind at most, to keep ``layouts_per_kind`` that pass the check."""
    pictures: int = 4
    """Episode pictures written per task and configuration."""
    workers: int = 0  # 0 = all cores; the results do not depend on it
    """Worker processes; 0 = all cores. The results do not depend on it."""
    seed: int = 0
    """Offsets every evaluation scene seed (0: the published protocol's scenes)."""

    def validate(self) -> EvalSettings:
        if not self.object_counts or any(not 1 <= n <= 40 for n in self.object_counts):
            raise ValueError(f"evaluate.object_counts must be counts in [1, 40] (got {list(self.object_counts)})")
        for name in ("seeds", "targets_per_seed", "clearing_max_failures", "clearing_actions_per_object"):
            if getattr(self, name) < 1:
                raise ValueError(f"evaluate.{name} must be >= 1 (got {getattr(self, name)})")
        for name in ("everyday_per_kind", "layouts_per_kind", "layout_tries"):
            if getattr(self, name) < 1:
                raise ValueError(f"evaluate.{name} must be >= 1 (got {getattr(self, name)})")
        if self.layout_tries < self.layouts_per_kind:
            raise ValueError(f"evaluate.layout_tries ({self.layout_tries}) must be at least evaluate.layouts_per_kind "
                             f"({self.layouts_per_kind})")
        for name in ("constrained_iterations", "pictures", "workers", "seed"):
            if getattr(self, name) < 0:
                raise ValueError(f"evaluate.{name} must be >= 0 (got {getattr(self, name)})")
        if not self.masks or any(m not in MASK_SOURCES for m in self.masks):
            raise ValueError(f"evaluate.masks must be a non-empty list of {MASK_SOURCES} (got {list(self.masks)})")
        if any(not 1 <= c <= 8 for c in self.constrained_cases):
            raise ValueError(f"evaluate.constrained_cases must be cases 1..8 (got {list(self.constrained_cases)})")
        if self.objects not in ("test", "train") and not Path(self.objects).is_dir():
            raise ValueError(f"evaluate.objects must be 'test', 'train' or a folder of meshes/URDFs; "
                             f"{self.objects!r} is not a folder")
        return self

    def rounds(self, n_objects: int) -> int:
        return max(1, round(self.targets_per_seed / n_objects))

    @property
    def n_workers(self) -> int:
        return self.workers or os.cpu_count() or 1
