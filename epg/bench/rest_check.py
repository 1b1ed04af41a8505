"""Rest check after a push: how long its window must be for pushed scenes to stay at rest, and what it costs.

For each window length, the same pushes (random directions, starting 6 cm behind a target's centre, on 15-object
test scenes settled as usual) end with a rest check of that window (``sim.push_rest_check_s``; the scenes are
those of the default settings); after each push every object is woken and stepped
1 s, and the largest displacement is what the tests bound (2 mm: a scene called settled must not move more when
touched). Prints pushes/s, physics steps per push and the displacement statistics per window.

    python -m epg.bench.rest_check                      # windows 0.25, 0.5, 1.0 s; 30 scenes x 4 pushes
    python -m epg.bench.rest_check --windows 1.0 0.25 --scenes 50
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from epg.sim.config import SimSettings
from epg.sim.env import PushGraspSim

LIMIT_MM = 2.0  # what tests/sim/test_physics.py allows a settled scene to move when woken and stepped 1 s


def moved_when_woken_mm(sim: PushGraspSim, seconds: float = 1.0) -> float:
    """Largest displacement (mm) of any object when every object is woken and stepped ``seconds``."""
    before = {k: np.array(pos) for k, (pos, _) in sim.object_poses().items()}
    sim.wake_objects()
    sim.step(int(round(seconds / sim.s.timestep_s)))
    after = sim.object_poses()
    return 1000 * max(np.linalg.norm(np.array(after[k][0]) - before[k]) for k in before)


def run(window_s: float | None = None, scenes: int = 30, pushes_per_scene: int = 4, objects: int = 15) -> dict:
    """``window_s``: the pushes' rest-check window (None: the default ``sim.push_rest_check_s``)."""
    settings = SimSettings().validate()
    if window_s is None:
        window_s = settings.push_rest_check_s
    with_window = dataclasses.replace(settings, push_rest_check_s=window_s).validate()
    rng = np.random.default_rng(0)  # the same pushes for every window
    seconds, moved, steps, gave_up = 0.0, [], 0, 0
    with PushGraspSim(settings) as sim:
        for seed in range(scenes):
            sim.s = settings
            sim.reset_scene(objects, seed=seed, split="test")
            obs = sim.observe()
            sim.s = with_window  # the pushes' rest checks (push reads the window from the settings)
            for k in list(sim.objects)[:pushes_per_scene]:
                ys, xs = np.nonzero(obs.label == k)
                th = rng.uniform(0, 2 * np.pi)
                if not len(ys):
                    continue
                state = sim.save_state()
                cx, cy = sim.space.pixel_to_xy(ys.mean(), xs.mean())
                t = time.perf_counter()
                r = sim.push(float(cx - 0.06 * np.cos(th)), float(cy - 0.06 * np.sin(th)), th, obs=obs)
                seconds += time.perf_counter() - t
                if not r.blocked:
                    steps += r.physics_steps
                    gave_up += not sim.last_settle_ok  # every rest check of the settle saw motion
                    moved.append(moved_when_woken_mm(sim))
                sim.restore_state(state)
                sim.release_state(state)
    m = np.array(moved)
    return {"window_s": window_s, "pushes": len(m), "pushes_per_s": len(m) / seconds, "steps_per_push": steps / len(m),
            "max_mm": float(m.max()), "p99_mm": float(np.percentile(m, 99)), "over_limit": int((m > LIMIT_MM).sum()),
            "over_1mm": int((m > 1.0).sum()), "settle_gave_up": gave_up}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--windows", type=float, nargs="+", default=[0.25, 0.5, 1.0])
    ap.add_argument("--scenes", type=int, default=30)
    ap.add_argument("--pushes", type=int, default=4, help="pushes per scene")
    args = ap.parse_args(argv)
    for w in args.windows:
        r = run(w, args.scenes, args.pushes)
        print(f"window {r['window_s']:.2f} s: {r['pushes']} pushes, {r['pushes_per_s']:.1f} pushes/s, "
              f"{r['steps_per_push']:.0f} physics steps per push; woken and stepped 1 s: max {r['max_mm']:.2f} mm, "
              f"99th percentile {r['p99_mm']:.2f} mm, {r['over_1mm']} over 1 mm, {r['over_limit']} over "
              f"{LIMIT_MM:g} mm; {r['settle_gave_up']} settles gave up (every rest check saw motion)")


if __name__ == "__main__":
    main()
