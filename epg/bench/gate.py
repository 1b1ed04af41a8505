"""Calibration/gate benchmark: EPG's threshold calibration (``train_push``'s 150 goals) in this process and on the
executor's workers, with the trials compared (they must be the same).

    python -m epg.bench.gate                          # EPG's nets (data/models), 1 worker then every core
    python -m epg.bench.gate --folder data/models/twins --targets 60

Reads the run's settings (``params.yaml``) and the folder's GraspNet and fine-tuned CriticNet; prints the seconds
and the gate's figures for each number of workers; writes nothing.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from epg.evaluation.gate import gate_metrics
from epg.evaluation.gate_tasks import run_gate_tasks


def main(argv: list[str] | None = None) -> None:
    from epg.sim.config import SimSettings
    from epg.train.push_settings import PushSettings
    from pipeline.params import load_params, section
    from pipeline.train_push import calibration_setup

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--folder", default="data/models", help="holds graspnet.pt and criticnet_finetuned.pt")
    ap.add_argument("--targets", type=int, default=0, help="0: push.calibration_targets")
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 0], help="0: every core")
    args = ap.parse_args(argv)
    params = load_params(args.params)
    sim_s, ps = section(params, "sim", SimSettings), section(params, "push", PushSettings)
    paths = [os.path.abspath(Path(args.folder) / f"{n}.pt") for n in ("graspnet", "criticnet_finetuned")]
    for p in paths:
        if not Path(p).exists():
            raise FileNotFoundError(f"{p}: no checkpoint; run `dvc repro` (train_push writes it)")
    setup = calibration_setup(sim_s, ps, *paths)
    n = args.targets or ps.calibration_targets
    first = None
    for workers in args.workers:
        t0 = time.perf_counter()
        result = run_gate_tasks(setup, n, workers, desc=f"gate, {workers or 'all'} workers")
        dt = time.perf_counter() - t0
        m = gate_metrics(result, ps.tau, ps.tau)
        same = "" if first is None else f"; the same trials as the first: {result == first}"
        first = first or result
        print(f"[gate] {workers or os.cpu_count()} worker(s): {dt:.1f} s for {n} goals ({n / dt:.2f} goals/s); greedy "
              f"{m['gate_greedy_success']:.3f}, random {m['gate_random_success']:.3f}, threshold "
              f"{m['threshold']:.3f}{same}")


if __name__ == "__main__":
    main()
