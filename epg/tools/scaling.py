"""Scaling figures on this machine and a projection of the paper profile's cost (README: "Running the paper
profile on a cluster").

    python -m epg.tools.scaling                 # about 10 minutes on 2 cores; writes reports/scaling/

1. Collection labels/s with the local pool and with Ray at 1 and 2 workers, in one run (default collect settings,
   ``--scenes`` scenes each; the Ray start is timed apart). The four stores must be identical: it is checked.
2. Per-task costs, measured here on one core (or the stated threads):
   - a collection scene at the paper's collect settings (labels per core-second; the paper profile's label count
     is its scenes x observations x grasps per mask x the default store's masks per observation);
   - a GraspNet and a CriticNet training step at the paper's batch and image sizes (``epg.bench.device``);
   - ``train_push`` steps/s at the paper's batch sizes (the real stage, ``--push-steps`` steps, no push-gain check);
   - evaluation core-seconds per episode of every row and task, from the default run's own results
     (``reports/evaluate/**/results.json``: wall time, workers, episodes).
3. The projection: those costs times the paper profile's counts (pipeline/conf/profile/paper.yaml), as core-hours
   and as wall time on ``--cores`` cores with the training on one device whose step time is given by
   ``--gpu-step-ratio`` (GPU step time / CPU step time; no GPU was measured unless you pass one measured with
   ``python -m epg.bench.device``). Simulation scales with cores (collection and evaluation are independent tasks);
   training does not (one device).
"""

from __future__ import annotations

import argparse
import dataclasses
import glob
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from epg.data.collect import CollectSettings
from epg.execution import ExecutorSettings, start_ray
from epg.settings import from_mapping
from epg.sim.config import SimSettings
from epg.tools.compose import compose


def section(params: dict, name: str, cls):
    """A typed section of composed params (errors name the section)."""
    return from_mapping(cls, params.get(name, {}), f"composed params: {name}")


def _collect(path: Path, sim_s: SimSettings, cs: CollectSettings, ex: ExecutorSettings) -> tuple[int, float]:
    from epg.bench.collect import collect_once
    from epg.data.store import GraspStore

    wall = collect_once(path, cs, sim_s, ex)
    return GraspStore(path).n_grasps, wall


def _digest(path: Path) -> str:
    import hashlib

    import zarr

    g, h = zarr.open_group(str(path), mode="r"), hashlib.sha256()
    for group in ("obs", "grasp"):
        for name, arr in sorted(g[group].arrays()):
            h.update(name.encode() + np.ascontiguousarray(arr[:]).tobytes())
    return h.hexdigest()[:16]


def collection_scaling(params: dict, scenes: int, tmp: Path) -> dict:
    """Pool and Ray at 1 and 2 workers. Ray is timed cold (its worker processes start and import the project
    inside the run, as in a stage) and warm (a second run on the same Ray: what a long run sees per task)."""
    import ray

    sim_s = section(params, "sim", SimSettings)
    rows, digests = [], set()
    for kind in ("pool", "ray"):
        for workers in (1, 2):
            cs = dataclasses.replace(section(params, "collect", CollectSettings), n_scenes=scenes, workers=workers)
            ex = ExecutorSettings(kind=kind)
            start_s = 0.0
            if kind == "ray":
                t0 = time.perf_counter()
                start_ray(ex, workers)
                start_s = time.perf_counter() - t0
            try:
                for warm in ((False, True) if kind == "ray" else (False,)):
                    path = tmp / f"{kind}{workers}{'w' if warm else ''}.zarr"
                    labels, wall = _collect(path, sim_s, cs, ex)
                    digests.add(_digest(path))
                    rows.append({"executor": kind, "workers": workers, "warm": warm, "labels": labels,
                                 "wall_s": wall, "labels_per_s": labels / wall, "ray_start_s": start_s})
                    print(f"[scaling] collect {kind:4s} x{workers}{' (warm)' if warm else ''}: {labels} labels in "
                          f"{wall:.1f} s = {labels / wall:.1f} labels/s")
            finally:
                if kind == "ray":
                    ray.shutdown()
    if len(digests) != 1:
        raise RuntimeError(f"the stores differ ({digests}): the executors do not give the same data")
    rate = {(r["executor"], r["workers"], r["warm"]): r["labels_per_s"] for r in rows}
    return {"scenes": scenes, "runs": rows, "identical_stores": True,
            "speedup_2_workers": {"pool": rate[("pool", 2, False)] / rate[("pool", 1, False)],
                                  "ray": rate[("ray", 2, True)] / rate[("ray", 1, True)]},
            "ray_over_pool_cold": {str(w): rate[("ray", w, False)] / rate[("pool", w, False)] for w in (1, 2)},
            "ray_over_pool_warm": {str(w): rate[("ray", w, True)] / rate[("pool", w, False)] for w in (1, 2)}}


