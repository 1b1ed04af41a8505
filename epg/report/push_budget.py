"""The report's push-budget analysis of the PushNet checks: from ``train_push``'s check episodes
(``push_gain.json``), the targets PushNet's and random pushes freed within their first k pushes, for every budget k
up to the check's ``push.max``, paired on the same targets, with the sign test Holm-adjusted over the budgets.

Why: the bandit learns the reward of one push, and with ``push.max`` tries random pushes free most of the check's
targets, so the check's own count (k = ``push.max``) saturates; the budget at which the counts stop saturating is
where a PushNet that learned where to push shows. The analysis was added after the five-push check saturated, so
it is post hoc: the sign tests of one PushNet's budgets are one family and its verdicts read the Holm-adjusted
p-values, while the check's own pre-set test (k = ``push.max``, unadjusted) stays the check's verdict.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from epg.report.evaluation import ALPHA, _freed, _verdict  # noqa: E402


def holm(pvalues: list[float]) -> list[float]:
    """Holm's step-down adjustment of ``pvalues`` (one family of tests), in their order: each is at least the
    raw p-value, and "adjusted p < alpha" keeps the chance of any false call in the family under alpha."""
    m = len(pvalues)
    order = sorted(range(m), key=lambda i: pvalues[i])
    out, running = [0.0] * m, 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * pvalues[i]))
        out[i] = running
    return out


def budget_counts(gain: dict, budget: int) -> dict:
    """The targets PushNet's and random pushes freed within their first ``budget`` pushes, the targets only one of
    them freed so, the sign test on those, and the pushes each used within that budget.

    These are the counts the check of the same nets with ``push.max = budget`` gives on the same targets: an
    episode stops at its first imagined success, the random pusher draws from a generator seeded per target and
    pusher, what was futile depends only on the pushes so far, and the simulation is deterministic (checked by
    ``tests/evaluation/test_push_gain_tasks.py``)."""
    from epg.evaluation.stats import paired_counts

    def within(record: dict) -> dict:
        return {"success": bool(record["success"]) and len(record["pushes"]) <= budget}

    arms = ("pushnet", "random")
    cut = [{arm: within(e[arm]) for arm in arms} for e in gain["episodes"]]
    out = {arm: sum(e[arm]["success"] for e in cut) for arm in arms}
    out.update(paired_counts(cut, "pushnet", "random"))
    out.update({f"pushes_{arm}": sum(min(len(e[arm]["pushes"]), budget) for e in gain["episodes"]) for arm in arms})
    out["targets"], out["budget"] = len(gain["episodes"]), budget
    return out


def budget_curves(gain: dict, max_pushes: int) -> list[dict]:
    """``budget_counts`` at every budget 1..``max_pushes`` (the check's ``push.max``), with the sign tests'
    Holm-adjusted p-values over those budgets (``holm_p``)."""
    longest = max((len(e[arm]["pushes"]) for e in gain["episodes"] for arm in ("pushnet", "random")), default=0)
    if longest > max_pushes:
        raise ValueError(f"a push-gain episode has {longest} pushes, more than the check's push.max = {max_pushes}: "
                         f"the budgets must come from the settings of the stage that ran the check")
    rows = [budget_counts(gain, k) for k in range(1, max_pushes + 1)]
    for r, p in zip(rows, holm([r["sign_test_p"] for r in rows]), strict=True):
        r["holm_p"] = p
    return rows


def checked(g: dict, max_pushes: int) -> bool:
    """Whether a check ran with pushes and both pushers (not "not run", not ``push.max = 0``)."""
    return (bool(g.get("targets")) and bool(g.get("episodes")) and max_pushes >= 1
            and {"pushnet", "random"} <= set(g["episodes"][0]))


def push_budget_table(checks: dict[str, tuple[dict, int]]) -> str:
    """``{label: (push_gain.json, the check's push.max)}`` -> one row per PushNet and budget: targets freed within
    k pushes with Wilson 95 % intervals, the paired counts, the sign test and its Holm-adjusted p, the pushes used;
    "ahead" or "behind" only where the adjusted p < 0.05."""
    lines = ["| PushNet | push budget | targets | freed by PushNet | freed by random pushes | only by PushNet | "
             "only by random | sign test p | Holm-adjusted p | pushes used (PushNet / random) | PushNet vs random |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, (g, max_pushes) in checks.items():
        if not checked(g, max_pushes):
            lines.append(f"| {label} | - | - | - | - | - | - | - | - | - | not run |")
            continue
        for c in budget_curves(g, max_pushes):
            n = c["targets"]
            lines.append(f"| {label} | {c['budget']} | {n} | {_freed(c['pushnet'], n)} | {_freed(c['random'], n)} | "
                         f"{c['pushnet_only']} | {c['random_only']} | {c['sign_test_p']:.3g} | {c['holm_p']:.3g} | "
                         f"{c['pushes_pushnet']} / {c['pushes_random']} | "
                         f"{_verdict(c['pushnet'], c['random'], c['holm_p'])} |")
    return "\n".join(lines)


def push_budget_chart(checks: dict[str, tuple[dict, int]], png: str | Path) -> bool:
    """One panel per checked PushNet: the fraction of the check's targets freed within k pushes, PushNet against
    random pushes, Wilson 95 % intervals; a triangle up (PushNet ahead) or down (behind) where the Holm-adjusted
    sign test gives p < 0.05. Returns False, writing nothing, where no check ran."""
    import numpy as np

    from epg.evaluation.stats import wilson

    shown = {label: (g, m) for label, (g, m) in checks.items() if checked(g, m)}
    if not shown:
        return False
    fig, axes = plt.subplots(1, len(shown), figsize=(3.4 * len(shown), 3.2), squeeze=False)
    for ax, (label, (g, max_pushes)) in zip(axes[0], shown.items(), strict=True):
        curves = budget_curves(g, max_pushes)
        k = np.array([c["budget"] for c in curves])
        for arm, style in (("pushnet", "o-"), ("random", "s--")):
            rate = np.array([c[arm] / c["targets"] for c in curves])
            ci = np.array([wilson(c[arm], c["targets"]) for c in curves])
            ax.errorbar(k + (0.06 if arm == "random" else -0.06), 100 * rate,
                        yerr=[100 * (rate - ci[:, 0]), 100 * (ci[:, 1] - rate)], fmt=style, capsize=3,
                        label="PushNet" if arm == "pushnet" else "random pushes")
        for c in curves:
            if c["holm_p"] < ALPHA and c["pushnet"] != c["random"]:
                ax.plot(c["budget"], 110, "^" if c["pushnet"] > c["random"] else "v", color="black", ms=6)
        ax.set_xticks(k)
        ax.set_ylim(0, 116)
        ax.set_yticks(range(0, 101, 20))
        ax.set_xlabel("push budget")
        ax.set_title(textwrap.fill(f"{label} ({curves[0]['targets']} targets)", 40), fontsize=8)
    axes[0, 0].set_ylabel("targets freed (%)")
    axes[0, 0].legend(fontsize=7, loc="lower right")
    fig.suptitle("PushNet against random pushes by push budget (95 % CI; triangle: Holm-adjusted sign test "
                 f"p < {ALPHA:g}, up = PushNet ahead)", fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return True
