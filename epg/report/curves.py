"""Pictures of training: learning curves from a stage's curve.csv, CriticNet's reliability diagram; the moving mean
that the step-2 and baseline curves smooth with."""

from __future__ import annotations

import csv
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def moving_mean(values, window: int) -> np.ndarray:
    """Trailing mean of the last ``window`` values at each index (fewer at the start), NaNs left out; NaN where the
    window holds no finite value."""
    v = np.asarray(values, dtype=float)
    out = np.full(len(v), np.nan)
    for i in range(len(v)):
        w = v[max(0, i - window + 1): i + 1]
        w = w[np.isfinite(w)]
        out[i] = w.mean() if len(w) else np.nan
    return out


def plot_curves(curve_csv: str | Path, png: str | Path, title: str, val_loss_key: str) -> None:
    """Training loss, the same loss on validation (``val_loss_key``), AUC and accuracy against the step."""
    rows = list(csv.DictReader(Path(curve_csv).open()))
    steps = [int(r["step"]) for r in rows]
    fig, (ax_loss, ax_val) = plt.subplots(1, 2, figsize=(9, 3.2))
    ax_loss.plot(steps, [float(r["train_loss"]) for r in rows], "o-", label="train loss (epoch mean)")
    ax_loss.plot(steps, [float(r[val_loss_key]) for r in rows], "s-", label=val_loss_key)
    ax_loss.set_xlabel("step")
    ax_loss.legend()
    for key in ("val_auc", "val_accuracy"):
        ax_val.plot(steps, [float(r[key]) for r in rows], "o-", label=key)
    ax_val.set_xlabel("step")
    ax_val.set_ylim(0.5, 1.0)
    ax_val.legend()
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(png, dpi=90)
    plt.close(fig)


def plot_reliability(table: list[dict], png: str | Path, title: str) -> None:
    """Observed success rate against predicted score, per score bin (the diagonal is perfect calibration)."""
    fig, ax = plt.subplots(figsize=(3.6, 3.4))
    ax.plot([0, 1], [0, 1], "k--", lw=1)
    ax.plot([b["predicted"] for b in table], [b["observed"] for b in table], "o-")
    for b in table:
        ax.annotate(str(b["count"]), (b["predicted"], b["observed"]), fontsize=6, xytext=(3, -8),
                    textcoords="offset points")
    ax.set_xlabel("CriticNet score")
    ax.set_ylabel("observed success rate")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(png, dpi=90)
    plt.close(fig)