def paper_scene(paper: dict, scenes: int, tmp: Path) -> dict:
    sim_s = section(paper, "sim", SimSettings)
    cs = dataclasses.replace(section(paper, "collect", CollectSettings), n_scenes=scenes, workers=1)
    labels, wall = _collect(tmp / "paper_scene.zarr", sim_s, cs, ExecutorSettings())
    print(f"[scaling] {scenes} paper-profile collection scenes: {labels} labels in {wall:.1f} s on one core")
    return {"scenes": scenes, "labels": labels, "wall_s": wall, "labels_per_core_s": labels / wall}


def train_steps(paper: dict, threads: int) -> dict:
    import torch

    from epg.bench.device import critic_step_s, train_step_s

    torch.set_num_threads(threads)
    size = int(paper["sim"]["image_size"])
    g, c = paper["train_grasp"], paper["train_critic"]
    out = {"threads": threads,
           "graspnet_step_s": train_step_s(torch.device("cpu"), size, int(g["batch_size"]), 3),
           "criticnet_step_s": critic_step_s(torch.device("cpu"), size, int(c["batch_size"]), 3)}
    print(f"[scaling] CPU ({threads} threads) step: GraspNet batch {g['batch_size']} x {size} px "
          f"{out['graspnet_step_s']:.2f} s, CriticNet batch {c['batch_size']} {out['criticnet_step_s']:.2f} s")
    return out


def push_steps(paper: dict, default: dict, steps: int, threads: int, tmp: Path) -> dict:
    """The real train_push stage, at the paper's push batch sizes, for ``steps`` steps on the default checkpoints
    (``threads`` torch threads: this machine's, not the paper profile's 16)."""
    params = {**default, "push": {**default["push"], **{k: paper["push"][k] for k in
                                                        ("batch_size", "critic_batch_size")},
                                  "steps": steps, "eval_targets": 0, "threads": threads}}
    for path in ("data/models/graspnet.pt", "data/models/criticnet.pt"):
        if not Path(path).exists():
            raise FileNotFoundError(f"{path}: run `dvc repro train_grasp train_critic` first (the bandit needs them)")
    (tmp / "push.yaml").write_text(yaml.safe_dump({k: v for k, v in params.items() if not k.startswith("_")}))
    subprocess.run([sys.executable, "-m", "pipeline.train_push", "--params", str(tmp / "push.yaml"), "--out",
                    str(tmp / "p.pt"), "--critic-out", str(tmp / "c.pt"), "--reports", str(tmp / "push"),
                    "--no-mlflow"], check=True, capture_output=True)
    m = json.loads((tmp / "push" / "metrics.json").read_text())
    print(f"[scaling] train_push: {m['steps_per_s']:.2f} steps/s ({steps} steps, {params['push']['threads']} threads)")
    return {"steps": steps, "steps_per_s": m["steps_per_s"], "threads": params["push"]["threads"]}


