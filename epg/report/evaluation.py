"""The generated report: Tables I-III laid out like the paper's, the paper's numbers beside ours with Wilson 95 %
intervals, the push-gain chart, episode pictures and the settings that produced them."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def _registry() -> dict:
    from epg.methods import all_rows

    return all_rows()


def row_of(config: str, rows: dict):
    """The registry row a configuration belongs to (the longest name that owns it), or None."""
    owners = [r for r in rows.values() if r.owns(config)]
    return max(owners, key=lambda r: len(r.name)) if owners else None


def row_name(config: str, rows: dict, failed: frozenset = frozenset()) -> str:
    """A configuration's name in the tables: ours, in bold for the main row (EPG's); marked where its row failed to
    train (``failed``: row names whose baseline grasp net did not pass its learning gate)."""
    row = row_of(config, rows)
    if row is None:
        return config
    if row.name in failed:
        return f"ours: {row.config_label(config)} (**failed to train**: learning gate)"
    if config == row.name and row.mask_variants:  # the main row of a method evaluated with several mask sources
        return f"**ours: {row.label} (exact masks)**" if row.main else f"ours: {row.label} (exact masks)"
    return f"ours: {row.config_label(config)}"


def table_order(configs, rows: dict) -> list[str]:
    """Configurations in the paper's row order (``Row.order``); EPG's variants (rows with mask variants) right
    after it, the other rows' no-push references after every paper row."""
    def key(c: str):
        row = row_of(c, rows)
        if row is None:
            return (2, 0, c)
        variant = c != row.name
        rank = 0 if not variant else 1 if c == f"{row.name}_no_push" else 2
        return (int(variant and not row.mask_variants), row.order, rank, c)

    return sorted(configs, key=key)


def percent(v: float | None, digits: int = 1) -> str:
    """A fraction as a percentage without the sign; "-" for a missing value."""
    return "-" if v is None else f"{100 * v:.{digits}f}"


def _pct(r: dict | None, ci: bool = True) -> str:
    if r is None or r.get("rate") is None:
        return "-"
    s = f"{100 * r['rate']:.1f}"
    if ci:
        s += f" [{100 * r['ci95'][0]:.0f}, {100 * r['ci95'][1]:.0f}]"
    return s


