"""The push-gain check of ``train_push`` on more targets than the stage's ``push.eval_targets``: does a trained
PushNet free more targets than random candidate pushes?

    python -m epg.bench.push_gain                                   # EPG's nets (data/models), 120 targets
    python -m epg.bench.push_gain --folder data/models/twins --targets 200

The same check as the stage's (``epg.evaluation.push_gain_tasks``: held-out scenes of test objects, targets whose
first imagined grasp fails, PushNet's best candidate push against random candidate pushes from the same state,
``push.max`` pushes each, the sign test on the targets only one of them freed), with the run's settings
(``params.yaml``) and the folder's GraspNet, fine-tuned CriticNet and PushNet. Its first ``push.eval_targets``
targets are the stage's, so their counts are those in the stage's metrics. Prints the counts with Wilson
intervals; writes nothing.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import yaml

from epg.evaluation.push_gain_tasks import PUSHERS, CheckSetup, run_check
from epg.evaluation.stats import wilson
from epg.models.checkpoint import critic_crop_px
from epg.settings import from_mapping
from epg.sim.config import SimSettings
from epg.train.push_settings import PushSettings


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--folder", default="data/models", help="holds graspnet.pt, criticnet_finetuned.pt, pushnet.pt")
    ap.add_argument("--targets", type=int, default=120)
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--workers", type=int, default=0, help="0: every core")
    args = ap.parse_args(argv)
    if not Path(args.params).is_file():
        raise FileNotFoundError(f"{args.params}: no params file (run from the repository root)")
    params = yaml.safe_load(Path(args.params).read_text()) or {}
    sim_s = from_mapping(SimSettings, params.get("sim", {}), f"{args.params}: sim")
    ps = from_mapping(PushSettings, params.get("push", {}), f"{args.params}: push")
    paths = {n: os.path.abspath(Path(args.folder) / f"{n}.pt") for n in ("graspnet", "criticnet_finetuned", "pushnet")}
    for p in paths.values():
        if not Path(p).exists():
            raise FileNotFoundError(f"{p}: no checkpoint; run `dvc repro` (train_push writes the folder's three)")
    setup = CheckSetup(sim_s, paths["graspnet"], paths["criticnet_finetuned"], paths["pushnet"],
                       critic_crop_px(paths["criticnet_finetuned"]), ps.masks, ps.max, ps.reach_m,
                       tuple(ps.eval_objects), n_pictures=0, pushers=PUSHERS)
    t0 = time.time()
    gain, _ = run_check(setup, args.targets, args.workers)
    n = gain["targets"]
    print(f"[push_gain] {args.folder}: {n} targets on {ps.eval_objects}-object test scenes, {time.time() - t0:.0f} s")
    for name in ("none", "random", "pushnet"):
        if name in gain:
            k = gain[name]["successes"]
            lo, hi = wilson(k, n)
            print(f"  {name:8s} {k:4d} / {n} = {100 * k / max(n, 1):5.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]")
    print("  paired:", json.dumps(gain.get("paired", {})))


if __name__ == "__main__":
    main()