def evaluation_costs(reports: Path) -> dict:
    """Core-seconds per episode of each (row, task) of the default run, from its results files."""
    out = {}
    for f in sorted(glob.glob(str(reports / "evaluate" / "**" / "results.json"), recursive=True)):
        d = json.loads(Path(f).read_text())
        episodes = sum(len(u.get("episodes") or [u]) for u in d["units"])
        workers = d["settings"].get("workers") or 1
        method = d["settings"].get("method", "epg")
        out[f"{method}/{d['task']}"] = {"episodes": episodes, "core_s_per_episode": d["wall_s"] * workers / episodes,
                                        "source": str(Path(f).relative_to(reports.parent))}
    return out


def masks_per_observation(default: dict, reports: Path) -> float:
    """Grasped masks per observation of the default run's store (labels / observations / grasps per mask)."""
    m = json.loads((reports / "collect" / "metrics.json").read_text())
    return m["labels"] / m["observations"] / int(default["collect"]["grasps_per_mask"])


def paper_counts(paper: dict, masks_per_obs: float) -> dict:
    from epg.evaluation.settings import EvalSettings
    from epg.train.push_settings import PushSettings
    from epg.train.settings import CriticTrainSettings, GraspTrainSettings

    c = section(paper, "collect", CollectSettings)
    g = section(paper, "train_grasp", GraspTrainSettings)
    k = section(paper, "train_critic", CriticTrainSettings)
    es = section(paper, "evaluate", EvalSettings)
    obs = c.n_scenes * c.observations_per_scene
    labels = obs * masks_per_obs * c.grasps_per_mask
    return {"scenes": c.n_scenes, "labels": labels,
            "graspnet_steps": g.epochs * math.ceil(obs * (1 - g.val_fraction) / g.batch_size),
            "criticnet_steps": k.epochs * math.ceil(labels * (1 - k.val_fraction) / k.batch_size),
            "push_steps": section(paper, "push", PushSettings).steps, **eval_units(es)}


def other_rows_training(paper: dict, reports: Path, push: dict) -> dict:
    """Hours of the other rows' training in the paper profile, at the rates the default run recorded (baselines:
    actions/s; the mixed row's bandit: EPG's measured steps/s)."""
    out = {}
    for method in ("xu2021", "wang2022"):
        m = json.loads((reports / "baselines" / method / "metrics.json").read_text())
        out[method] = int(paper["baselines"]["steps"]) / m["actions_per_s"] / 3600
    out["wang_grasp_epg_push"] = int(paper["baselines"]["mixed_push_steps"]) / push["steps_per_s"] / 3600
    return out


def projection(counts: dict, scene: dict, train: dict, push: dict, evals: dict, default_eval_units: dict,
               others: dict, cores: int, efficiency: float, gpu_ratio: float | None) -> dict:
    """Core-hours of the simulation (independent tasks: they spread over ``cores`` at the parallel ``efficiency``
    measured here from 1 to 2 workers) and device-hours of the training (one device; the non-equivariant twins
    are taken to cost as much as EPG's nets)."""
    collect_core_h = counts["labels"] / scene["labels_per_core_s"] / 3600
    eval_core_h = 0.0  # each (row, task) of the default run, scaled by how much more the paper protocol asks
    for key, e in evals.items():
        task = key.split("/")[1]
        scale = {"goal": counts["goal_episodes"] / default_eval_units["goal_episodes"],
                 "clearing": counts["clearing_rounds"] / default_eval_units["clearing_rounds"],
                 "constrained": counts["constrained_iterations"] / default_eval_units["constrained_iterations"]}[task]
        eval_core_h += e["episodes"] * scale * e["core_s_per_episode"] / 3600
    graspnet_h = counts["graspnet_steps"] * train["graspnet_step_s"] / 3600
    criticnet_h = counts["criticnet_steps"] * train["criticnet_step_s"] / 3600
    push_h = counts["push_steps"] / push["steps_per_s"] / 3600
    step1_h = 2 * (graspnet_h + criticnet_h)  # EPG and the twins
    bandit_h = 2 * push_h + sum(others.values())  # EPG, twins, baselines, mixed
    out = {"collect_core_h": collect_core_h, "evaluate_core_h": eval_core_h, "cores": cores,
           "graspnet_h_cpu": graspnet_h, "criticnet_h_cpu": criticnet_h, "train_push_h": push_h,
           "other_rows_training_h": others, "step1_training_h_cpu_all_rows": step1_h,
           "bandit_and_baselines_h_all_rows": bandit_h,
           "parallel_efficiency": efficiency,
           "wall_h_simulation": (collect_core_h + eval_core_h) / (cores * efficiency)}
    out["wall_h_total_cpu_training"] = out["wall_h_simulation"] + step1_h + bandit_h
    if gpu_ratio is not None:
        out["gpu_step_ratio"] = gpu_ratio
        out["wall_h_total_gpu_training"] = out["wall_h_simulation"] + step1_h * gpu_ratio + bandit_h
    return out


