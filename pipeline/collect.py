"""DVC stage `collect`: simulated grasp data into a chunked Zarr store (resumable: rerun after a kill continues)."""

from __future__ import annotations

import json
import time
from dataclasses import asdict
from pathlib import Path

from tqdm import tqdm

from epg.data.collect import CollectSettings, iter_scenes, to_batch
from epg.data.store import GraspStore, GraspStoreWriter
from epg.execution import ExecutorSettings, resolved_workers
from epg.report.data_report import write_data_report
from epg.sim.config import SimSettings
from epg.sim.objects import catalog
from pipeline.common import finish, stage_parser, tracked
from pipeline.params import load_params, section

CODE = ("epg.data.collect",)  # the library code that makes a store: its import closure is fingerprinted


def code_fingerprint() -> str:
    """Hash of the source that determines the store's content: every file the collection code imports."""
    import hashlib

    from epg.tools.closure import ROOT, import_closure

    h = hashlib.sha256()
    for rel in import_closure(CODE):
        h.update(rel.encode() + (ROOT / rel).read_bytes())
    return h.hexdigest()[:16]


def earlier_wall_s(path: Path, fingerprint: str) -> float:
    """Collection wall time spent on the store of this fingerprint by earlier (killed or finished) runs."""
    try:
        t = json.loads(path.read_text())
    except (OSError, ValueError):
        return 0.0
    return float(t.get("wall_s", 0.0)) if t.get("fingerprint") == fingerprint else 0.0


def write_timing(path: Path, fingerprint: str, wall_s: float) -> None:
    path.write_text(json.dumps({"fingerprint": fingerprint, "wall_s": wall_s}) + "\n")


def main(argv: list[str] | None = None) -> None:
    args = stage_parser(__doc__, out="data/grasps.zarr", report="reports/collect").parse_args(argv)

    params = load_params(args.params)
    sim_s = section(params, "sim", SimSettings)
    cs = section(params, "collect", CollectSettings)
    ex = section(params, "executor", ExecutorSettings)
    settings = {"sim": asdict(sim_s), "collect": asdict(cs)}  # what the store holds (not how it was run)
    settings["collect"].pop("workers")  # the result does not depend on it, so resuming with other workers is fine
    settings["collect"].pop("commit_every")
    settings["code_sha256"] = code_fingerprint()  # a store made by other simulator code is not resumed
    writer = GraspStoreWriter(args.out, settings, sim_s.image_size, sim_s.action_space.pixel_size_m, cs.rgb,
                              [s.name for s in catalog()])
    start = writer.committed["scenes"]
    if writer.resumed and start:
        print(f"[collect] resuming {args.out} at scene {start}/{cs.n_scenes} ({writer.committed['grasps']} labels)")
    t0, labels0 = time.time(), writer.committed["grasps"]
    # Run timing lives beside the store, not in it: the store's bytes (and DVC hash) depend only on the settings.
    # (beside a local store; under data/ for a store URL)
    timing = Path("data") / (Path(writer.path.fs_path).name + ".timing.json") if writer.path.is_url else \
        Path(str(args.out).rstrip("/") + ".timing.json")
    timing.parent.mkdir(parents=True, exist_ok=True)
    wall_before = earlier_wall_s(timing, writer.root.attrs["fingerprint"]) if writer.resumed else 0.0
    with tracked("collect", settings, not args.no_mlflow) as run:
        bar = tqdm(total=cs.n_scenes, initial=start, unit="scene", desc="collect", dynamic_ncols=True)
        pending = []
        for scene_id, result in iter_scenes(sim_s, cs, start, ex):
            pending.append(result)
            if len(pending) >= cs.commit_every or scene_id == cs.n_scenes - 1:
                writer.append(to_batch(pending, cs.rgb))
                write_timing(timing, writer.root.attrs["fingerprint"], wall_before + time.time() - t0)
                pending = []
            done = writer.committed["grasps"] + sum(len(r["grasp"]["obs"]) for r in pending) - labels0
            bar.set_postfix(labels=labels0 + done, labels_per_s=f"{done / max(time.time() - t0, 1e-6):.0f}")
            bar.update(1)
        bar.close()
        writer.finish()
        wall = time.time() - t0
        store = GraspStore(args.out)
        rates = write_data_report(store, args.report, settings)
        # throughput over every run that wrote this store (a rerun on a complete store adds nothing)
        total_wall = earlier_wall_s(timing, store.root.attrs["fingerprint"])
        # a store brought in complete (dvc pull/checkout) has no timing beside it: no throughput to report
        known = total_wall > 0 and not (start == cs.n_scenes and wall_before == 0.0)
        metrics = {"labels": store.n_grasps, "observations": store.n_obs, "positive_rate": rates["positive_rate"],
                   "labels_per_s": store.n_grasps / total_wall if known else None,
                   "wall_s": total_wall if known else None,
                   "wall_s_this_run": wall, "workers": resolved_workers(cs.workers, ex), "resumed_at_scene": start}
        finish("collect", run, metrics, args.report, artifacts=(Path(args.report) / "README.md",))


if __name__ == "__main__":
    main()
