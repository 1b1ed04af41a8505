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


# (target, neighbour) centres as offsets from the workspace's centre, in metres: the target 3-3.5 cm inside an
# edge or a corner, the neighbour on its inner side, straight behind it or diagonally
EDGE_SCENES = {"top": ((0.0, 0.17), (0.0, 0.125)), "left": ((-0.17, 0.05), (-0.125, 0.05)),
               "bottom_right": ((0.165, -0.165), (0.12, -0.12)), "top_oblique": ((0.05, 0.17), (0.005, 0.135))}


@pytest.mark.parametrize("scene", EDGE_SCENES)
def test_no_candidate_push_carries_the_target_out_of_the_workspace(sim, scene):
    """A target near the workspace's edge with a block on its inner side: before the candidates knew the edge,
    pushes into the pair toward the edge carried the target out of view (lost; 11 of EPG's 13 lost targets in
    Table I's committed run, replayed, went out that way; 0 of the 13 with the rule). Tried: for every direction
    with an outward component, the candidate most directly behind the target and the one most directly behind
    the block (those that move it most)."""
    from epg.sim.env import Placement
    from epg.sim.objects import ObjectSpec

    (tx, ty), (nx, ny) = EDGE_SCENES[scene]
    cx, cy = sim.space.center_xy
    box = ObjectSpec("block", "box", "test", (0.02, 0.02, 0.02))
    sim.load_layout([Placement(box, cx + tx, cy + ty, 0.0), Placement(box, cx + nx, cy + ny, 0.0)])
    target = min(sim.object_poses(), key=lambda k: np.hypot(sim.object_poses()[k][0][0] - cx - tx,
                                                             sim.object_poses()[k][0][1] - cy - ty))
    obs = sim.observe()
    space = sim.space
    idx = np.argwhere(push_candidates(obs.height_m, obs.label == target, space, sim.s.push_distance_m))
    assert len(idx), "no candidate push on this scene"
    outward = np.array([np.sign(tx) if abs(tx) > 0.1 else 0.0, np.sign(ty) if abs(ty) > 0.1 else 0.0])
    tried = []
    for k in np.unique(idx[:, 0]):
        poses = [space.push_index_to_pose(int(k), int(r), int(c)) for _, r, c in idx[idx[:, 0] == k]]
        th = float(poses[0][2])
        u = np.array([np.cos(th), np.sin(th)])
        if u @ outward <= 0.1:
            continue
        for ox, oy in ((tx, ty), (nx, ny)):  # most directly behind the target, and behind the block
            def beside(p, ox=ox, oy=oy, u=u):
                rel = np.array([cx + ox - p[0], cy + oy - p[1]])
                return abs(rel[0] * u[1] - rel[1] * u[0]) + 0.1 * max(0.0, -(rel @ u))
            tried.append(min(poses, key=beside))
    assert tried, "no candidate push with an outward component: the test would not test"
    state = sim.save_state()
    out = []
    try:
        for x, y, th in tried:
            sim.push(float(x), float(y), float(th), obs=obs)
            if target in sim.outside_workspace():
                out.append((round(float(x), 3), round(float(y), 3), round(float(np.degrees(th)))))
            sim.restore_state(state)
    finally:
        sim.release_state(state)
    assert not out, f"{len(out)} of {len(tried)} candidate pushes carry the target out (x, y, degrees): {out}"
