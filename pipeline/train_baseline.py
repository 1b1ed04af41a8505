"""DVC stages `train_baseline_<method>`: Xu et al. 2021 or Wang et al. 2022 trained in our simulator on our training
objects (epg.baselines.train), with the baselines' budget of simulated actions."""

from __future__ import annotations

import csv
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch

from epg.baselines.factory import q_grasp_module
from epg.baselines.nets import BaselineNets
from epg.baselines.network import QNetSettings
from epg.baselines.settings import METHODS, BaselineSettings
from epg.baselines.train import BaselineTrainer
from epg.evaluation.gate_tasks import GateSetup, run_gate_tasks
from epg.execution import ExecutorSettings
from epg.report.baseline_curves import plot_baseline_curves
from epg.sim.config import SimSettings
from epg.sim.env import PushGraspSim
from epg.sim.masks import SimMasks
from epg.train.push_settings import PushSettings
from epg.train.seeding import seed_everything
from pipeline.common import finish, stage_parser, tracked
from pipeline.params import load_params, section


def main(argv: list[str] | None = None) -> None:
    ap = stage_parser(__doc__, out=None, reports=None, store="data/grasps.zarr")
    ap.add_argument("--method", required=True, choices=METHODS)
    ap.add_argument("--label", help="the row's name on its training curve (the registry's label; default: --method)")
    args = ap.parse_args(argv)
    out = Path(args.out or f"data/models/baselines/{args.method}.pt")
    reports = Path(args.reports or f"reports/baselines/{args.method}")
    params = load_params(args.params)
    sim_s = section(params, "sim", SimSettings)
    bs = section(params, "baselines", BaselineSettings)
    reach = section(params, "push", PushSettings).reach_m
    torch.set_num_threads(bs.threads)
    seed_everything(bs.seed)  # before the nets are built: their initial weights are seeded
    # Xu's nets read the goal mask; Wang's, as its code, do not (``baselines.wang_goal_input``: its mask variant)
    goal_input = args.method == "xu2021" or bs.wang_goal_input
    nets = BaselineNets(args.method, goal_input=goal_input, settings=QNetSettings(), precision=bs.precision)
    settings = {"method": args.method, "baselines": asdict(bs), "sim": asdict(sim_s), "reach_m": reach,
                "net": asdict(nets.settings), "goal_input": nets.goal_input}
    tags = {"profile": str(params.get("profile", "default")), "method": args.method}
    with tracked("train_baseline", settings, not args.no_mlflow, tags) as run, PushGraspSim(sim_s) as sim:
        def on_step(row: dict) -> None:
            if run is not None and len(history_rows) % 10 == 0:
                import mlflow

                mlflow.log_metrics({k: float(v) for k, v in row.items() if isinstance(v, float) and np.isfinite(v)},
                                   step=len(history_rows))

        warm = _warm_start(nets, args.store, bs, sim.space) if bs.warm_start_steps else {}
        history_rows: list[dict] = []
        trainer = BaselineTrainer(sim, nets, bs, sim_s.push_distance_m, reach, np.random.default_rng(bs.seed),
                                  SimMasks())
        history = trainer.run(lambda row: (history_rows.append(row), on_step(row)))
        # the gate's workers load the trained nets from a sibling file; the stage's output is written once gated, so
        # an interrupted run never leaves nets without their threshold
        gating = out.with_name(f"{out.name}.gating")
        try:
            nets.save(gating)
            gate, trials = _gate(sim_s, gating, bs, section(params, "executor", ExecutorSettings), args.method)
        finally:
            gating.unlink(missing_ok=True)
        nets.save(out, {"threshold": gate["threshold"], "gate": gate, "gate_trials": trials})
        reports.mkdir(parents=True, exist_ok=True)
        _write_curve(history, reports / "curve.csv")
        plot_baseline_curves(history, reports / "curve.png", args.label or args.method)
        finish(f"train_baseline {args.method}", run, {**warm, **_metrics(history), **gate}, reports, settings,
               artifacts=(out,))


