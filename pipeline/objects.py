"""DVC stage `objects`: the object sets of the generalisation evaluation, as folders of the kind users bring.

- ``<out>/household``: pybullet_data's everyday meshes the training library does not use (``epg.sim.everyday``);
- ``<out>/everyday/{train,test}``: the generated everyday shapes (bottles, mugs, L- and T-shapes, plates, tools),
  ``evaluate.everyday_per_kind`` of each kind, split by index as the library is.

None of them is in the grasp store or the bandit's scenes: to the nets they are families never seen. The report
lists every object with the scale the library's rule gives it, and one settled 15-object pile of each set.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from epg.evaluation.settings import EvalSettings
from epg.sim.config import SimSettings
from epg.sim.everyday import write_everyday, write_household
from epg.sim.objects import folder_objects
from pipeline.common import stage_parser, write_json
from pipeline.params import load_params, section

PICTURE_OBJECTS = 15
SETS = ("household", "everyday/test", "everyday/train")


def main(argv: list[str] | None = None) -> None:
    ap = stage_parser(__doc__, out="data/objects", reports="reports/objects")
    args = ap.parse_args(argv)
    params = load_params(args.params)
    es = section(params, "evaluate", EvalSettings)
    sim_s = section(params, "sim", SimSettings)
    out, reports = Path(args.out), Path(args.reports)
    if out.exists():
        shutil.rmtree(out)  # written whole each time: no stale object survives a change of everyday_per_kind
    write_household(out / "household")
    write_everyday(out / "everyday", es.everyday_per_kind, es.seed)
    listing = {name: [{"name": s.name, "family": s.family, "scale": round(s.scale, 4)}
                      for s in folder_objects(str(out / name))] for name in SETS}
    write_json(reports / "objects.json", {"settings": {"everyday_per_kind": es.everyday_per_kind, "seed": es.seed},
                                          "sets": listing})
    _pictures(sim_s, out, reports / "pictures")
    print("[objects] " + ", ".join(f"{k}: {len(v)}" for k, v in listing.items()))


def _pictures(sim_s: SimSettings, out: Path, folder: Path) -> None:
    """One settled pile of each evaluated set, as the policy sees it (height map)."""
    from epg.report.draw import render_scene, save_png
    from epg.sim.env import PushGraspSim

    folder.mkdir(parents=True, exist_ok=True)
    sim = PushGraspSim(sim_s)
    try:
        for name in ("household", "everyday/test"):
            sim.reset_scene(PICTURE_OBJECTS, 0, str(out / name))
            save_png(folder / f"{name.replace('/', '_')}.png", render_scene(sim.observe().height_m, None, 4))
    finally:
        sim.close()


if __name__ == "__main__":
    main()
