"""DVC stage `report`: reports/README.md, the generated report of a run: Tables I-III next to the paper's, the
push-gain chart, episode pictures, the step-1/2 training figures and the settings and times that produced them."""

from __future__ import annotations

import subprocess
from pathlib import Path

from epg.evaluation.results import push_gain
from epg.methods import all_rows, all_stages, main_row, metrics_folder, resolve, results_dir, stage_named
from epg.methods.epg import study_stages
from epg.report.evaluation import (
    push_gain_chart,
    push_gain_table,
    pushnet_check_table,
    table_one,
    table_one_counts,
    table_order,
    table_three,
    table_two,
    table_two_counts,
)
from epg.report.generalisation import (
    FAILURE_REASONS,
    GENERALISATION,
    HELD_OUT_SETS,
    heldout_failure_table,
    heldout_gain_table,
    heldout_table,
    layouts_kept_line,
    layouts_table,
)
from epg.report.push_budget import push_budget_chart, push_budget_table
from epg.report.training_notes import budget, tau_note
from pipeline.common import stage_parser
from pipeline.outputs import read_json


def _main_stages() -> tuple[str, ...]:
    """The collection and the main row's (EPG's) training stages: their metrics are always read."""
    return ("collect", *main_row().trained_by)


def _training_stages() -> dict[str, str]:
    """{reports folder: stage} of every other row's training stage (registry order)."""
    out = {}
    skip = {s.name for s in study_stages()} | set(_main_stages())  # the study's page is study_report's
    for stage in all_stages():
        if stage.name not in skip and stage.metrics:
            out[metrics_folder(stage)] = stage.name
    return out


def _merged(ev: dict, rows: dict, task: str) -> dict:
    """One task's summaries of every row (EPG's and the other methods'), in the paper's row order."""
    summary = dict(ev[task]["summary"])
    for by_task in rows.values():
        if task in by_task:
            summary.update(by_task[task]["summary"])
    return {"summary": {c: summary[c] for c in table_order(summary, all_rows())}}


def _gains(ev: dict, rows: dict) -> dict:
    """Every push-gain series whose rows were evaluated, paired on the same targets (same scenes and masks)."""
    units = list(ev["goal"]["units"]) + [u for by in rows.values() if "goal" in by for u in by["goal"]["units"]]
    configs = {u["config"] for u in units}
    pairs = {r.label: r.gain_pair for r in all_rows().values() if r.gain_pair}
    main = main_row().name
    pairs = dict(sorted(pairs.items(), key=lambda kv: kv[1][0] != main))  # the main row's series first
    return {label: push_gain(units, a, b) for label, (a, b) in pairs.items() if a in configs and b in configs}


def _load(path: Path) -> dict:
    return read_json(path, "run `dvc repro` (the report reads every stage's outputs)")


