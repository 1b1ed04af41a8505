"""DVC stages `evaluate_goal`, `evaluate_clearing`, `evaluate_constrained`: one of the paper's simulated tasks
(Tables I-III) with the trained policy, over worker processes; results, metrics, episode pictures and one MLflow
run per configuration and object count (or case).

The generalisation stages run the same script: the goal task on object sets the nets never saw (``--objects``, a
folder written by ``pipeline.objects``), and the ``layouts`` task on generated constrained spaces (``--layouts``,
the kept layouts of ``pipeline.layouts``)."""

from __future__ import annotations

import time
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
from tqdm import tqdm

from epg.evaluation.results import push_gain, summarize
from epg.evaluation.settings import EvalSettings
from epg.evaluation.tasks import TASKS, Config, Models, run_units, task_units
from epg.execution import ExecutorSettings, resolved_workers
from epg.methods import Row, find, resolve, results_dir
from epg.models.checkpoint import critic_crop_px
from epg.sim.config import SimSettings
from epg.train.push_settings import PushSettings
from pipeline.common import stage_parser, tracked, write_json
from pipeline.params import load_params, section

RATES = {"goal": ("gsr", "me"), "clearing": ("gsr", "dr"), "constrained": ("success",),
         "layouts": ("success",)}  # each task's rates
ARRANGED = ("constrained", "layouts")  # tasks on arranged scenes: one target among placed objects


def configs_for(task: str, es: EvalSettings, ps: PushSettings, row: Row, tau: float,
                mask_variants: bool = True) -> list[Config]:
    """The configurations a task evaluates for a row: with ``push.max`` pushes (grasp threshold ``tau``, the
    row's own), without pushes where the row's ``no_push_tasks`` ask (the push-gain chart's reference, Table II's
    "without"), and (goal task) with each further mask source where the row has ``mask_variants`` (and
    ``mask_variants`` is not turned off). The layouts task follows the constrained task's rules."""
    as_task = "constrained" if task == "layouts" else task
    if as_task not in row.tasks:
        raise ValueError(f"method {row.name!r} is not evaluated on the {task} task (its tasks: {row.tasks})")
    # the baselines' codes gate their pushes by the goal's border occupancy on arranged scenes (Table III) only
    gate = row.border_occupancy if task in ARRANGED else None
    rows = [Config(row.name, es.masks[0], ps.max, tau, ps.reach_m, row.method, gate)]
    if ps.max > 0 and as_task in row.no_push_tasks:  # with push.max = 0 the two are the same policy
        rows.append(Config(f"{row.name}_no_push", es.masks[0], 0, tau, ps.reach_m, row.method))
    if task == "goal" and row.mask_variants and mask_variants:
        rows += [Config(f"{row.name}_{m}", m, ps.max, tau, ps.reach_m, row.method)
                 for m in es.masks[1:] if m != es.masks[0]]
    return rows


def config_record(config: Config) -> dict:
    """A configuration as ``results.json`` records it: its fields, the border-occupancy gate only where it is set."""
    d = asdict(config)
    if d["border_occupancy"] is None:
        del d["border_occupancy"]
    return d


def row_threshold(params: dict, row: Row, paths: dict[str, str]) -> float:
    """The row's grasp threshold: calibrated by its training, from the checkpoint of ``row.threshold_net``, or
    this run's params (``row.threshold``, e.g. push.tau; also for an EPG row whose CriticNet checkpoint holds no
    calibration)."""
    if row.threshold_net:
        import torch

        path = paths[row.threshold_net]
        ck = torch.load(path, map_location="cpu", weights_only=False)
        if row.threshold == "push.tau" and isinstance(ck, dict) and "threshold" not in ck:
            # EPG's rows: a CriticNet that train_push did not write (train_critic's, a user's) has no calibration;
            # the rule compares its score with push.tau itself, as the paper's does
            tau = section(params, "push", resolve(row.threshold_settings)).tau
            print(f"[evaluate] {path}: no calibrated threshold (not written by train_push): grasping at CriticNet "
                  f"score >= push.tau = {tau}")
            return tau
        if not isinstance(ck, dict) or not isinstance(ck.get("threshold"), (int, float)):
            raise ValueError(f"{path}: the {row.threshold_net} checkpoint holds no calibrated grasp threshold "
                             f"(key 'threshold'); rerun `dvc repro {' '.join(row.trained_by)}`")
        t = float(ck["threshold"])
        if not 0.0 <= t <= 1.0:
            raise ValueError(f"{path}: the {row.threshold_net} checkpoint's grasp threshold {t} is outside [0, 1] "
                             f"(the rule compares it with Q clipped to [0, 1]); rerun `dvc repro "
                             f"{' '.join(row.trained_by)}`")
        return t
    name, key = row.threshold.split(".")
    return getattr(section(params, name, resolve(row.threshold_settings)), key)


