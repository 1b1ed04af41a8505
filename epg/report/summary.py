"""Markdown summary of the pipeline's metrics files (``reports/*/metrics.json``), for the README and notes.

Run: ``python -m epg.report.summary [reports_dir]``. Every number printed is read from a metrics file that the
pipeline wrote; the settings that produced it sit beside it (``settings.json``, ``reports/collect/README.md``).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROWS = {
    "collect": ["labels", "observations", "positive_rate", "labels_per_s", "wall_s", "workers"],
    "train_grasp": ["val_auc", "val_accuracy", "val_bce", "val_ece", "gsr", "train_wall_s"],
    "train_critic": ["val_auc", "val_accuracy", "val_mse", "val_ece", "train_wall_s"],
    "train_push": ["steps", "steps_per_s", "train_wall_s", "reward_first_quarter", "reward_last_quarter",
                   "success_after_push_first_quarter", "success_after_push_last_quarter", "critic_mse_last_quarter",
                   "eval_targets", "eval_successes_none", "eval_successes_random", "eval_successes_pushnet"],
}


def _fmt(v) -> str:
    return f"{v:.3f}" if isinstance(v, float) else str(v)


def summary(reports: Path, variants: dict[str, Path] | None = None) -> str:
    """One table per stage; ``variants`` adds columns (name -> another reports dir, e.g. the twins')."""
    cols = {"default": reports, **(variants or {})}
    out = []
    for stage, keys in ROWS.items():
        data = {name: json.loads((d / stage / "metrics.json").read_text())
                for name, d in cols.items() if (d / stage / "metrics.json").exists()}
        if not data:
            continue
        if stage == "train_grasp":
            extra = sorted({k for m in data.values() for k in m if k.startswith("gsr_")}, key=lambda k: int(k[4:]))
            keys = keys[:4] + extra + keys[4:]
        out += [f"**{stage}**", "", "| metric | " + " | ".join(data) + " |", "|---" * (len(data) + 1) + "|"]
        out += [f"| {k} | " + " | ".join(_fmt(m.get(k, "")) for m in data.values()) + " |" for k in keys]
        out.append("")
    return "\n".join(out)


def main() -> None:
    reports = Path(sys.argv[1] if len(sys.argv) > 1 else "reports")
    # the non-equivariant twins' training stages write the same metrics under reports/twins/
    variants = {"twins": reports / "twins"} if (reports / "twins").is_dir() else {}
    print(summary(reports, variants))


if __name__ == "__main__":
    main()