def _gate(sim_s: SimSettings, checkpoint: Path, bs: BaselineSettings, ex: ExecutorSettings, method: str
          ) -> tuple[dict, list]:
    """The learning gate and the calibrated grasp threshold (``epg.baselines.gate``) on held-out training scenes
    drawn from their own random stream, the piles as tasks on the executor (``baselines.workers``; each worker
    loads the trained nets from ``checkpoint``): (metrics, the greedy trials as (Q, success))."""
    from epg.baselines.gate import MIN_ABOVE, MIN_MASK_PX, gate_metrics

    if not bs.gate_targets:
        return {"threshold": bs.grasp_q_threshold, "threshold_calibrated": False}, []
    seed = int(np.random.default_rng([bs.seed, 2]).integers(2**31))  # as run_gate draws it from this stream
    setup = GateSetup(sim_s, f"{q_grasp_module.__module__}:{q_grasp_module.__name__}",
                      (str(checkpoint.resolve()),), "sim", bs.gate_min_objects, bs.gate_max_objects, seed,
                      min_mask_px=MIN_MASK_PX)
    result = run_gate_tasks(setup, bs.gate_targets, bs.workers, ex, desc=f"gate {method}")
    m = gate_metrics(result, bs.calibration_success, bs.grasp_q_threshold)
    if not m["threshold_calibrated"]:
        how = "not calibrated: baselines.grasp_q_threshold"
    elif m["threshold_chance_reached"]:
        how = (f"fitted chance of success there {m['threshold_fitted_chance']:.2f}, {m['threshold_trials']} trials "
               f"at or above it")
    else:
        how = (f"no score reached a fitted chance of {bs.calibration_success}: the highest score with "
               f"{MIN_ABOVE} trials at or above it, chance {m['threshold_fitted_chance']:.2f}")
    if m.get("threshold_trials"):
        lo, hi = m["threshold_observed_ci"]
        how += (f"; {m['threshold_trials_succeeded']} of those {m['threshold_trials']} succeeded "
                f"[{lo:.2f}, {hi:.2f}]{' (under the chance asked for)' if m['threshold_observed_short'] else ''}")
    print(f"[train_baseline] gate on {m['gate_targets']} held-out training goals: greedy "
          f"{m['gate_greedy_success']:.3f} [{m['gate_greedy_ci'][0]:.3f}, {m['gate_greedy_ci'][1]:.3f}] vs random "
          f"{m['gate_random_success']:.3f} [{m['gate_random_ci'][0]:.3f}, {m['gate_random_ci'][1]:.3f}]: "
          f"{'passed' if m['gate_passed'] else 'FAILED (reported as failed to train)'}; grasp threshold "
          f"{m['threshold']:.3f} ({how})")
    return m, result.greedy


def _warm_start(nets: BaselineNets, store_path: str, bs: BaselineSettings, space) -> dict:
    """``baselines.warm_start_steps`` supervised steps of the grasp net on the store's trials of all scenes but
    every tenth, whose trials measure how well the net then ranks grasps (``warm_start_val_auc``, 0.5: chance).
    Its own random stream: the online stages draw as they would without it."""
    from epg.baselines.warm_start import GraspTrials, ranking_auc, warm_start_grasp
    from epg.data.store import GraspStore, StoreError

    try:
        store = GraspStore(store_path)
    except (FileNotFoundError, StoreError) as e:
        raise SystemExit(f"baselines.warm_start_steps = {bs.warm_start_steps} needs the grasp store: {e} "
                         f"(run `dvc repro collect`, or set baselines.warm_start_steps: 0)") from e
    trials = GraspTrials(store)
    scene = store.load("obs/scene")[trials.obs]
    val, train = np.flatnonzero(scene % 10 == 0), np.flatnonzero(scene % 10 != 0)
    rng = np.random.default_rng([bs.seed, 1])
    val = val[rng.permutation(len(val))[:1000]]  # whole images: the AUC to about +-0.02, 40 s on 2 cores
    before = ranking_auc(nets, trials, space, val)
    history = warm_start_grasp(nets, trials, space, bs.warm_start_steps, bs.warm_start_batch, bs.warm_start_lr,
                               bs.weight_decay, rng, among=train if len(train) else None,
                               crop_px=bs.warm_start_crop_px)
    after = ranking_auc(nets, trials, space, val)
    print(f"[train_baseline] warm start: {len(history)} steps on {len(train)} trials ({trials.dropped} outside the "
          f"image left out); held-out ranking AUC {before:.3f} -> {after:.3f} ({len(val)} trials)")
    tail = history[-max(1, len(history) // 10):]

    def finite(v: float) -> float | None:  # no AUC where the held-out trials hold one outcome only
        return v if np.isfinite(v) else None

    return {"warm_start_steps": len(history), "warm_start_val_auc_before": finite(before),
            "warm_start_val_auc": finite(after),
            "warm_start_loss_last_tenth": float(np.mean([h["loss"] for h in tail]))}


def _metrics(history: list[dict]) -> dict:
    def rate(rows: list[dict], key: str) -> float | None:
        v = [r[key] for r in rows if np.isfinite(r[key])]
        return float(np.mean(v)) if v else None

    grasps = [h for h in history if h["kind"] == "grasp"]
    pushes = [h for h in history if h["kind"] == "push"]
    q = len(grasps) // 4 or 1
    wall = history[-1]["wall_s"] if history else 0.0
    m = {"actions": len(history), "grasps": len(grasps), "pushes": len(pushes), "train_wall_s": wall,
         "actions_per_s": len(history) / wall if wall else 0.0,
         "goal_grasp_success_first_quarter": rate(grasps[:q], "success"),
         "goal_grasp_success_last_quarter": rate(grasps[-q:], "success"),
         "lift_rate_last_quarter": rate(grasps[-q:], "lifted_any"),  # any object (Wang grasps the peak of all Q)
         "push_reward_mean": rate(pushes, "reward")}
    for stage in ("grasp", "push", "alternate_grasp", "alternate_push"):
        m[f"goal_grasp_success_{stage}_stage"] = rate([g for g in grasps if g["stage"] == stage], "success")
    return m


def _write_curve(history: list[dict], path: Path) -> None:
    keys = ["step", "stage", "kind", "success", "lifted_any", "reward", "q", "loss", "epsilon", "explored", "wall_s"]
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        w.writerows({"step": i + 1, **h} for i, h in enumerate(history))


if __name__ == "__main__":
    main()
