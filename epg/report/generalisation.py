"""The report's generalisation tables: Table I's goal task on object sets the nets never saw, beside the test
split, and the generated constrained spaces beside the eight hand-made cases (``pipeline.objects``,
``pipeline.layouts``, the ``evaluate_goal_<set>`` and ``evaluate_layouts`` stages)."""

from __future__ import annotations

from epg.evaluation.results import newcombe
from epg.evaluation.stats import wilson
from epg.report.evaluation import _pct

GENERALISATION = "reports/evaluate/generalisation"  # where the generalisation stages write their results
HELD_OUT_SETS = {"household": "data/objects/household", "everyday": "data/objects/everyday/test"}
"""The object sets no net was trained on (``pipeline.objects``): the goal task on each, beside Table I's test
split."""
SET_LABELS = {"test": "test split (Table I)", "household": "household meshes (held-out family)",
              "everyday": "generated everyday shapes (held-out family)"}


def _pooled(by: dict, counts: list[int], key: str = "gsr") -> tuple[int, int]:
    k = sum(by[str(n)][key]["count"] for n in counts if str(n) in by)
    m = sum(by[str(n)][key]["of"] for n in counts if str(n) in by)
    return k, m


def _rate(k: int, n: int) -> dict:
    return {"rate": k / n if n else None, "ci95": list(wilson(k, n)), "count": k, "of": n}


def _difference(k: int, n: int, k_base: int, n_base: int) -> str:
    """``k / n`` minus ``k_base / n_base`` in points, with Newcombe's 95 % interval (unpaired samples)."""
    lo, hi = newcombe(k, n, k_base, n_base)
    return f"{100 * (k / n - k_base / n_base):+.1f} [{100 * lo:+.0f}, {100 * hi:+.0f}]"


def heldout_table(sets: dict[str, dict], config: str, counts: list[int]) -> str:
    """GSR (%) per object count and pooled, of ``config`` on each object set ({set: goal results.json}), and
    the pooled GSR's difference from the test split's (Newcombe's interval; different scenes, so unpaired)."""
    head = "| objects | " + " | ".join(f"{n} obj. GSR" for n in counts) + " | all counts GSR | vs test split |"
    lines = [head, "|---|" + "---|" * (len(counts) + 2)]
    base = _pooled(sets["test"]["summary"][config], counts) if "test" in sets else None
    for name, doc in sets.items():
        by = doc["summary"].get(config, {})
        k, m = _pooled(by, counts)
        diff = "-"
        if base is not None and name != "test" and m and base[1]:
            diff = _difference(k, m, *base)
        cells = [_pct(by[str(n)]["gsr"]) if str(n) in by else "-" for n in counts]
        lines.append(f"| {SET_LABELS.get(name, name)} | " + " | ".join(cells) + f" | {_pct(_rate(k, m))} | {diff} |")
    return "\n".join(lines)


def heldout_gain_table(sets: dict[str, dict], counts: list[int]) -> str:
    """The push gain on each object set, pooled over the object counts: targets freed only with pushes / lost
    only with pushes (paired: the same targets with and without pushes)."""
    lines = ["| objects | GSR without pushes | GSR with | freed only with pushes | lost only with pushes |",
             "|---|---|---|---|---|"]
    for name, doc in sets.items():
        g = doc.get("push_gain")
        if not g:
            continue
        m = sum(v["targets"] for n, v in g.items() if int(n) in counts)
        w = sum(round(v["gsr_with"] * v["targets"]) for n, v in g.items() if int(n) in counts and v["targets"])
        wo = sum(round(v["gsr_without"] * v["targets"]) for n, v in g.items() if int(n) in counts and v["targets"])
        a = sum(v["only_with_push"] for n, v in g.items() if int(n) in counts)
        b = sum(v["only_without_push"] for n, v in g.items() if int(n) in counts)
        lines.append(f"| {SET_LABELS.get(name, name)} | {_pct(_rate(wo, m))} | {_pct(_rate(w, m))} | {a} | {b} |")
    return "\n".join(lines)


def _episodes(doc: dict, config: str, counts: list[int]) -> list[dict]:
    return [e for u in doc.get("units", []) if u["config"] == config and int(u["key"]) in counts
            for e in u["episodes"]]


FAILURE_REASONS = {"slipped": "the fingers closed on something, but no object rose half the lift while held by "
                              "both (dropped, or never lifted)",
                   "outside": "the grasp's footprint left the height map (failed before the gripper moved)",
                   "collision": "the fingers or palm would hit something on the way down",
                   "missed": "the fingers closed on nothing", "wrong_object": "another object was lifted",
                   "lost": "the target was pushed out of view or hidden", "empty": "nothing under the gripper"}
