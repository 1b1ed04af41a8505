"""Pictures of the baselines' training: goal grasp success and push reward along the stages."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from epg.report.curves import moving_mean  # noqa: E402


def plot_baseline_curves(history: list[dict], png: str | Path, title: str, window: int = 50) -> None:
    """Goal grasp success (moving mean over ``window`` grasps) and push reward (over ``window`` pushes) against
    the action count, the stages shaded."""
    fig, (ax_g, ax_p) = plt.subplots(1, 2, figsize=(9, 3.2))
    if history:
        step = np.arange(1, len(history) + 1)
        for kind, ax, key, label in (("grasp", ax_g, "success", "goal grasp success"),
                                     ("push", ax_p, "reward", "push reward")):
            idx = np.array([i for i, h in enumerate(history) if h["kind"] == kind], int)
            if len(idx):
                ax.plot(step[idx], moving_mean([history[i][key] for i in idx], window), label=label)
            ax.plot(step, [h["epsilon"] for h in history], "k:", label="epsilon")
            ax.set_xlabel("action")
            ax.legend(fontsize=7)
        stages = [h["stage"] for h in history]
        for ax in (ax_g, ax_p):
            start = 0
            for i in range(1, len(stages) + 1):
                if i == len(stages) or stages[i] != stages[start]:
                    if "push" in stages[start]:
                        ax.axvspan(start + 1, i, color="0.92", lw=0)
                    start = i
    fig.suptitle(f"{title} (shaded: the push net learns)", fontsize=9)
    fig.tight_layout()
    fig.savefig(png, dpi=90)
    plt.close(fig)
