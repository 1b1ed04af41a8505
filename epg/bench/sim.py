"""Simulator benchmark: labelled grasp trials per second on one core, and pushes per second.

Grasps are drawn as in data collection (a mask pixel of a random object plus 4 mm noise, uniform angle) over the
objects of 15-object scenes; each trial is labelled and the scene restored. Run: ``python -m epg.bench.sim``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from epg.data.collect import sample_grasps
from epg.sim.config import SimSettings
from epg.sim.env import PushGraspSim


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--scenes", type=int, default=4)
    ap.add_argument("--objects", type=int, default=15)
    ap.add_argument("--grasps", type=int, default=300, help="grasp trials per scene")
    ap.add_argument("--pushes", type=int, default=20, help="pushes per scene")
    args = ap.parse_args(argv)
    sim = PushGraspSim(SimSettings())
    rng = np.random.default_rng(0)
    g_time = p_time = reset_time = 0.0
    n_g = n_p = n_phys = n_pos = 0
    for scene in range(args.scenes):
        t = time.perf_counter()
        sim.reset_scene(args.objects, seed=1000 + scene)
        reset_time += time.perf_counter() - t
        obs = sim.observe()
        state = sim.save_state()
        labels = [k for k in sim.objects if (obs.label == k).sum() >= 10]
        t = time.perf_counter()
        for _ in range(args.grasps):
            k = labels[rng.integers(len(labels))]
            x, y, th = sample_grasps(obs.label, k, 1, sim.space, 0.004, rng)[0]
            r = sim.grasp(float(x), float(y), float(th), target=k, obs=obs, execute=False)
            if r.physics_steps:
                sim.restore_state(state)
                n_phys += 1
            n_pos += r.success
            n_g += 1
        g_time += time.perf_counter() - t
        t = time.perf_counter()
        for _ in range(args.pushes):
            sim.restore_state(state)
            k = labels[rng.integers(len(labels))]
            ys, xs = np.nonzero(obs.label == k)
            cx, cy = sim.space.pixel_to_xy(ys.mean(), xs.mean())
            th = rng.uniform(0, 2 * np.pi)
            # start 6 cm behind the object's centre, pushing through it
            sim.push(float(cx - 0.06 * np.cos(th)), float(cy - 0.06 * np.sin(th)), th, obs=obs)
            n_p += 1
        p_time += time.perf_counter() - t
    print(f"scene reset+settle ({args.objects} objects): {reset_time / args.scenes * 1000:.0f} ms")
    print(f"grasp trials: {n_g / g_time:.1f} labelled trials/s on one core "
          f"({n_phys / n_g:.0%} needed physics, positive rate {n_pos / n_g:.2f})")
    print(f"pushes: {n_p / p_time:.1f} pushes/s on one core (restore + push + settle)")
    # the ratio is what to compare across machines and loads: both rates move together with the core's speed
    print(f"push/grasp-trial ratio: {(n_p / p_time) / (n_g / g_time):.3f} (pushes/s over grasp trials/s)")


if __name__ == "__main__":
    main()