"""The simulator's reasons a grasp fails (``epg.sim.actions``) and the evaluation's ``lost``."""


def heldout_failure_table(sets: dict[str, dict], config: str, counts: list[int]) -> str:
    """Why targets fail on each object set ({set: goal results.json}), pooled over ``counts``: the grasps the
    rule took because the score reached its threshold, without a push and after pushes, how often each lifted the
    target (Wilson 95 %) and the difference from the test split's rate (Newcombe's interval; different scenes,
    so unpaired), the grasps forced by the push limit, and the failures by reason (``FAILURE_REASONS``)."""
    eps = {name: _episodes(doc, config, counts) for name, doc in sets.items()}

    def failed(es: list[dict], reason: str) -> int:
        return sum(1 for e in es if not e["success"] and (e.get("reason") or "other") == reason)

    reasons = sorted({e.get("reason") or "other" for es in eps.values() for e in es if not e["success"]},
                     key=lambda r: (-sum(failed(es, r) for es in eps.values()), r))
    groups = {"without a push": lambda e: e.get("decision") == "score >= tau" and not e["pushes"],
              "after pushes": lambda e: e.get("decision") == "score >= tau" and e["pushes"] > 0}
    lines = ["| objects | targets | " + " | ".join(f"grasped at the threshold {g}: lifted" for g in groups)
             + " | grasped at the push limit: lifted | " + " | ".join(f"failed: {r}" for r in reasons) + " |",
             "|---|---|" + "---|" * (len(groups) + 1 + len(reasons))]
    base = {g: [e for e in eps.get("test", []) if keep(e)] for g, keep in groups.items()}
    for name, es in eps.items():
        if not es:
            continue
        cells = []
        for g, keep in groups.items():
            taken = [e for e in es if keep(e)]
            k, n = sum(e["success"] for e in taken), len(taken)
            cell = f"{k}/{n} ({_pct(_rate(k, n))})"
            kb, nb = sum(e["success"] for e in base[g]), len(base[g])
            if name != "test" and n and nb:
                cell += f", {_difference(k, n, kb, nb)}"
            cells.append(cell)
        limit = [e for e in es if e.get("decision") == "push limit"]
        kl = sum(e["success"] for e in limit)
        cells.append(f"{kl}/{len(limit)} ({_pct(_rate(kl, len(limit)))})")
        lines.append(f"| {SET_LABELS.get(name, name)} | {len(es)} | " + " | ".join(cells) + " | "
                     + " | ".join(str(failed(es, r)) for r in reasons) + " |")
    return "\n".join(lines)


def layouts_table(constrained: dict, layouts: dict, configs: tuple[str, ...]) -> str:
    """Successes of each configuration on the eight cases (all pooled) and on each generated kind, with Wilson
    intervals, and the generated layouts pooled."""
    kinds = list(next(iter(layouts["summary"].values())).keys())
    head = ("| row | eight cases | " + " | ".join(f"generated: {k}" for k in kinds) + " | generated, all | "
            "vs eight cases |")
    lines = [head, "|---|---|" + "---|" * (len(kinds) + 2)]
    for config in configs:
        eight = constrained["summary"].get(config, {})
        gen = layouts["summary"].get(config, {})
        if not gen:
            continue
        k8, n8 = sum(v["successes"] for v in eight.values()), sum(v["iterations"] for v in eight.values())
        kg, ng = sum(v["successes"] for v in gen.values()), sum(v["iterations"] for v in gen.values())
        cells = [f"{gen[k]['successes']}/{gen[k]['iterations']}" if k in gen else "-" for k in kinds]
        diff = "-"
        if n8 and ng:
            diff = _difference(kg, ng, k8, n8)
        lines.append(f"| {config} | {k8}/{n8} ({_pct(_rate(k8, n8))}) | " + " | ".join(cells)
                     + f" | {kg}/{ng} ({_pct(_rate(kg, ng))}) | {diff} |")
    return "\n".join(lines)


def layouts_kept_line(doc: dict) -> str:
    """How many generated layouts of each kind were tried and kept, and why the others were dropped."""
    parts = []
    for kind, t in doc["per_kind"].items():
        why = ", ".join(f"{t[r]} {r.replace('_', ' ')}" for r in ("direct_grasp", "no_freeing_push", "off_table",
                                                                 "unsettled")
                        if t.get(r))
        parts.append(f"{kind} {t['kept']} of {t['tried']}" + (f" ({why})" if why else ""))
    return "; ".join(parts)
