"""Closed-loop top-1 grasp success of GraspNet in simulation, on held-out scenes of test objects.

For each scene every object is the target once: GraspNet's best grasp on the target's mask is executed as a trial
(and the scene restored), success if the target is lifted and held.
"""

from __future__ import annotations

import torch

from epg.policy.grasping import best_grasp_in_mask, grasp_map
from epg.sim.config import SimSettings
from epg.sim.env import PushGraspSim

CLOSED_LOOP_SEED = 424242  # test scenes never coincide with collection scenes (those use SeedSequence streams)


def closed_loop_grasp_success(graspnet: torch.nn.Module, sim_settings: SimSettings, counts, scenes: int,
                              seed: int = CLOSED_LOOP_SEED) -> dict[str, float | int]:
    """{"gsr_<n>": success rate on n-object scenes, ..., "gsr": over all, "grasps" and "successes": its counts}
    for top-1 grasps on test objects."""
    was_training = graspnet.training
    graspnet.eval()
    out, total, hits = {}, 0, 0
    with PushGraspSim(sim_settings) as sim:
        for n in counts:
            t = h = 0
            for s in range(scenes):
                sim.reset_scene(int(n), seed=seed + 1000 * int(n) + s, split="test")
                obs = sim.observe()
                state = sim.save_state()
                q = grasp_map(graspnet, obs.height_m)
                for k in sorted(sim.objects):
                    choice = best_grasp_in_mask(q, obs.label == k, sim.space)
                    if choice is None:
                        continue  # fully hidden object: no mask, no attempt
                    r = sim.grasp(choice.x, choice.y, choice.theta, target=k, obs=obs, execute=False)
                    if r.physics_steps:
                        sim.restore_state(state)
                    t, h = t + 1, h + int(r.success)
            out[f"gsr_{n}"] = h / max(t, 1)
            total, hits = total + t, hits + h
    out["gsr"] = hits / max(total, 1)
    out["grasps"], out["successes"] = total, hits
    graspnet.train(was_training)
    return out
