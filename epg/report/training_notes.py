"""The report's lines on how each row was trained, from its training stages' metrics: step 1's budgets, the
baselines' actions, warm start and learning gate, the bandits' steps. A row names its line's function in the
registry (``Row.notes``): ``f(row, metrics)`` with ``metrics`` = {stage name: its metrics.json, {} if not run}."""

from __future__ import annotations

from epg.report.evaluation import percent


def budget(m: dict) -> str:
    """What a step-1 training used: the epoch kept (early stopping: the best; counted from 1, ``curve.csv`` counts
    from 0), whether validation levelled off before the cap, and the training's time."""
    if "epoch_kept" not in m:
        return "budget not recorded"
    if m.get("stopped_early"):
        ended = f"stopped early after {m['epochs_done']} of at most {m['epochs_cap']} epochs"
    elif m.get("patience"):
        ended = (f"ran the whole cap of {m['epochs_done']} epochs (validation still improving within the last "
                 f"{m['patience']})")
    else:
        ended = f"ran all {m['epochs_done']} epochs (no early stopping)"
    return (f"kept epoch {m['epoch_kept']} ({m['steps_kept']} of {m['steps_done']} steps), {ended}, "
            f"{m.get('train_wall_s', 0) / 60:.1f} min of training")


def auc(m: dict) -> str:
    return "-" if m.get("val_auc") is None else f"{m['val_auc']:.3f}"


def rate(v) -> str:
    return "-" if v is None else f"{percent(v, 0)} %"


def warm_start_note(m: dict) -> str:
    if not m.get("warm_start_steps"):
        return " No warm start."
    before, after = (m.get(k) if m.get(k) is not None else float("nan")
                     for k in ("warm_start_val_auc_before", "warm_start_val_auc"))
    return (f" Warm start: {m['warm_start_steps']} supervised steps on the grasp store, held-out ranking AUC "
            f"{before:.3f} -> {after:.3f}.")


def observed_note(m: dict) -> str:
    """How the greedy trials at or above the calibrated threshold did (``epg.evaluation.gate.gate_metrics``)."""
    n, k = m.get("threshold_trials"), m.get("threshold_trials_succeeded")
    if not n or k is None:
        return ""
    lo, hi = m["threshold_observed_ci"]
    short = (" **(wholly under the chance asked for: the trials contradict the fitted curve there)**"
             if m.get("threshold_observed_short") else "")
    return f"; of those {n} trials {k} succeeded ({rate(k / n)} [{100 * lo:.0f}, {100 * hi:.0f}]){short}"


def gate_note(m: dict) -> str:
    """The learning gate (``epg.baselines.gate``): greedy vs random grasps on held-out training scenes."""
    if "gate_passed" not in m:
        return " Learning gate: not run."
    g, r = m["gate_greedy_ci"], m["gate_random_ci"]
    verdict = "passed" if m["gate_passed"] else "**FAILED: this row is reported as failed to train**"
    if not m.get("threshold_calibrated"):
        threshold = f"grasp threshold {m['threshold']:.3f} (not calibrated: `baselines.grasp_q_threshold`)"
    elif m.get("threshold_chance_reached"):
        threshold = (f"calibrated grasp threshold: score >= {m['threshold']:.3f} (fitted chance of success there "
                     f"{rate(m.get('threshold_fitted_chance'))}; {m.get('threshold_trials')} of the greedy trials "
                     f"at or above it{observed_note(m)})")
    else:
        threshold = (f"no score reached the calibration's chance of success: grasp threshold score >= "
                     f"{m['threshold']:.3f}, the highest score with {m.get('threshold_min_trials', 10)} greedy trials "
                     f"at or above it (fitted chance {rate(m.get('threshold_fitted_chance'))} there"
                     f"{observed_note(m)})")
    return (f" Learning gate on {m['gate_targets']} goals of held-out training scenes: greedy grasps "
            f"{rate(m['gate_greedy_success'])} [{100 * g[0]:.0f}, {100 * g[1]:.0f}] vs random grasps on the goal's "
            f"mask {rate(m['gate_random_success'])} [{100 * r[0]:.0f}, {100 * r[1]:.0f}]: {verdict}; {threshold}.")