def _revision() -> str:
    """The commit, marked when the code or settings differ from it (the report must not claim a commit it is not)."""
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                             check=True).stdout.strip()
        dirty = subprocess.run(["git", "diff", "--quiet", "HEAD", "--", "epg", "pipeline", "dvc.yaml", "params.yaml"],
                               capture_output=True).returncode != 0
        return rev + (" with uncommitted changes" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _pictures(folder: Path, reports: Path, limit: int, config: str) -> str:
    pics = sorted(folder.glob(f"{config}_[0-9]*.png"))[:limit]
    return "\n".join(f"![{p.stem}]({p.relative_to(reports).as_posix()})" for p in pics) or "(none)"


def main(argv: list[str] | None = None) -> None:
    args = stage_parser(__doc__, reports="reports").parse_args(argv)
    reports = Path(args.reports)
    main = main_row()
    ev = {t: _load(reports / Path(results_dir(main, t)).relative_to("reports") / "results.json")
          for t in ("goal", "clearing", "constrained")}
    stage_metrics = {s: _load(reports / metrics_folder(stage_named(s)) / "metrics.json") for s in _main_stages()}
    # the other rows: each is its own stage; one not run (e.g. `python -m pipeline.report` after part of the
    # pipeline) is listed as missing rather than failing the report
    registry = all_rows()
    rows = {m: {t: _load(f) for t in r.tasks
                if (f := reports / Path(results_dir(r, t)).relative_to("reports") / "results.json").exists()}
            for m, r in registry.items() if not r.main}
    missing = [f"{m} ({t})" for m, r in registry.items() if not r.main for t in r.tasks if t not in rows[m]]
    row_stages = _training_stages()
    row_metrics = {s: _load(f) if (f := reports / s / "metrics.json").exists() else {} for s in row_stages}
    failed = frozenset(failed_rows(registry, row_metrics))
    # each task's own settings: a stage reruns on its own keys only, so the others' copies may be older
    es, push = ev["goal"]["settings"]["evaluate"], ev["goal"]["settings"]["push"]
    es_clear, es_con = ev["clearing"]["settings"]["evaluate"], ev["constrained"]["settings"]["evaluate"]
    counts = list(es["object_counts"])
    figures = reports / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    gains = _gains(ev, rows)
    if gains:
        push_gain_chart(gains, figures / "push_gain.png")
        (figures / "push_gain.csv").write_text("row,method,objects,gain,low,high\n" + "".join(
            f"{label} {n} obj.,{label},{n},{v['gain']},{v['ci95'][0]},{v['ci95'][1]}\n" for label, g in gains.items()
            for n, v in sorted(g.items(), key=lambda kv: int(kv[0]))))
    elif (figures / "push_gain.png").exists():
        (figures / "push_gain.png").unlink()
    budgets = _push_budgets(registry, reports)
    if not push_budget_chart(budgets, figures / "push_budget.png") and (figures / "push_budget.png").exists():
        (figures / "push_budget.png").unlink()
    profile = ev["goal"]["settings"]["profile"]
    walls = {"collect": stage_metrics["collect"].get("wall_s")}
    walls.update({f"{s} (training)": stage_metrics[s].get("train_wall_s") for s in _main_stages()[1:]})
    walls.update({f"evaluate_{t}": ev[t]["wall_s"] for t in ev})
    walls.update({f"{s} (training)": row_metrics[s].get("train_wall_s") for s in row_stages if row_metrics[s]})
    walls.update({f"evaluate {m} {t}": by[t]["wall_s"] for m, by in rows.items() for t in by})
    gen = _generalisation_results(reports)
    walls.update({f"evaluate {main.name} {name}": doc["wall_s"] for name, doc in gen.items() if name != "kept"})
    if "kept" in gen:
        walls["layouts"] = gen["kept"].get("wall_s")
    sm = stage_metrics
    # {reports folder: metrics} of every training stage, the main row's too (rows' notes and PushNet checks)
    every_metrics = {**row_metrics, **{metrics_folder(stage_named(s)): m for s, m in stage_metrics.items()}}
    g_stage, c_stage, p_stage = main.trained_by  # the main row's step 1 (GraspNet, CriticNet), step 2 (PushNet)
    pictures = {t: reports / Path(results_dir(main, t)).relative_to("reports") / "pictures" for t in ev}
    rounds = {n: max(1, round(es["targets_per_seed"] / n)) for n in counts}
    md = [
        "# EPG: results of this run",
        "",
        f"Generated by `dvc repro` (stage `report`, `pipeline/report.py`) at commit `{_revision()}`, profile "
        f"**{profile}**. Every number below comes from this run's stage outputs (`reports/*/metrics.json`, "
        f"`reports/evaluate/*/results.json`); the paper's numbers are quoted from its tables for comparison. "
        f"Intervals are Wilson 95 % score intervals (the paper gives none).",
        "",
        "## Settings and sizes",
        "",
        f"- Decision rule: grasp when CriticNet's score >= {_rule_threshold(ev['goal'])} or after `push.max` = "
        f"{push['max']} pushes; pushes start within `push.reach_m` = {push['reach_m']} m of the target.",
        f"- Clutter tasks: {es['seeds']} seed(s) x round({es['targets_per_seed']} / objects) rounds per object count "
        f"({', '.join(f'{n}: {r}' for n, r in rounds.items())}); objects: `{es['objects']}`; masks: "
        f"{', '.join(es['masks'])} (the first is the main row). Paper: 4 seeds x round(300 / objects).",
        f"- Clearing ends when the table is clear, after {es_clear['clearing_max_failures']} failed grasps in a row, "
        f"or after {es_clear['clearing_actions_per_object']} x objects actions; `push.max` caps the pushes between "
        f"two grasps.",
        f"- Constrained spaces: cases {es_con['constrained_cases']}, {es_con['constrained_iterations']} iterations "
        f"each (layout seeds 0-{max(es_con['constrained_iterations'] - 1, 0)}).",
        "- GSR pools the targets of all seeds (the paper averages per-seed GSRs; with equal rounds per seed the two "
        "differ only as the seeds' target counts do; per-seed values are in `results.json`).",
        "- Our main row uses the simulator's exact masks (the paper's EPG used SAM2 masks); the depth-only row is the "
        "imperfect-mask variant (it grasps at the same threshold, calibrated on exact masks). `push.tau` is our "
        "choice (the paper gives no value), read as a chance of success (`train_push`'s calibration, below).",
        f"- Training data: {sm['collect'].get('labels', '?')} grasp labels; GraspNet validation AUC "
        f"{sm[g_stage].get('val_auc', float('nan')):.3f} ({budget(sm[g_stage])}); CriticNet "
        f"validation AUC {sm[c_stage].get('val_auc', float('nan')):.3f} ({budget(sm[c_stage])}); "
        f"PushNet {sm[p_stage].get('steps', 0)} bandit steps." + tau_note(sm[p_stage]),
        "- Wall time per stage (s): " + ", ".join(f"{s} {w:.0f}" for s, w in walls.items() if w is not None)
        + f"; total {sum(w for w in walls.values() if w is not None) / 60:.1f} min (stage work only).",
        "- All settings: `params.yaml` at that commit; each evaluation's own copy is in "
        "`reports/evaluate/<task>/results.json` (`settings`).",
        "",
        "## Table I: goal-conditioned push-grasp in clutter (GSR and ME, %)",
        "",
        table_one(_merged(ev, rows, "goal"), counts, registry, failed),
        "",
        ("Rows not evaluated in this run: " + ", ".join(missing) + "." if missing else
         "Every row of the paper's table has our numbers."),
        "",
        "Counts behind our rows (a lost target, pushed out of view or hidden, is a failed attempt):",
        "",
        table_one_counts(_merged(ev, rows, "goal"), counts, registry, failed),
        "",
        _training_notes(registry, every_metrics),
        "",
        "## Push gain (the paper's Fig. `fig:diff`): GSR with pushes minus without",
        "",
    ]
    if gains:
        md += ["Same targets, same scenes, same masks: only the number of pushes allowed differs "
               f"({push['max']} vs 0). The interval is Newcombe's (conservative for these paired samples); the sign "
               "test counts targets freed only with pushes against those lost only with pushes. \"Wang (grasp) + "
               "EPG (push)\" is compared with Wang et al. 2022 without pushes, \"Wang (push) + EPG (grasp)\" with EPG "
               "without pushes: the same grasp module and threshold in each pair.", "",
               "![push gain](figures/push_gain.png)", ""]
        for label, g in gains.items():
            md += [f"**{label}**", "", push_gain_table(g), ""]
    else:
        md += ["(not computed: `push.max` is 0, so there is no run with pushes to compare)", ""]
    md += [
        "## PushNet against random pushes (`train_push`'s push-gain check)",
        "",
        "Held-out scenes of test objects, targets whose first imagined grasp fails; from the same state, up to "
        "`push.max` pushes by PushNet (its best candidate push) and by random candidate pushes, each until the "
        "imagined grasp succeeds; a push that moved nothing is not chosen again. A PushNet that frees no more "
        "targets than random pushes has not learned where to push. The same scenes for every row; the targets "
        "are those whose first imagined grasp fails under the row's own grasp module (for the PushNet trained "
        "against Wang's grasp module, Wang's).",
        "",
        pushnet_check_table(_push_checks(registry, every_metrics)),
        "",
        "The bandit learns the reward of *one* push, and up to `push.max` random pushes can free most of these "
        "targets, so the counts above can saturate. The same episodes by push budget k: the targets each pusher "
        "freed within its first k pushes (what the check of these nets with `push.max = k` would give on the same "
        "targets: an episode stops at its first success and the random pushes are drawn per target), paired on "
        "the same targets, and the pushes used. This analysis was added after the check saturated, so it is post "
        "hoc: the sign tests of one PushNet's budgets are one family and its verdicts read the Holm-adjusted p "
        "(the last budget is the check's own test, adjusted here as one of the family; the table above keeps the "
        "check's pre-set verdict). PushNets are not tested against each other.",
        "",
        push_budget_table(budgets),
        "",
        *(["![push budget](figures/push_budget.png)", ""] if (figures / "push_budget.png").exists() else []),
        "## Table II: clutter clearing (GSR and DR, %, without / with pushes)",
        "",
        table_two(_merged(ev, rows, "clearing"), list(es_clear["object_counts"]), registry, failed),
        "",
        table_two_counts(_merged(ev, rows, "clearing"), list(es_clear["object_counts"]), registry, failed),
        "",
        "DR's interval treats objects as independent; they come in a few episodes each (an early end loses many "
        "at once), so it is optimistic. What was tried on the current scene to no effect (a mask whose grasp failed "
        "and moved nothing, a push that moved nothing) is passed over until something moves.",
        "",
        "## Table III: constrained spaces (successful iterations / iterations)",
        "",
        "The paper ran these on a real robot with its own layouts; ours are the eight simulated layouts of "
        "`epg/sim/constrained.py`, where no grasp on the target succeeds before a push (checked by simulating "
        "every mask pixel x 18 orientations at layout seeds 0-2 in the tests). Rows with a border-occupancy gate "
        "(their codes' rule on arranged scenes, `epg/baselines/occupancy.py`) also push while the goal's border "
        "occupancy is above it: " + (", ".join(f"{r.label} {r.border_occupancy}" for r in registry.values()
                                               if r.border_occupancy is not None) or "none") + ".",
        "",
        table_three(_merged(ev, rows, "constrained"), list(es_con["constrained_cases"]), registry, failed),
        "",
        *_generalisation(reports, gen, ev, main, counts),
        "## Episodes",
        "",
        "Left: the scene with the target in red and the numbered pushes; right: after them, with the grasp "
        "(green: it lifted the target, red: it did not).",
        "",
        f"Goal-conditioned, {main.label}:", "", _pictures(pictures["goal"], reports, 4, main.name), "",
        f"Constrained spaces, {main.label}:", "", _pictures(pictures["constrained"], reports, 4, main.name), "",
        "Clutter clearing with pushes, start and end:", "",
        _pictures(pictures["clearing"], reports, 2, main.name), "",
        *_other_pictures(registry, reports),
        "The sample-efficiency study (GraspNet, C6 and twin, against its training labels) has its own page, "
        "[`study/README.md`](study/README.md), written by `dvc repro study_report` (a separate stage: this report "
        "does not wait for the study's trainings).", "",
        "## Training", "",
        " ".join(f"![{net}]({metrics_folder(stage_named(s))}/curve.png)"
                 for net, s in zip(("GraspNet", "CriticNet", "PushNet"), (g_stage, c_stage, p_stage), strict=True)),
        "",
        "The baselines (goal grasp success and push reward; shaded: the push net learns):", "",
        " ".join(f"![{r.label}]({metrics_folder(stage_named(r.trained_by[0]))}/curve.png)"
                 for r in registry.values() if r.gated), "",
    ]
    (reports / "README.md").write_text("\n".join(md) + "\n")
    print(f"[report] wrote {reports / 'README.md'}")


def _generalisation_results(reports: Path) -> dict:
    """The generalisation stages' results that exist: {set or "layouts": results.json, "kept": layouts.json}."""
    out = {}
    for name in (*HELD_OUT_SETS, "layouts"):
        f = reports / Path(GENERALISATION).relative_to("reports") / name / "results.json"
        if f.exists():
            out[name] = _load(f)
    if (f := reports / "layouts" / "layouts.json").exists():
        out["kept"] = _load(f)
    return out


def _generalisation(reports: Path, gen: dict, ev: dict, main, counts: list[int]) -> list[str]:
    """The report's generalisation section (``gen``: ``_generalisation_results``): held-out object families and
    generated constrained spaces."""
    md = ["## Generalisation: object families and constrained spaces the nets never saw", ""]
    sets = {"test": ev["goal"], **{n: gen[n] for n in HELD_OUT_SETS if n in gen}}
    if len(sets) > 1:
        md += [f"{main.label} on the goal task of Table I (same object counts, rounds and rule; "
               f"{ev['goal']['settings']['evaluate']['masks'][0]} masks) with other objects: the training library is "
               "pybullet_data's procedural `random_urdfs` plus boxes, cylinders and prisms; the *household* set is "
               "the everyday meshes pybullet_data also ships (mug, LEGO brick, duck, teddy, domino, bunny, torus, "
               "football, tray), the *everyday* set generated bottles, mugs with handles, L- and T-shapes, plates "
               "and flat tools (`epg/sim/everyday.py`; its test objects). Neither set is in the grasp store or the "
               "bandit's scenes. Pictures of one pile of each: `reports/objects/pictures/`.", "",
               heldout_table(sets, main.name, counts), "",
               "Push gain on each set, pooled over the object counts (the same targets with and without pushes):",
               "", heldout_gain_table(sets, counts), "",
               "Where the targets fail, pooled over the object counts: the grasps the rule took because the score "
               "reached its threshold, without a push and after pushes, how often they lifted the target (and the "
               "difference from the test split's rate, Newcombe's interval), the grasps the push limit forced, and "
               "the failures by reason (" + "; ".join(f"*{r}*: {d}" for r, d in FAILURE_REASONS.items()) + "). "
               "A score that keeps its meaning on new objects keeps the success rate of the grasps taken at its "
               "threshold:", "",
               heldout_failure_table(sets, main.name, counts), ""]
    else:
        md += ["(held-out object sets not evaluated in this run: `dvc repro evaluate_goal_household "
               "evaluate_goal_everyday`)", ""]
    if "layouts" in gen and "kept" in gen:
        md += ["Generated constrained spaces (`epg/sim/layouts.py`): a target walled in a grid, a corner, a corridor, "
               "by taller blocks or by cylinders, of random sizes and gaps; each kept only when simulation shows "
               "that no direct grasp on it succeeds (every mask pixel x 18 orientations) and some push makes one "
               "succeed, the check the eight cases pass. Kept / tried per kind: "
               + layouts_kept_line(gen["kept"]) + ". One try per layout; the eight cases have "
               f"{ev['constrained']['settings']['evaluate']['constrained_iterations']} layout seeds each.", "",
               layouts_table(ev["constrained"], gen["layouts"], (main.name, f"{main.name}_no_push")), "",
               " ".join(f"![{p.stem}](layouts/pictures/{p.name})"
                        for p in sorted((reports / "layouts" / "pictures").glob("*.png"))), ""]
    else:
        md += ["(generated constrained spaces not evaluated in this run: `dvc repro evaluate_layouts`)", ""]
    return md


def _training_notes(registry: dict, metrics: dict) -> str:
    """How the other rows were trained: each row's line (``Row.notes``), from its stages' metrics (``metrics``:
    {reports folder: metrics.json} of every training stage, the main row's too)."""
    by_stage = {s.name: metrics.get(metrics_folder(s), {}) for s in all_stages() if s.metrics}
    lines = ["How the other rows were trained (`epg/baselines/`, README \"Differences from the paper\"):", ""]
    lines += [resolve(r.notes)(r, by_stage) for r in registry.values() if r.notes and not r.main]
    return "\n".join(lines)


def _push_check_stages(registry: dict) -> dict:
    """{label: the stage that writes its push_gain.json} of every row's PushNet check (``Row.push_check``), the
    main row's first."""
    out = {}
    for r in sorted(registry.values(), key=lambda r: not r.main):
        if r.push_check:
            stages = (stage_named(s) for s in r.trained_by)
            stage = next((st for st in stages if any(f.endswith("/push_gain.json") for f in st.reports)), None)
            if stage is None:
                raise ValueError(f"row {r.name!r} has push_check={r.push_check!r} but none of its stages "
                                 f"{r.trained_by} writes push_gain.json")
            out[r.push_check] = stage
    return out


def _push_checks(registry: dict, metrics: dict) -> dict:
    """{label: metrics} of every row's PushNet check (``Row.push_check``), the main row's first."""
    return {label: metrics.get(metrics_folder(stage), {}) for label, stage in _push_check_stages(registry).items()}


def _push_budgets(registry: dict, reports: Path) -> dict:
    """{label: (push_gain.json, the check's push.max)} of every row's PushNet check; the limit comes from the
    settings.json its stage wrote beside push_gain.json (({}, 0) where the stage has not run: "not run")."""
    out = {}
    for label, stage in _push_check_stages(registry).items():
        path = reports / Path(next(f for f in stage.reports if f.endswith("/push_gain.json"))).relative_to("reports")
        if not path.exists():
            out[label] = ({}, 0)
            continue
        settings = path.parent / "settings.json"
        if not settings.exists():
            raise FileNotFoundError(f"{settings}: the settings of the stage that wrote {path} (its push.max) are "
                                    f"missing; run `dvc repro {stage.name}`")
        out[label] = (read_json(path, f"run `dvc repro {stage.name}`"),
                      int(read_json(settings, f"run `dvc repro {stage.name}`")["push"]["max"]))
    return out


def _other_pictures(registry: dict, reports: Path) -> list[str]:
    """The goal-task pictures of the rows that show some (``Row.pictures``), in the table's order."""
    shown = [r for r in registry.values() if r.pictures and not r.main]
    if not shown:
        return []
    labels = [r.label for r in shown]
    named = labels[0] if len(labels) == 1 else f"{', '.join(labels[:-1])} and {labels[-1]}"
    out = [f"Goal-conditioned, {named}:", ""]
    for r in shown:
        out += [_pictures(reports / Path(results_dir(r, "goal")).relative_to("reports") / "pictures", reports,
                          r.pictures, r.name), ""]
    return out


def _rule_threshold(results: dict) -> str:
    """The main row's grasp threshold as its evaluation used it (its first configuration's ``tau``), and
    ``push.tau``, the chance of success it was calibrated for."""
    configs, tau = results["settings"].get("configs") or [{}], results["settings"]["push"]["tau"]
    used = configs[0].get("tau")
    if used is None or abs(used - tau) < 1e-12:
        return f"`push.tau` = {tau}"
    return f"{used:.3f} (the score `train_push` calibrated to a `push.tau` = {tau} chance of success)"


def failed_rows(registry: dict, row_metrics: dict) -> set[str]:
    """Rows whose grasp module failed its learning gate (``Row.gated``), and the rows grasping with that net
    (``threshold_net``): shown as failed to train."""
    failed = {name for name, r in registry.items() if r.gated
              and row_metrics.get(metrics_folder(stage_named(r.trained_by[0])), {}).get("gate_passed") is False}
    return {name for name, row in registry.items() if name in failed or row.threshold_net in failed}


if __name__ == "__main__":
    main()