def table_one(goal: dict, counts: list[int], rows: dict | None = None, failed: frozenset = frozenset()) -> str:
    rows = rows if rows is not None else _registry()
    head = "| method | " + " | ".join(f"{n} obj. GSR | {n} obj. ME" for n in counts) + " |"
    lines = [head, "|---|" + "---|---|" * len(counts)]
    for r in rows.values():
        if r.paper_table_i:
            cells = [f"{r.paper_table_i[n][0]:.1f} | {r.paper_table_i[n][1]:.1f}" if n in r.paper_table_i
                     else "- | -" for n in counts]
            lines.append(f"| paper: {r.paper_label} | " + " | ".join(cells) + " |")
    for config, by in goal["summary"].items():
        cells = []
        for n in counts:
            v = by.get(str(n))
            cells.append(f"{_pct(v['gsr'])} | {_pct(v['me'], False)}" if v else "- | -")
        lines.append(f"| {row_name(config, rows, failed)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def table_one_counts(goal: dict, counts: list[int], rows: dict | None = None, failed: frozenset = frozenset()) -> str:
    rows = rows if rows is not None else _registry()
    lines = ["| row | " + " | ".join(f"{n} obj." for n in counts) + " |", "|---|" + "---|" * len(counts)]
    for config, by in goal["summary"].items():
        cells = [(f"{v['successes']}/{v['targets']} grasped, {v['lost']} lost, {v['pushes']} pushes, "
                  f"{v['rounds']} rounds") if (v := by.get(str(n))) else "-" for n in counts]
        lines.append(f"| {row_name(config, rows, failed)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def table_two(clearing: dict, counts: list[int], rows: dict | None = None, failed: frozenset = frozenset()) -> str:
    rows = rows if rows is not None else _registry()
    head = "| method | " + " | ".join(f"{n} obj. GSR | {n} obj. DR" for n in counts) + " |"
    lines = [head, "|---|" + "---|---|" * len(counts)]
    for r in rows.values():
        p = r.paper_table_ii
        if p:
            cells = [f"{p[n][0][0]:.1f} / {p[n][0][1]:.1f} | {p[n][1][0]:.1f} / {p[n][1][1]:.1f}"
                     if n in p else "- | -" for n in counts]
            lines.append(f"| paper: {r.paper_label} | " + " | ".join(cells) + " |")
    s = clearing["summary"]
    for method in (r.name for r in rows.values() if "clearing" in r.tasks):
        without, with_ = s.get(f"{method}_no_push", {}), s.get(method, {})
        if not without and not with_:
            continue
        cells = []
        for n in counts:
            a, b = without.get(str(n)), with_.get(str(n))
            gsr = f"{_pct(a['gsr']) if a else '-'} / {_pct(b['gsr']) if b else '-'}"
            dr = f"{_pct(a['dr']) if a else '-'} / {_pct(b['dr']) if b else '-'}"
            cells.append(f"{gsr} | {dr}")
        lines.append(f"| {row_name(method, rows, failed)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def table_two_counts(clearing: dict, counts: list[int], rows: dict | None = None,
                     failed: frozenset = frozenset()) -> str:
    rows = rows if rows is not None else _registry()
    lines = ["| row | " + " | ".join(f"{n} obj." for n in counts) + " |", "|---|" + "---|" * len(counts)]
    for config, by in clearing["summary"].items():
        cells = [(f"{v['removed']}/{v['objects']} removed, {v['successes']}/{v['grasps']} grasps, {v['pushes']} "
                  f"pushes, {v['fallen']} off the table; ends: "
                  + ", ".join(f"{k} {c}" for k, c in sorted(v["ends"].items())))
                 if (v := by.get(str(n))) else "-" for n in counts]
        lines.append(f"| {row_name(config, rows, failed)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def table_three(constrained: dict, cases: list[int], rows: dict | None = None, failed: frozenset = frozenset()) -> str:
    rows = rows if rows is not None else _registry()
    lines = ["| method | " + " | ".join(f"case {c}" for c in cases) + " | total |", "|---|" + "---|" * (len(cases) + 1)]
    for r in rows.values():
        if r.paper_table_iii:
            p = r.paper_table_iii
            lines.append(f"| paper (real robot): {r.paper_label} | " + " | ".join(f"{p[c - 1]}/10" for c in cases)
                         + f" | {sum(p[c - 1] for c in cases)}/{10 * len(cases)} |")
    for config, by in constrained["summary"].items():
        cells = [f"{by[str(c)]['successes']}/{by[str(c)]['iterations']}" if str(c) in by else "-" for c in cases]
        k, n = sum(v["successes"] for v in by.values()), sum(v["iterations"] for v in by.values())
        lines.append(f"| {row_name(config, rows, failed)} (simulated) | " + " | ".join(cells) + f" | {k}/{n} |")
    return "\n".join(lines)


def push_gain_chart(gains: dict, png: str | Path) -> None:
    """Grouped bars, one group per object count, one bar per push module (``{label: gain}``): GSR with
    ``push.max`` pushes minus GSR without, with Newcombe 95 % intervals."""
    import numpy as np

    counts = sorted({n for g in gains.values() for n in g}, key=int)
    width = 0.8 / max(1, len(gains))
    fig, ax = plt.subplots(figsize=(6.4, 3.2))
    for i, (label, gain) in enumerate(gains.items()):
        g = [100 * ((gain.get(n) or {}).get("gain") or 0.0) for n in counts]
        lo = [g[j] - 100 * gain[n]["ci95"][0] if n in gain else 0 for j, n in enumerate(counts)]
        hi = [100 * gain[n]["ci95"][1] - g[j] if n in gain else 0 for j, n in enumerate(counts)]
        ax.bar(np.arange(len(counts)) + (i - (len(gains) - 1) / 2) * width, g, width, yerr=[lo, hi], capsize=3,
               label=label)
    ax.set_xticks(np.arange(len(counts)), [str(n) for n in counts])
    ax.axhline(0, color="black", lw=0.8)
    ax.set_xlabel("objects in the scene")
    ax.set_ylabel("GSR gain (points)")
    ax.set_title("GSR with pushes minus without (95 % CI)", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def push_gain_table(gain: dict) -> str:
    lines = ["| objects | GSR without | GSR with | gain [95 % CI] | freed only with pushes | lost only with pushes | "
             "sign test p |", "|---|---|---|---|---|---|---|"]
    for n in sorted(gain, key=int):
        v = gain[n]
        if not v["targets"]:
            lines.append(f"| {n} | - | - | - | 0 | 0 | - |")
            continue
        lines.append(f"| {n} | {100 * v['gsr_without']:.1f} | {100 * v['gsr_with']:.1f} | {100 * v['gain']:+.1f} "
                     f"[{100 * v['ci95'][0]:+.0f}, {100 * v['ci95'][1]:+.0f}] | {v['only_with_push']} | "
                     f"{v['only_without_push']} | {v['sign_test_p']:.3g} |")
    return "\n".join(lines)


def pushnet_check_table(checks: dict[str, dict]) -> str:
    """train_push's push-gain check of each PushNet (``{label: the stage's metrics}``): targets freed by PushNet's
    pushes and by random candidate pushes from the same states, Wilson 95 % intervals, the targets only one of
    them freed and the two-sided sign test on those; "ahead" or "behind" only where that test gives p < 0.05."""
    def freed(m: dict, arm: str) -> str:
        return _freed(m[f"eval_successes_{arm}"], m["eval_targets"])

    lines = ["| PushNet | bandit steps | targets | freed by PushNet | freed by random pushes | only by PushNet | "
             "only by random | sign test p | PushNet vs random |", "|---|---|---|---|---|---|---|---|---|"]
    for label, m in checks.items():
        if not m.get("eval_targets") or "eval_successes_pushnet" not in m:  # not run, or push.max = 0
            lines.append(f"| {label} | {m.get('steps', '-')} | - | - | - | - | - | - | not run |")
            continue
        a, b = m["eval_successes_pushnet"], m["eval_successes_random"]
        verdict = _verdict(a, b, m["eval_sign_test_p"])
        lines.append(f"| {label} | {m.get('steps', '-')} | {m['eval_targets']} | {freed(m, 'pushnet')} | "
                     f"{freed(m, 'random')} | {m['eval_pushnet_only']} | {m['eval_random_only']} | "
                     f"{m['eval_sign_test_p']:.3g} | {verdict} |")
    return "\n".join(lines)


def _freed(k: int, n: int) -> str:
    """``k`` of ``n`` targets freed, with the rate and its Wilson 95 % interval."""
    from epg.evaluation.stats import wilson

    lo, hi = wilson(k, n)
    return f"{k} ({100 * k / n:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}])"


ALPHA = 0.05  # the report's significance level: "ahead" / "behind" only where a test's p is under it


def _verdict(a: int, b: int, p: float, alpha: float = ALPHA) -> str:
    """PushNet against random pushes: ahead or behind only where the sign test says more than chance."""
    if p >= alpha or a == b:
        return "level"
    return "ahead" if a > b else "behind"