def read_layouts(path: str) -> list[tuple[str, int]]:
    """The kept layouts of ``pipeline.layouts`` as (kind, seed) pairs; a missing or malformed file is named."""
    import json

    from epg.sim.layouts import KINDS

    f = Path(path)
    if not f.is_file():
        raise SystemExit(f"--layouts {path}: no such file; run `dvc repro layouts`")
    try:
        kept = json.loads(f.read_text())["kept"]
        pairs = [(str(k["kind"]), int(k["seed"])) for k in kept]
    except (ValueError, KeyError, TypeError) as e:
        raise SystemExit(f"--layouts {path}: not a layouts file of pipeline.layouts ('kept': [{{kind, seed}}]): "
                         f"{e!r}") from None
    bad = sorted({k for k, _ in pairs} - set(KINDS))
    if bad or not pairs:
        raise SystemExit(f"--layouts {path}: " + (f"unknown kinds {bad} (known: {KINDS})" if bad else
                                                   "keeps no layout"))
    return pairs


def net_paths(row: Row, items: list[str]) -> dict[str, str]:
    """{role: checkpoint path} of the row's nets: the registry's paths, with ``--net ROLE=PATH`` overrides."""
    paths = {n.role: n.path for n in row.nets}
    for item in items:
        role, sep, path = item.partition("=")
        if not sep:
            raise SystemExit(f"--net {item!r}: expected ROLE=PATH, e.g. graspnet=data/models/graspnet.pt")
        if role not in paths:
            raise SystemExit(f"--net {item!r}: row {row.name!r} has no net {role!r}; its nets: {sorted(paths)}")
        paths[role] = path
    for role, path in paths.items():
        if not Path(path).exists():
            stage = " or ".join(row.trained_by) or "the stage that writes it"
            raise FileNotFoundError(f"{path}: no {role} checkpoint for row {row.name!r}; run `dvc repro {stage}`")
    return paths


