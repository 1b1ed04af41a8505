"""The push candidates are pushes the gripper can start: the simulator refuses none of them.

A push starts with the closed gripper lowered to ``sim.push_height_m`` at its start point; the simulator refuses
it (``PushResult.blocked``: nothing moves) when an object lies under the closed fingers or reaches the palm. The
candidates come from the height map alone, so the test compares them with what the simulator does.
"""

import numpy as np
import pytest

from epg.policy.pushing import push_candidates
from epg.sim.footprint import sample_max
from epg.sim.layouts import generated_layout


def _refused(sim, obs, pushes) -> list[int]:
    """Indices of the pushes (x, y, theta) the simulator refuses, each tried from the same state."""
    state = sim.save_state()
    refused = []
    try:
        for i, (x, y, th) in enumerate(pushes):
            if sim.push(float(x), float(y), float(th), obs=obs).blocked:
                refused.append(i)
            sim.restore_state(state)
    finally:
        sim.release_state(state)
    return refused


def _blocked_share(sim, rng, tries: int) -> tuple[int, int]:
    obs = sim.observe()
    space = sim.space
    cands = push_candidates(obs.height_m, obs.label == 1, space, sim.s.push_distance_m)
    idx = np.argwhere(cands)
    assert len(idx), "no candidate push on this scene"
    chosen = idx[rng.choice(len(idx), size=min(tries, len(idx)), replace=False)]
    pushes = [space.push_index_to_pose(int(k), int(r), int(c)) for k, r, c in chosen]
    return len(_refused(sim, obs, pushes)), len(pushes)


@pytest.mark.parametrize("seed", [0, 1])
def test_no_candidate_push_is_refused_next_to_tall_objects(sim, seed):
    """A low target walled in by blocks 7-10 cm tall (a generated 'taller' layout): before the candidates knew
    the palm, every push the policy chose there was refused (measured: 10 of 10 pushes, two layouts)."""
    sim.load_layout(generated_layout("taller", seed, sim.space.center_xy).placements)
    blocked, n = _blocked_share(sim, np.random.default_rng(seed), 24)
    assert blocked == 0, f"{blocked} of {n} candidate pushes refused by the simulator"


def test_no_candidate_push_is_refused_in_a_dense_pile(sim):
    """25 test objects; the candidates tried are those whose palm would pass over the tallest objects (the ones
    the simulator refused: 17 of the 18 refused among the 73 pushes EPG made in two such rounds, measured, had
    objects 60-70 mm tall under the palm, whose underside is 62 mm up at a push)."""
    sim.reset_scene(25, 7, "test")
    obs = sim.observe()
    space = sim.space
    worst = []
    for target in np.unique(obs.label)[1:]:
        idx = np.argwhere(push_candidates(obs.height_m, obs.label == target, space, sim.s.push_distance_m))
        for k, r, c in idx[:: max(1, len(idx) // 300)]:
            x, y, th = (float(v) for v in space.push_index_to_pose(int(k), int(r), int(c)))
            worst.append((sample_max(obs.height_m, space, sim.footprints.palm, x, y, th + np.pi / 2, 0.0), x, y, th))
    worst.sort(reverse=True)
    # objects as high as the palm's underside (62 mm up during a push): the test would not test without them
    assert obs.height_m.max() > 0.062, f"the pile's tallest point is {obs.height_m.max():.3f} m"
    refused = [round(worst[i][0] * 1000) for i in _refused(sim, obs, [w[1:] for w in worst[:30]])]
    assert not refused, f"{len(refused)} of 30 candidate pushes refused (palm-region heights, mm: {refused})"


def test_no_candidate_push_carries_the_target_out_of_the_workspace(sim):
    """A target 3 cm inside the workspace's edge with a block beside it on the inner side: before the candidates
    knew the edge, pushes into the block toward the edge carried the target out of view (lost; 11 of EPG's 13
    lost targets in Table I's committed run, replayed, went out that way)."""
    from epg.sim.env import Placement
    from epg.sim.objects import ObjectSpec

    cx, cy = sim.space.center_xy
    edge = sim.space.workspace_m / 2
    box = ObjectSpec("block", "box", "test", (0.02, 0.02, 0.02))
    sim.load_layout([Placement(box, cx, cy + edge - 0.03, 0.0), Placement(box, cx, cy + edge - 0.075, 0.0)])
    target = next(k for k, (pos, _) in sim.object_poses().items() if pos[1] > cy + edge - 0.05)
    obs = sim.observe()
    space = sim.space
    idx = np.argwhere(push_candidates(obs.height_m, obs.label == target, space, sim.s.push_distance_m))
    assert len(idx), "no candidate push on this scene"
    # the pushes most nearly toward the edge (+y), from behind the pair: those that could carry the target out
    pushes = [space.push_index_to_pose(int(k), int(r), int(c)) for k, r, c in idx]
    toward = sorted(pushes, key=lambda p: (-np.sin(p[2]), abs(p[0] - cx)))[:8]
    state = sim.save_state()
    out = []
    try:
        for x, y, th in toward:
            sim.push(float(x), float(y), float(th), obs=obs)
            if target in sim.outside_workspace():
                out.append((round(float(x), 3), round(float(y), 3), round(float(np.degrees(th)))))
            sim.restore_state(state)
    finally:
        sim.release_state(state)
    assert not out, f"{len(out)} of {len(toward)} candidate pushes carry the target out (x, y, degrees): {out}"
