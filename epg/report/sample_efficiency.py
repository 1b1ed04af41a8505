"""The sample-efficiency study's page (``pipeline/study_report.py``): GraspNet, equivariant (C6) and twin, against the
number of training labels (the study's stages, ``epg.methods.epg.study_stages``, and the full store's
``train_grasp`` / ``train_grasp_twin``): validation AUC and closed-loop top-1 grasp success on test objects, with
Wilson intervals."""

from __future__ import annotations

import csv
from pathlib import Path

import matplotlib
import numpy as np

from epg.evaluation.stats import wilson
from epg.report.evaluation import percent as _pct

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

NETS = ("c6", "twin")
LABEL = {"c6": "C6 (EPG)", "twin": "twin + rotation augmentation"}


def study_points(metrics: dict[str, dict], sizes, full: dict[str, dict]) -> list[dict]:
    """One point per training size that has both nets' metrics, smallest first: ``{"labels", "c6": {...},
    "twin": {...}}``, each net's ``auc``, ``gsr``, ``ci`` (closed-loop Wilson 95 %), ``epoch_kept``. ``metrics``:
    {"study/<net>_<n>": metrics.json}; ``full``: the full store's {net: metrics.json} (its size is its
    ``train_labels``); a size the store could not provide (it trained on all of it) is the full store's point."""
    runs = [{net: metrics.get(f"study/{net}_{n}", {}) for net in NETS} for n in sizes] + [full]
    points, seen = [], set()
    for by_net in runs:
        if not all(by_net.get(net) for net in NETS):
            continue
        labels = by_net["c6"].get("train_labels")
        if not labels or labels in seen:  # a size the store could not provide trained on all of it: one point
            continue
        seen.add(labels)
        point = {"labels": labels}
        for net in NETS:
            m = by_net[net]
            k, total = m.get("successes"), m.get("grasps")
            point[net] = {"auc": m.get("val_auc"), "gsr": m.get("gsr"), "epoch_kept": m.get("epoch_kept"),
                          "ci": list(wilson(k, total)) if total else [None, None], "grasps": total}
        points.append(point)
    return sorted(points, key=lambda p: p["labels"])


def study_table(points: list[dict]) -> str:
    head = ("| training labels | C6 val AUC | C6 closed-loop GSR % [95 % CI] | twin val AUC | twin closed-loop GSR % "
            "[95 % CI] | epoch kept (C6 / twin) |\n|---|---|---|---|---|---|")
    lines = [head]
    for p in points:
        cells = [f"{p['labels']:,}"]
        for net in NETS:
            m = p[net]
            lo, hi = m["ci"]
            cells += ["-" if m["auc"] is None else f"{m['auc']:.3f}",
                      f"{_pct(m['gsr'])} [{_pct(lo)}, {_pct(hi)}] of {m['grasps']}"]
        cells.append(f"{p['c6']['epoch_kept']} / {p['twin']['epoch_kept']}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def twin_reach(points: list[dict]) -> str:
    """The study's question: at which size does the twin reach the closed-loop GSR that EPG reaches on the full
    store, if it does within the range (point estimates; the intervals are in the table)."""
    if not points:
        return "The study has no points in this run."
    target = points[-1]["c6"]["gsr"]
    reached = [p for p in points if p["twin"]["gsr"] is not None and target is not None and p["twin"]["gsr"] >= target]
    c6_same = [p for p in points if p["c6"]["gsr"] is not None and target is not None and p["c6"]["gsr"] >= target]
    c6_note = (f" The C6 net itself first reaches it at {c6_same[0]['labels']:,} labels." if c6_same else "")
    if reached:
        return (f"The twin reaches the closed-loop GSR of C6 GraspNet on the full store ({_pct(target)} %) at "
                f"{reached[0]['labels']:,} training labels (point estimates)." + c6_note)
    return (f"Within the range the twin does not reach the closed-loop GSR of C6 GraspNet on the full store "
            f"({_pct(target)} %): on the full store it gets {_pct(points[-1]['twin']['gsr'])} %." + c6_note)


def write_study_csv(points: list[dict], path: str | Path) -> None:
    """For `dvc plots show`: one row per size."""
    with Path(path).open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["labels", *(f"{net}_{k}" for net in NETS for k in ("auc", "gsr"))])
        for p in points:
            w.writerow([p["labels"], *(p[net][k] for net in NETS for k in ("auc", "gsr"))])


def plot_study(points: list[dict], png: str | Path) -> None:
    """Validation AUC and closed-loop GSR (with intervals) against the training labels, log axis."""
    fig, (ax_auc, ax_gsr) = plt.subplots(1, 2, figsize=(9, 3.4))
    x = np.array([p["labels"] for p in points], float)
    for net, marker in zip(NETS, ("o-", "s--"), strict=True):
        auc = [np.nan if p[net]["auc"] is None else p[net]["auc"] for p in points]
        ax_auc.plot(x, auc, marker, label=LABEL[net])
        gsr = np.array([np.nan if p[net]["gsr"] is None else p[net]["gsr"] for p in points])
        lo = np.array([np.nan if p[net]["ci"][0] is None else p[net]["ci"][0] for p in points])
        hi = np.array([np.nan if p[net]["ci"][1] is None else p[net]["ci"][1] for p in points])
        ax_gsr.errorbar(x, gsr, yerr=[gsr - lo, hi - gsr], fmt=marker, capsize=3, label=LABEL[net])
    for ax, name in ((ax_auc, "validation AUC"), (ax_gsr, "closed-loop top-1 GSR (95 % CI)")):
        ax.set_xscale("log")
        ax.set_xlabel("training labels (grasp trials)")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    ax_auc.legend()
    fig.suptitle("Sample efficiency: GraspNet, equivariant vs non-equivariant")
    fig.tight_layout()
    fig.savefig(png, dpi=90)
    plt.close(fig)