def main(argv: list[str] | None = None) -> None:
    ap = stage_parser(__doc__, out=None)
    ap.add_argument("--task", required=True, choices=TASKS)
    ap.add_argument("--method", default="epg", help="the table row to evaluate (a row of epg.methods)")
    ap.add_argument("--net", action="append", default=[], metavar="ROLE=PATH",
                    help="another checkpoint for one of the row's nets (default: the registry's paths)")
    ap.add_argument("--workers", type=int, default=None, help="override evaluate.workers (results do not change)")
    ap.add_argument("--objects", default=None, metavar="SET",
                    help="the clutter's object set instead of evaluate.objects: test, train or a folder of meshes")
    ap.add_argument("--layouts", default=None, metavar="FILE",
                    help="layouts task: the kept layouts (layouts.json of pipeline.layouts)")
    ap.add_argument("--no-mask-variants", action="store_true",
                    help="goal task: only the first of evaluate.masks (no further mask-source rows)")
    args = ap.parse_args(argv)
    if (args.task == "layouts") != (args.layouts is not None):
        raise SystemExit("--layouts FILE goes with --task layouts, and the layouts task needs it")
    row = find(args.method)
    out = Path(args.out or results_dir(row, args.task))
    params = load_params(args.params)
    sim_s = section(params, "sim", SimSettings)
    ps = section(params, "push", PushSettings)
    es = section(params, "evaluate", EvalSettings)
    if args.objects is not None:
        try:
            es = replace(es, objects=args.objects).validate()
        except ValueError as e:
            raise SystemExit(f"--objects {args.objects!r}: {e}") from None
    layouts = read_layouts(args.layouts) if args.layouts else None
    paths = net_paths(row, args.net)
    # the crop CriticNet was trained on, from its checkpoint (rows without CriticNet score with their own nets)
    crop = critic_crop_px(paths["criticnet"]) if "criticnet" in paths else 0
    loaders = {n.role: n.loader for n in row.nets}
    # every net of the row by (role, path, its registry loader); Models' graspnet/criticnet/pushnet slots are for
    # callers that load EPG's three checkpoints directly
    models = Models(None, None, None, crop, tuple((r, p, loaders[r]) for r, p in paths.items()))
    configs = configs_for(args.task, es, ps, row, row_threshold(params, row, paths), not args.no_mask_variants)
    units = task_units(args.task, configs, es, layouts)
    ex = section(params, "executor", ExecutorSettings)
    workers = args.workers if args.workers is not None else es.workers  # 0: every core (or Ray cluster CPU)
    print(f"[evaluate {args.task}] {len(units)} units ({', '.join(c.name for c in configs)}) on "
          f"{resolved_workers(workers, ex) or 'all the Ray cluster'}'s {ex.kind} workers")
    t0 = time.time()
    results = list(tqdm(run_units(units, sim_s, models, es, workers, ex), total=len(units), unit="round",
                        desc=f"evaluate {args.task}", dynamic_ncols=True))
    wall = time.time() - t0
    traces = [(r["config"], r["key"], e["trace"]) for r in results for e in
              (r.get("episodes") or [r]) if "trace" in e]
    for r in results:
        for e in r.get("episodes") or [r]:
            e.pop("trace", None)
    summary = summarize(args.task, results)
    settings = {"method": args.method, "evaluate": asdict(es),
                "push": {"max": ps.max, "tau": ps.tau, "reach_m": ps.reach_m},
                "sim": asdict(sim_s), "critic_crop_px": crop, "configs": [config_record(c) for c in configs],
                "profile": str(params.get("profile", "default")), "workers": resolved_workers(workers, ex),
                "executor": ex.kind}
    doc = {"task": args.task, "summary": summary, "settings": settings, "wall_s": wall, "units": results}
    if args.task == "goal" and any(c.name == f"{args.method}_no_push" for c in configs):
        doc["push_gain"] = push_gain(results, args.method, f"{args.method}_no_push")
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "results.json", doc)
    metrics = _metrics(args.task, summary, doc.get("push_gain"), wall)
    write_json(out / "metrics.json", metrics)
    _write_table(args.task, summary, out / "table.csv")
    _pictures(traces, sim_s, out / "pictures", es.pictures, row)
    if not args.no_mlflow:
        _log_runs(args.task, summary, settings, params)
    print(f"[evaluate {args.task}] {wall:.0f} s, {metrics['episodes_per_s']:.2f} episodes/s; " + "; ".join(
        f"{c}: " + ", ".join(f"{k}={_headline(args.task, v)}" for k, v in by.items()) for c, by in summary.items()))


def _headline(task: str, v: dict) -> str:
    def f(rate: dict) -> str:
        return "-" if rate["rate"] is None else f"{rate['rate']:.3f}"

    if task == "goal":
        return f"GSR {f(v['gsr'])} ME {f(v['me'])}"
    if task == "clearing":
        return f"GSR {f(v['gsr'])} DR {f(v['dr'])}"
    return f"{v['successes']}/{v['iterations']}"


EPISODES = {"goal": "targets", "clearing": "episodes", "constrained": "iterations", "layouts": "iterations"}
"""What one episode of each task is, as its summary counts them: a target, a clearing scene, an iteration."""


