"""Diagnose a PushNet checkpoint: does its Q depend on the scene, and does it rotate with it?

    python -m epg.bench.push_maps                          # data/models/pushnet.pt
    python -m epg.bench.push_maps --pushnet other.pt --scenes 6

On held-out scenes of test objects, for up to 6 targets per scene: which push direction the greedy choice over
candidate pushes takes (a net that always takes one direction has collapsed; for a C_N net also by copy of the
regular representation: directions the group does not relate), the spread of Q within a direction
channel against the spread of the channels' means (a net whose within-channel spread is far smaller ignores the
scene), and the relative error of its Q-maps under an exact 180-degree rotation of the scene (0 for an equivariant
net; what rotation augmentation should teach a twin).
"""

from __future__ import annotations

import argparse
from collections import Counter

import numpy as np
import torch

from epg.models.checkpoint import export_for_inference, load_checkpoint
from epg.policy.pushing import choose_push, push_candidates, push_q_maps
from epg.sim.config import SimSettings
from epg.sim.env import PushGraspSim


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pushnet", default="data/models/pushnet.pt")
    ap.add_argument("--scenes", type=int, default=6)
    ap.add_argument("--objects", type=int, default=12)
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    net, ms = load_checkpoint(args.pushnet)
    net = export_for_inference(net)
    channels, within, between, rot_err, means = Counter(), [], [], [], []
    with PushGraspSim(SimSettings(image_size=ms.image_size)) as sim:
        space = sim.space
        for seed in range(args.scenes):
            sim.reset_scene(args.objects, seed=9000 + seed, split="test")
            obs = sim.observe()
            for t in sorted(sim.objects)[:6]:
                mask = obs.label == t
                cands = push_candidates(obs.height_m, mask, space, sim.s.push_distance_m)
                if mask.sum() < 10 or not cands.any():
                    continue
                q = push_q_maps(net, obs.height_m, obs.label, t)
                channels[choose_push(q, cands, space, 0.0, np.random.default_rng(0)).index[0]] += 1
                within.append(float(q.std((1, 2)).mean()))
                means.append(q.mean((1, 2)))
                between.append(float(means[-1].std()))
                q180 = push_q_maps(net, np.rot90(obs.height_m, 2).copy(), np.rot90(obs.label, 2).copy(), t)
                rot_err.append(float(np.abs(q180 - space.rotate_push_map(q, 180.0)).mean() / np.abs(q).mean()))
    n = sum(channels.values())
    print(f"{args.pushnet}: {n} targets; greedy push channels (count): {channels.most_common()}")
    # channel k = r * copies + copy (epg/models/pushnet.py): in a C_N net the copies are the directions that no
    # rotation of the group maps onto each other (0, 20 and 40 degrees in each 60-degree sector for C6)
    copies = space.n_push // ms.group_order if ms.equivariant else 1
    if copies > 1:
        by_copy, m = Counter(k % copies for k in channels.elements()), np.stack(means)
        print(f"  greedy choices by copy (k mod {copies}): {[by_copy.get(c, 0) for c in range(copies)]}; mean Q by "
              f"copy: {[round(float(m[:, c::copies].mean()), 3) for c in range(copies)]}")
    print(f"  Q spread within a channel {np.mean(within):.3f}, of the channels' means {np.mean(between):.3f}")
    print(f"  relative error under a 180-degree scene rotation: {np.mean(rot_err):.3f}")


if __name__ == "__main__":
    main()
