"""Constrained-space layouts: no direct grasp on the target succeeds anywhere, and one push frees it."""

import numpy as np
import pytest

from epg.sim.constrained import N_CASES, YELLOW, constrained_case, constrained_layout, direct_grasp_successes

SEEDS = (0, 1, 2)


@pytest.mark.parametrize("case", range(1, N_CASES + 1))
def test_no_direct_grasp_succeeds_and_the_freeing_push_makes_one_succeed(sim, case):
    """Every pixel of the target's mask x all 18 orientations, simulated, at several seeds: no success. After the
    case's one push, some grasp on the target succeeds."""
    for seed in SEEDS:
        cc = constrained_case(case, seed)
        sim.load_layout(cc.placements)
        assert sim.outside_workspace() == [] and (sim.observe().label == 1).sum() > 100
        assert direct_grasp_successes(sim, stride=1) == 0, (case, seed)
        push = sim.push(*cc.freeing_push)
        assert not push.blocked and push.moved_m[1] > 0.05 and sim.outside_workspace() == [], (case, seed)
        assert direct_grasp_successes(sim, stride=1, limit=1) == 1, (case, seed)


@pytest.mark.parametrize("case", range(1, N_CASES + 1))
def test_layout_has_a_yellow_target_among_boxes_and_is_at_rest(sim, case):
    layout = constrained_layout(case, seed=1)
    assert layout[0].color == YELLOW and len(layout) >= 3
    sim.load_layout(layout)
    assert sim.last_settle_ok and len(sim.objects) == len(layout)
    before = np.array([pos for pos, _ in sim.object_poses().values()])
    sim.wake_objects()
    sim.step(240)
    after = np.array([pos for pos, _ in sim.object_poses().values()])
    assert np.linalg.norm(after - before, axis=1).max() < 0.002


def test_layouts_differ_by_seed_and_case():
    a, b = constrained_layout(3, seed=0), constrained_layout(3, seed=1)
    assert (a[0].x, a[0].yaw) != (b[0].x, b[0].yaw)
    assert len(constrained_layout(1, 0)) != len(constrained_layout(3, 0))
    with pytest.raises(ValueError, match="case must be 1..8"):
        constrained_case(9, 0)


@pytest.mark.slow
@pytest.mark.parametrize("case", range(1, N_CASES + 1))
def test_no_direct_grasp_at_more_seeds(sim, case):
    """Every second mask pixel x 18 orientations at seeds 3-12 (minutes: -m slow)."""
    for seed in range(3, 13):
        sim.load_layout(constrained_case(case, seed).placements)
        assert direct_grasp_successes(sim, stride=2) == 0, (case, seed)
