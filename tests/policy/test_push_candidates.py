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


def _blocked_share(sim, rng, tries: int) -> tuple[int, int]:
    obs = sim.observe()
    space = sim.space
    cands = push_candidates(obs.height_m, obs.label == 1, space, sim.s.push_distance_m)
    idx = np.argwhere(cands)
    assert len(idx), "no candidate push on this scene"
    state = sim.save_state()
    blocked = 0
    try:
        for k, r, c in idx[rng.choice(len(idx), size=min(tries, len(idx)), replace=False)]:
            x, y, th = space.push_index_to_pose(int(k), int(r), int(c))
            blocked += sim.push(float(x), float(y), float(th), obs=obs).blocked
            sim.restore_state(state)
    finally:
        sim.release_state(state)
    return blocked, min(tries, len(idx))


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
    state = sim.save_state()
    refused = []
    try:
        for top, x, y, th in worst[:30]:
            if sim.push(x, y, th, obs=obs).blocked:
                refused.append(round(top * 1000))
            sim.restore_state(state)
    finally:
        sim.release_state(state)
    assert not refused, f"{len(refused)} of 30 candidate pushes refused (palm-region heights, mm: {refused})"
