"""DVC stage `layouts`: generated constrained spaces (``epg.sim.layouts``) that pass the check the eight hand-made
cases pass: no direct grasp on the target succeeds, and some push makes one succeed.

For each kind, seeds 0, 1, 2, ... are tried until ``evaluate.layouts_per_kind`` are kept (at most
``evaluate.layout_tries``). ``layouts.json`` lists the kept (kind, seed, freeing push) and, per kind, how many were
tried and why the others were dropped; the evaluation (``pipeline.evaluate --task layouts``) rebuilds each kept
layout from its kind and seed. A picture of the first kept layout of each kind goes beside it.
"""

from __future__ import annotations

import time
from pathlib import Path

from tqdm import tqdm

from epg.evaluation.settings import EvalSettings
from epg.sim.config import SimSettings
from epg.sim.layouts import KINDS, check_layout, generated_layout
from pipeline.common import stage_parser, write_json
from pipeline.params import load_params, section


def main(argv: list[str] | None = None) -> None:
    ap = stage_parser(__doc__, reports="reports/layouts")
    args = ap.parse_args(argv)
    params = load_params(args.params)
    es = section(params, "evaluate", EvalSettings)
    sim_s = section(params, "sim", SimSettings)
    reports = Path(args.reports)
    from epg.report.draw import render_scene, save_png
    from epg.sim.env import PushGraspSim

    (reports / "pictures").mkdir(parents=True, exist_ok=True)
    for old in (reports / "pictures").glob("*.png"):
        old.unlink()
    sim = PushGraspSim(sim_s)
    kept, per_kind, t0 = [], {}, time.time()
    try:
        bar = tqdm(total=len(KINDS) * es.layouts_per_kind, unit="layout", desc="layouts", dynamic_ncols=True)
        for kind in KINDS:
            tally = {"tried": 0, "kept": 0, "unsettled": 0, "off_table": 0, "direct_grasp": 0, "no_freeing_push": 0}
            for seed in range(es.layout_tries):
                if tally["kept"] == es.layouts_per_kind:
                    break
                layout = generated_layout(kind, seed, sim.space.center_xy)
                r = check_layout(sim, layout)
                tally["tried"] += 1
                if r["kept"]:
                    tally["kept"] += 1
                    kept.append({"kind": kind, "seed": seed, "freeing_push": r["freeing_push"],
                                 "objects": len(layout.placements)})
                    bar.update()
                    if tally["kept"] == 1:
                        sim.load_layout(layout.placements)
                        save_png(reports / "pictures" / f"{kind}.png",
                                 render_scene(sim.observe().height_m, None, 4))
                else:
                    why = ("unsettled" if not r["settled"] else "off_table" if not r["on_table"] else
                           "direct_grasp" if r["direct"] else "no_freeing_push")
                    tally[why] += 1
            per_kind[kind] = tally
        bar.close()
    finally:
        sim.close()
    short = {k: v["kept"] for k, v in per_kind.items() if v["kept"] < es.layouts_per_kind}
    doc = {"settings": {"layouts_per_kind": es.layouts_per_kind, "layout_tries": es.layout_tries},
           "kept": kept, "per_kind": per_kind, "wall_s": time.time() - t0}
    write_json(reports / "layouts.json", doc)
    if not kept:
        raise SystemExit(f"[layouts] no generated layout passed the check in {es.layout_tries} tries per kind; "
                         f"see {reports / 'layouts.json'}")
    print(f"[layouts] kept {len(kept)} in {doc['wall_s']:.0f} s: " +
          ", ".join(f"{k} {v['kept']}/{v['tried']}" for k, v in per_kind.items()) +
          (f"; fewer than evaluate.layouts_per_kind={es.layouts_per_kind} for {short}" if short else ""))


if __name__ == "__main__":
    main()