def tau_note(m: dict) -> str:
    """EPG's decision threshold as ``train_push`` calibrated it (``push.tau`` as the chance of success) and the
    same trials' learning gate (shown, not used to flag the row: EPG's rows are not ``Row.gated``)."""
    if "threshold" not in m:
        return " Grasp threshold: not recorded (a `train_push` before the calibration)."
    gate = ""
    if "gate_passed" in m:
        g, r = m["gate_greedy_ci"], m["gate_random_ci"]
        gate = (f" On {m['gate_targets']} goals of held-out training scenes its greedy grasps succeeded "
                f"{rate(m['gate_greedy_success'])} [{100 * g[0]:.0f}, {100 * g[1]:.0f}] vs random grasps on the "
                f"goal's mask {rate(m['gate_random_success'])} [{100 * r[0]:.0f}, {100 * r[1]:.0f}] "
                f"({'greedy ahead' if m['gate_passed'] else '**greedy not ahead**'}).")
    there = (f"fitted chance of success there {rate(m.get('threshold_fitted_chance'))}, "
             f"{m.get('threshold_trials')} trials at or above it{observed_note(m)}")
    if m.get("threshold_calibrated") and m.get("threshold_chance_reached"):
        return (f"{gate} Calibrated grasp threshold: CriticNet score >= {m['threshold']:.3f} ({there}; `push.tau` "
                f"{rate(m.get('tau'))} asked).")
    if m.get("threshold_calibrated"):
        return (f"{gate} No CriticNet score reached a fitted {rate(m.get('tau'))} chance: grasp threshold "
                f"{m['threshold']:.3f}, the highest score with {m.get('threshold_min_trials', 10)} trials at or "
                f"above it ({there}), as for the baselines.")
    if "gate_passed" not in m:
        return f" Grasp threshold: CriticNet score >= {m['threshold']:.3f} (`push.tau`; calibration off)."
    return (f"{gate} Too few trials to calibrate (under 10): grasp threshold `push.tau` = {m['threshold']:.3f} "
            "itself.")


def baseline_note(row, metrics: dict) -> str:
    """Xu's or Wang's: its online actions, warm start and learning gate (its one training stage)."""
    m = metrics.get(row.trained_by[0], {})
    if not m:
        return f"- {row.label}: not trained in this run."
    return (f"- {row.label}: {m.get('actions')} simulated actions ({m.get('grasps')} grasps, {m.get('pushes')} "
            f"pushes) in {m.get('train_wall_s', 0) / 60:.1f} min; goal grasp success in the last quarter of its "
            f"grasps {rate(m.get('goal_grasp_success_last_quarter'))} (any object lifted: "
            f"{rate(m.get('lift_rate_last_quarter'))})." + warm_start_note(m) + gate_note(m))


def mixed_push_note(row, metrics: dict) -> str:
    """Wang (grasp) + EPG (push): our bandit against Wang's grasp module (its last training stage)."""
    m = metrics.get(row.trained_by[-1], {})
    return (f"- {row.label}: our bandit, {m.get('steps')} steps against Wang's grasp module in "
            f"{m.get('train_wall_s', 0) / 60:.1f} min; rule: ours, on Wang's Q with Wang's calibrated threshold.")


def mixed_grasp_note(row, metrics: dict) -> str:
    """Wang (push) + EPG (grasp): nets trained by other rows' stages only."""
    return (f"- {row.label}: Wang's push net as trained above (against its own grasp net), our GraspNet and "
            "CriticNet, EPG's calibrated grasp threshold.")


def twin_note(row, metrics: dict) -> str:
    """The non-equivariant twins: GraspNet, CriticNet and PushNet stages, as EPG's."""
    tg, tc, tp = (metrics.get(s, {}) for s in row.trained_by)
    return (f"- Non-equivariant: the twins on the same data, budget cap and settings as EPG: GraspNet {budget(tg)}, "
            f"validation AUC {auc(tg)}; CriticNet {budget(tc)}, validation AUC {auc(tc)}; PushNet {tp.get('steps')} "
            f"bandit steps in {tp.get('train_wall_s', 0) / 60:.1f} min." + tau_note(tp))
