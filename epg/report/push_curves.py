"""Pictures of step 2: PushNet's bandit learning curves."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from epg.report.curves import moving_mean  # noqa: E402


def plot_push_curves(history: list[dict], png: str | Path, window: int = 50) -> None:
    """Step 2: reward, imagined success after the push, PushNet's Huber loss and CriticNet's MSE, moving averages
    over ``window`` steps, with epsilon."""
    import numpy as np

    if not history:  # push.max = 0: nothing was trained
        fig, ax = plt.subplots(figsize=(4, 1.5))
        ax.axis("off")
        ax.text(0.5, 0.5, "no bandit steps (push.max = 0)", ha="center", va="center")
        fig.savefig(png, dpi=90)
        plt.close(fig)
        return
    steps = np.array([h["step"] for h in history])

    def smooth(key: str) -> np.ndarray:
        return moving_mean([h[key] for h in history], window)

    fig, (ax_r, ax_l) = plt.subplots(1, 2, figsize=(9, 3.2))
    ax_r.plot(steps, smooth("reward"), label=f"reward ({window}-step mean)")
    ax_r.plot(steps, smooth("success_after"), label="imagined success after the push")
    ax_r.plot(steps, [h["epsilon"] for h in history], "k:", label="epsilon")
    ax_r.set_xlabel("step")
    ax_r.legend(fontsize=7)
    ax_l.plot(steps, smooth("push_loss"), label="PushNet Huber loss")
    ax_l.plot(steps, smooth("critic_mse"), label="CriticNet fine-tuning MSE")
    ax_l.set_xlabel("step")
    ax_l.legend(fontsize=7)
    fig.suptitle("PushNet bandit training")
    fig.tight_layout()
    fig.savefig(png, dpi=90)
    plt.close(fig)