def _metrics(task: str, summary: dict, gain: dict | None, wall: float) -> dict:
    """Nested metrics for `dvc metrics show` / `dvc exp show`: {config: {key: {gsr, me | dr | success}}}, and the
    task's throughput: its episodes (goal: one per target; clearing: one per scene; constrained: one per
    iteration) over its wall time (``episodes_per_s``, like ``wall_s`` a property of the run, not of its result)."""
    keys = RATES[task]
    episodes = sum(v[EPISODES[task]] for by in summary.values() for v in by.values())
    m: dict = {"wall_s": wall, "episodes_per_s": episodes / max(wall, 1e-9)}
    for config, by in summary.items():
        m[config] = {key: {k: v[k]["rate"] for k in keys} for key, v in by.items()}
        if task in ARRANGED:
            m[config]["total"] = sum(v["successes"] for v in by.values())
    if gain:
        m["push_gain"] = {k: v["gain"] for k, v in gain.items()}
    return m


def _write_table(task: str, summary: dict, path: Path) -> None:
    """Long-format rows, one per configuration and object count (or case): for a spreadsheet or pandas."""
    cols = RATES[task]
    lines = ["config,key," + ",".join(cols)]
    for config, by in summary.items():
        for key, v in by.items():
            lines.append(f"{config},{key}," + ",".join(f"{v[c]['rate']}" for c in cols))
    path.write_text("\n".join(lines) + "\n")


def _pictures(traces: list, sim_s: SimSettings, folder: Path, per_config: int, row: Row) -> None:
    from epg.report.draw import save_png
    from epg.report.episodes import episode_pair

    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.glob("*.png"):
        old.unlink()
    count: dict[str, int] = {}
    for config, key, tr in traces:
        i = count[config] = count.get(config, 0) + 1
        if i > per_config:
            continue
        if "pushes" not in tr:  # clearing: the scene at the start and at the end of the episode
            save_png(folder / f"{config}_{i}.png", _clearing_pair(tr, f"{row.config_label(config)}, {key} objects"))
            continue
        img = episode_pair(sim_s.action_space, tr["start"], tr["pushes"], tr["end"], tr.get("grasp"),
                           tr.get("success", False), sim_s.push_distance_m, f"{row.config_label(config)}, {key}")
        save_png(folder / f"{config}_{i}.png", img)


def _clearing_pair(tr: dict, title: str) -> np.ndarray:
    import cv2

    from epg.report.draw import render_scene

    imgs = []
    for name, h in (("start", tr["start"]), ("end", tr["end"])):
        img = render_scene(h, None, 4)
        text = f"{title}: start" if name == "start" else f"end ({tr['end_reason']}): {tr['removed']} removed"
        cv2.putText(img, text, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.42,
                    (255, 255, 255), 1, cv2.LINE_AA)
        imgs.append(img)
    return np.concatenate([imgs[0], np.full((imgs[0].shape[0], 6, 3), 255, np.uint8), imgs[1]], axis=1)


def _log_runs(task: str, summary: dict, settings: dict, params: dict) -> None:
    """One MLflow run per configuration x object count (or case), tagged like the training runs."""
    import mlflow

    for config, by in summary.items():
        c = next(c for c in settings["configs"] if c["name"] == config)
        for key, v in by.items():
            tags = {"profile": settings["profile"], "task": task, "method": settings["method"], "config": config,
                    "masks": c["masks"], "max_pushes": str(c["max_pushes"]),
                    "object_set": str(settings["evaluate"]["objects"]),  # test, or a held-out folder
                    ("case" if task in ARRANGED else "objects"): key}
            with tracked(f"evaluate_{task}", settings, True, tags):
                mlflow.set_tag("mlflow.runName", f"evaluate_{task}:{config}:{key}")
                flat = {}
                for name, val in v.items():
                    if isinstance(val, dict) and "rate" in val:
                        flat[name.upper()] = val["rate"]
                        flat[f"{name}_count"], flat[f"{name}_of"] = val["count"], val["of"]
                    elif isinstance(val, (int, float)) and not isinstance(val, bool):
                        flat[name] = val
                mlflow.log_metrics({k: float(x) for k, x in flat.items() if x is not None and np.isfinite(x)})


if __name__ == "__main__":
    main()
