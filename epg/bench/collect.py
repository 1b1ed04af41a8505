"""Collection benchmark: labels per second with 1 and 2 workers, and the size and file count of the store.

Runs the real collection (default sim and collect settings, ``--scenes`` scenes) into temporary stores.
Run: ``python -m epg.bench.collect``.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

from epg.data.collect import CollectSettings, iter_scenes, to_batch
from epg.data.store import GraspStore, GraspStoreWriter
from epg.execution import ExecutorSettings
from epg.sim.config import SimSettings
from epg.sim.objects import catalog


def collect_once(path: Path, cs: CollectSettings, sim_s: SimSettings,
                 executor: ExecutorSettings | None = None) -> float:
    writer = GraspStoreWriter(path, {"bench": dataclasses.asdict(cs)}, sim_s.image_size,
                              sim_s.action_space.pixel_size_m, cs.rgb, [s.name for s in catalog()])
    t0 = time.perf_counter()
    pending = []
    for scene_id, result in iter_scenes(sim_s, cs, 0, executor):
        pending.append(result)
        if len(pending) >= cs.commit_every or scene_id == cs.n_scenes - 1:
            writer.append(to_batch(pending, cs.rgb))
            pending = []
    writer.finish()
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--scenes", type=int, default=16)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = ap.parse_args(argv)
    sim_s = SimSettings()
    with tempfile.TemporaryDirectory() as tmp:
        for w in args.workers:
            cs = CollectSettings(n_scenes=args.scenes, workers=w)
            path = Path(tmp) / f"w{w}.zarr"
            wall = collect_once(path, cs, sim_s)
            store = GraspStore(path)
            size = sum(f.stat().st_size for f in path.rglob("*") if f.is_file())
            files = sum(1 for f in path.rglob("*") if f.is_file())
            print(f"workers={w}: {store.n_grasps} labels on {store.n_obs} observations in {wall:.1f} s = "
                  f"{store.n_grasps / wall:.1f} labels/s; store {size / 1e6:.2f} MB in {files} files")


if __name__ == "__main__":
    main()
