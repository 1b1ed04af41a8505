"""The speed-ups of the policy's hot paths give exactly what the plain versions give."""

import numpy as np
import pytest

from epg.action_space import ActionSpace
from epg.policy.pushing import CHAIN_M, CONE_RAD, HIT_M, KEEP_IN_MARGIN_M, StartCheck, _keeps_target_in, push_candidates


def _reference_candidates(height, target_mask, space, push_distance_m, clearance_m=0.014, reach_m=0.12):
    """The candidate rule written out pixel shift by pixel shift (the implementation before the dilation)."""
    import cv2

    occupied = (height > 0.004).astype(np.uint8)
    px = space.pixel_size_m
    r_clear = max(1, int(np.ceil(clearance_m / px)))
    blocked = cv2.dilate(occupied, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r_clear + 1,) * 2)).astype(bool)
    rows, cols = np.nonzero(target_mask)
    rr, cc = np.mgrid[: height.shape[0], : height.shape[1]]
    near = (rr - rows.mean()) ** 2 + (cc - cols.mean()) ** 2 <= (reach_m / px) ** 2
    n_steps = max(2, int(np.ceil(push_distance_m / px)))
    r_hit = max(1, int(round(0.012 / px)))
    hit = cv2.dilate(occupied, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r_hit + 1,) * 2)).astype(bool)
    size = height.shape[0]
    out = np.zeros((space.n_push, *height.shape), bool)
    for k in range(space.n_push):
        th = float(space.push_index_to_angle(k))
        hits = np.zeros_like(hit)
        for t in range(1, n_steps + 1):
            sr, sc = int(round(t * -np.sin(th))), int(round(t * np.cos(th)))
            shifted = np.zeros_like(hit)
            r0, r1, c0, c1 = max(0, -sr), min(size, size - sr), max(0, -sc), min(size, size - sc)
            shifted[r0:r1, c0:c1] = hit[r0 + sr:r1 + sr, c0 + sc:c1 + sc]
            hits |= shifted
        # where the gripper fits at the start: StartCheck's own rule (tested against the simulator in
        # tests/policy/test_push_candidates.py); this test is about the shifts and dilations around it
        out[k] = near & ~blocked & hits & StartCheck().start_ok(height, space, th)
    # and the edge rule (written out candidate by candidate below; tested against the simulator in
    # tests/policy/test_push_candidates.py)
    return out & _keeps_target_in(rows, cols, space, push_distance_m)


def _edge_rule_reference(target_mask, space, push_distance_m, k, row, col) -> bool:
    """``_keeps_target_in`` for one push, in world coordinates from ``ActionSpace``'s own pixel and pose maps."""
    rows, cols = np.nonzero(target_mask)
    tx, ty = space.pixel_to_xy(rows, cols)
    cx, cy = float(np.mean(tx)), float(np.mean(ty))
    reach = float(np.max(np.hypot(tx - cx, ty - cy))) + space.pixel_size_m / 2 + HIT_M + CHAIN_M
    x, y, th = (float(v) for v in space.push_index_to_pose(k, row, col))
    u = np.array([np.cos(th), np.sin(th)])
    rel = np.array([cx - x, cy - y])
    along, beside = float(rel @ u), abs(float(rel[0] * u[1] - rel[1] * u[0]))
    if not (-reach <= along <= push_distance_m + reach and beside <= reach):
        return True
    shift = min(max(push_distance_m - max(along - reach, 0.0), 0.0), push_distance_m)
    half = space.workspace_m / 2 - KEEP_IN_MARGIN_M
    for phi in (th - CONE_RAD, th, th + CONE_RAD):
        ex, ey = cx + shift * np.cos(phi) - space.center_xy[0], cy + shift * np.sin(phi) - space.center_xy[1]
        if abs(ex) > half or abs(ey) > half:
            return False
    return True


