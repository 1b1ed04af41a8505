"""From unit results to the tables' numbers: GSR, ME, DR with their counts and Wilson 95 % intervals, per
configuration and object count (or case), and the push gain (GSR with pushes minus without, on the same targets).
"""

from __future__ import annotations

import numpy as np

from epg.evaluation.stats import wilson


def _rate(k: int, n: int) -> dict:
    return {"rate": k / n if n else None, "ci95": list(wilson(k, n)), "count": k, "of": n}


def summarize(task: str, results: list[dict]) -> dict:
    """{config: {key: numbers}} for one task; keys are object counts (goal, clearing), cases (constrained) or
    layout kinds (layouts), as strings (JSON)."""
    groups: dict[str, dict[str, list[dict]]] = {}
    for r in results:
        groups.setdefault(r["config"], {}).setdefault(str(r["key"]), []).append(r)
    return {config: {key: SUMMARIES[task](rows) for key, rows in by_key.items()} for config, by_key in groups.items()}


def _goal(rows: list[dict]) -> dict:
    eps = [e for r in rows for e in r["episodes"]]
    k, n = sum(e["success"] for e in eps), len(eps)
    grasps, actions = sum(e["grasps"] for e in eps), sum(e["actions"] for e in eps)
    per_seed = {}
    for r in rows:
        per_seed.setdefault(r["seed"], []).extend(r["episodes"])
    return {"gsr": _rate(k, n), "me": _rate(grasps, actions), "targets": n, "successes": k,
            "lost": sum(e["lost"] for e in eps), "pushes": sum(e["pushes"] for e in eps), "grasps": grasps,
            "actions": actions, "rounds": len(rows),
            "gsr_per_seed": [float(np.mean([e["success"] for e in v])) if v else None
                             for _, v in sorted(per_seed.items())],
            "mean_pushes": sum(e["pushes"] for e in eps) / n if n else None}


def _clearing(rows: list[dict]) -> dict:
    tot = {k: sum(r[k] for r in rows) for k in ("objects", "removed", "grasps", "successes", "pushes", "fallen",
                                                "actions")}
    ends: dict[str, int] = {}
    for r in rows:
        ends[r["end"]] = ends.get(r["end"], 0) + 1
    return {"gsr": _rate(tot["successes"], tot["grasps"]), "dr": _rate(tot["removed"], tot["objects"]),
            "episodes": len(rows), **tot, "ends": ends}


def _constrained(rows: list[dict]) -> dict:
    k, n = sum(r["success"] for r in rows), len(rows)
    return {"success": _rate(k, n), "successes": k, "iterations": n,
            "pushes": sum(r["pushes"] for r in rows), "lost": sum(r["lost"] for r in rows),
            "successes_without_push": sum(r["success"] and r["pushes"] == 0 for r in rows)}


SUMMARIES = {"goal": _goal, "clearing": _clearing, "constrained": _constrained, "layouts": _constrained}


def newcombe(k1: int, n1: int, k2: int, n2: int) -> tuple[float, float]:
    """Newcombe's hybrid score 95 % interval of p1 - p2 from two Wilson intervals (for paired samples it is
    conservative: positive correlation narrows the true interval)."""
    p1, p2 = k1 / max(n1, 1), k2 / max(n2, 1)
    l1, u1 = wilson(k1, n1)
    l2, u2 = wilson(k2, n2)
    d = p1 - p2
    return float(d - np.hypot(p1 - l1, u2 - p2)), float(d + np.hypot(u1 - p1, p2 - l2))


def push_gain(results: list[dict], with_push: str = "epg", without: str = "epg_no_push") -> dict:
    """Per object count: GSR with pushes minus GSR without, its interval, and the paired counts (the same targets:
    same scenes, same masks): freed only with pushes / lost only with pushes, with the exact sign-test p-value."""
    from epg.evaluation.stats import paired_counts

    by = {}
    for r in results:
        if r["config"] in (with_push, without):
            for e in r["episodes"]:
                by.setdefault(r["key"], {}).setdefault((r["seed"], r["round"], e["object"]), {})[r["config"]] = \
                    e["success"]
    out = {}
    for n, pairs in sorted(by.items()):
        both = [v for v in pairs.values() if with_push in v and without in v]
        k1, k2, m = sum(v[with_push] for v in both), sum(v[without] for v in both), len(both)
        paired = paired_counts([{c: {"success": v[c]} for c in (with_push, without)} for v in both], with_push,
                               without)
        a, b, p = paired[f"{with_push}_only"], paired[f"{without}_only"], paired["sign_test_p"]
        out[str(n)] = {"gain": (k1 - k2) / m if m else None, "ci95": list(newcombe(k1, m, k2, m)), "targets": m,
                       "gsr_with": k1 / m if m else None, "gsr_without": k2 / m if m else None,
                       "only_with_push": a, "only_without_push": b, "sign_test_p": p}
    return out