def eval_units(es) -> dict:
    """Per configuration: goal episodes (one per target), clearing rounds (as many as goal rounds), constrained
    iterations, of an evaluation protocol (``EvalSettings``)."""
    return {"goal_episodes": sum(es.seeds * es.rounds(n) * n for n in es.object_counts),
            "clearing_rounds": sum(es.seeds * es.rounds(n) for n in es.object_counts),
            "constrained_iterations": len(es.constrained_cases) * es.constrained_iterations}


def default_units(default: dict) -> dict:
    from epg.evaluation.settings import EvalSettings

    return eval_units(section(default, "evaluate", EvalSettings))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", type=int, default=16, help="scenes per collection run of the scaling figure")
    ap.add_argument("--paper-scenes", type=int, default=2, help="collection scenes at the paper's settings")
    ap.add_argument("--push-steps", type=int, default=10)
    ap.add_argument("--threads", type=int, default=2, help="torch threads of the training-step measurement")
    ap.add_argument("--cores", type=int, default=64, help="cores of the projected machine or cluster")
    ap.add_argument("--gpu-step-ratio", type=float, default=None,
                    help="GPU / CPU training-step time, measured with `python -m epg.bench.device` on the GPU")
    ap.add_argument("--out", default="reports/scaling")
    args = ap.parse_args(argv)
    default = yaml.safe_load(compose([]))
    paper = yaml.safe_load(compose(["profile=paper"]))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        doc = {"command": "python -m epg.tools.scaling " + " ".join(argv if argv is not None else sys.argv[1:]),
               "collection": collection_scaling(default, args.scenes, tmp),
               "paper_scene": paper_scene(paper, args.paper_scenes, tmp),
               "train_step_cpu": train_steps(paper, args.threads),
               "train_push": push_steps(paper, default, args.push_steps, args.threads, tmp),
               "evaluation": evaluation_costs(Path("reports"))}
    doc["masks_per_observation"] = masks_per_observation(default, Path("reports"))
    doc["paper_counts"] = paper_counts(paper, doc["masks_per_observation"])
    doc["default_eval_units"] = default_units(default)
    doc["projection"] = projection(doc["paper_counts"], doc["paper_scene"], doc["train_step_cpu"], doc["train_push"],
                                   doc["evaluation"], doc["default_eval_units"],
                                   other_rows_training(paper, Path("reports"), doc["train_push"]), args.cores,
                                   doc["collection"]["speedup_2_workers"]["pool"] / 2, args.gpu_step_ratio)
    (out / "scaling.json").write_text(json.dumps(doc, indent=1) + "\n")
    p = doc["projection"]
    print(f"[scaling] paper profile: collection {p['collect_core_h']:.0f} core-h, evaluation (every row) "
          f"{p['evaluate_core_h']:.0f} core-h (on {args.cores} cores: {p['wall_h_simulation']:.1f} h); training on "
          f"this CPU: GraspNet {p['graspnet_h_cpu']:.1f} h, CriticNet {p['criticnet_h_cpu']:.0f} h, train_push "
          f"{p['train_push_h']:.1f} h (all rows: {p['step1_training_h_cpu_all_rows']:.0f} + "
          f"{p['bandit_and_baselines_h_all_rows']:.0f} h) -> {out / 'scaling.json'}")


if __name__ == "__main__":
    main()