@pytest.mark.parametrize("where", [(2, 30), (60, 5), (30, 61), (3, 3)])
def test_edge_rule_equals_its_definition_push_by_push(where):
    """A 4 x 4 px target at an edge or corner of a workspace centred off the origin: every push kept or ruled
    out by the vectorised rule as by its definition in world coordinates (and some are ruled out)."""
    space = ActionSpace(image_size=64, center_xy=(0.5, -0.1))
    target = np.zeros((64, 64), bool)
    target[where[0]:where[0] + 4, where[1]:where[1] + 4] = True
    rows, cols = np.nonzero(target)
    fast = _keeps_target_in(rows, cols, space, 0.1)
    assert not fast.all(), "the rule rules nothing out here: the test would not test"
    rng = np.random.default_rng(where[0])
    out = np.argwhere(~fast)  # every push ruled out, and as many others drawn at random
    kept = np.argwhere(fast)
    for k, r, c in np.concatenate([out, kept[rng.choice(len(kept), len(out), replace=False)]]):
        assert fast[k, r, c] == _edge_rule_reference(target, space, 0.1, int(k), int(r), int(c)), (k, r, c)


@pytest.mark.parametrize("seed", range(4))
def test_push_candidates_equal_the_pixel_shift_rule(seed):
    rng = np.random.default_rng(seed)
    space = ActionSpace(image_size=64)
    height = np.zeros((64, 64), np.float32)
    for _ in range(6):  # boxes, some at the border (the path leaves the image there)
        r, c = rng.integers(0, 60, 2)
        height[r:r + rng.integers(3, 10), c:c + rng.integers(3, 10)] = 0.03
    target = np.zeros((64, 64), bool)
    target[r:r + 3, c:c + 3] = True
    fast = push_candidates(height, target, space, 0.1)
    assert fast.any()
    np.testing.assert_array_equal(fast, _reference_candidates(height, target, space, 0.1))


@pytest.fixture(scope="module")
def tiny_grasp_module():
    import torch

    from epg.models.configuration import ModelSettings
    from epg.models.factory import build_criticnet, build_graspnet
    from epg.policy.grasp_module import EPGGraspModule

    torch.manual_seed(0)
    ms = ModelSettings(image_size=32, grasp_widths=(2, 2, 2, 2), critic_widths=(2, 2, 2))
    return EPGGraspModule(build_graspnet(ms), build_criticnet(ms), ActionSpace(image_size=32), 16)


def _scene(seed):
    rng = np.random.default_rng(seed)
    height = np.zeros((32, 32), np.float32)
    labels = np.zeros((32, 32), np.int32)
    for k in (1, 2, 3):
        r, c = rng.integers(2, 26, 2)
        height[r:r + 5, c:c + 4], labels[r:r + 5, c:c + 4] = 0.02 + 0.01 * k, k
    return height, labels


def test_one_graspnet_pass_per_clearing_step(tiny_grasp_module):
    """Clutter clearing picks its target from the scene's grasp map, then decides on that target: one GraspNet pass
    for both, and the same choice as an uncached map gives."""
    from epg.policy.decision import PushGraspPolicy
    from epg.policy.grasping import best_grasp_in_mask, grasp_map

    g = tiny_grasp_module
    calls = []
    hook = g.graspnet.register_forward_hook(lambda *a: calls.append(1))
    try:
        policy = PushGraspPolicy(g, None, g.space, 0.1, 0.8, 0)
        for seed in range(3):
            height, labels = _scene(seed)
            calls.clear()
            target = policy.best_target(height, labels)
            d = policy.decide(height, labels, target)
            assert len(calls) == 1  # one pass per step, whatever the step asked of the map
            ref = best_grasp_in_mask(grasp_map(g.graspnet, height), labels == target, g.space)
            assert d.grasp.index == ref.index and d.grasp.q == pytest.approx(ref.q, abs=0)
    finally:
        hook.remove()


def test_lazy_q_maps_are_computed_only_for_greedy_choices_and_choose_the_same():
    from epg.policy.pushing import choose_push

    space = ActionSpace(image_size=32)
    rng = np.random.default_rng(0)
    cands = rng.random((space.n_push, 32, 32)) < 0.05
    q = rng.random(cands.shape)
    calls = []

    def q_fn():
        calls.append(1)
        return q

    eager_rng, lazy_rng = np.random.default_rng(1), np.random.default_rng(1)
    for eps in (0.0, 0.3, 0.5, 1.0) * 10:
        calls.clear()
        eager = choose_push(q, cands, space, eps, eager_rng)
        lazy = choose_push(q_fn, cands, space, eps, lazy_rng)
        assert lazy.index == eager.index
        assert len(calls) == (0 if np.isnan(eager.q) else 1)  # explored: no forward pass
    assert choose_push(q_fn, np.zeros_like(cands), space, 0.0, lazy_rng) is None
