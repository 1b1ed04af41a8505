"""Physics sanity: tests that fail if grasps, pushes, rendering or save/restore behave wrongly."""

import numpy as np
import pytest

from epg.bench.rest_check import moved_when_woken_mm
from epg.sim.env import Placement
from epg.sim.objects import ObjectSpec

BOX_LONG = ObjectSpec("box_test_long", "box", "test", (0.02, 0.05, 0.025), 0.1)  # 4 x 10 x 5 cm
CUBE = ObjectSpec("box_test_cube", "box", "test", (0.015, 0.015, 0.015), 0.1)  # 3 cm cube


def test_lone_box_grasp_across_short_side_succeeds_and_across_long_side_fails(sim):
    sim.load_layout([Placement(BOX_LONG, 0.0, 0.0, 0.0)])
    state = sim.save_state()
    ok = sim.grasp(0.0, 0.0, 0.0, target=1, execute=False)  # jaws close along x: across the 4 cm side
    assert ok.success and ok.lifted == 1 and ok.reason == "lifted"
    sim.restore_state(state)
    wide = sim.grasp(0.0, 0.0, np.pi / 2, target=1, execute=False)  # across 10 cm: wider than the 8.5 cm opening
    assert not wide.success and wide.lifted == 0


def test_grasp_in_empty_space_fails_without_physics(sim):
    sim.load_layout([Placement(CUBE, 0.0, 0.0, 0.0)])
    r = sim.grasp(0.12, -0.12, 0.3, execute=False)
    assert not r.success and r.reason == "empty" and r.physics_steps == 0


def test_grasp_whose_finger_lands_on_a_neighbour_fails(sim):
    sim.load_layout([Placement(CUBE, 0.0, 0.0, 0.0), Placement(CUBE, 0.05, 0.0, 0.0)])
    blocked = sim.grasp(0.0, 0.0, 0.0, target=1, execute=False)  # right finger would land on the neighbour
    assert not blocked.success and blocked.reason == "collision"
    sim.load_layout([Placement(CUBE, 0.0, 0.0, 0.0), Placement(CUBE, 0.05, 0.0, 0.0)])
    free = sim.grasp(0.0, 0.0, np.pi / 2, target=1, execute=False)  # jaws along y: the neighbour is not in the way
    assert free.success


def test_executed_grasp_removes_the_object(sim):
    sim.load_layout([Placement(CUBE, 0.0, 0.0, 0.0), Placement(CUBE, 0.1, 0.1, 0.0)])
    r = sim.grasp(0.0, 0.0, 0.0, target=1)
    assert r.success and sorted(sim.objects) == [2]
    assert not (sim.observe().label == 1).any()


def test_push_moves_a_box_about_the_push_distance_in_the_push_direction(sim):
    for theta in (0.0, 2 * np.pi / 3):
        sim.load_layout([Placement(CUBE, 0.0, 0.0, 0.0)])
        start = np.array(sim.object_poses()[1][0][:2])
        d = np.array([np.cos(theta), np.sin(theta)])
        contact = 0.015 + sim.s.gripper.finger_width_m / 2 + 0.006  # front face 6 mm (2 px) short of the box
        r = sim.push(*(start - contact * d), theta)
        end = np.array(sim.object_poses()[1][0][:2])
        moved = end - start
        assert not r.blocked
        assert 0.07 < np.linalg.norm(moved) < 0.13, moved
        assert np.degrees(np.arccos(np.dot(moved, d) / np.linalg.norm(moved))) < 15


def test_push_that_misses_moves_nothing(sim):
    sim.load_layout([Placement(CUBE, 0.0, 0.0, 0.0)])
    r = sim.push(-0.05, 0.1, 0.0)
    assert not r.blocked and r.moved_m[1] < 1e-3


def test_push_starting_on_top_of_an_object_is_blocked(sim):
    sim.load_layout([Placement(CUBE, 0.0, 0.0, 0.0)])
    r = sim.push(0.0, 0.0, 0.0)
    assert r.blocked and r.moved_m[1] == 0.0


def test_restore_after_grasp_returns_every_pose_exactly(sim):
    sim.reset_scene(10, seed=5)
    before = sim.object_poses()
    state = sim.save_state()
    obs = sim.observe()
    k = max(sim.objects, key=lambda k: (obs.label == k).sum())
    ys, xs = np.nonzero(obs.label == k)
    x, y = sim.space.pixel_to_xy(ys.mean().round(), xs.mean().round())
    ran_physics = 0
    for theta in np.linspace(0, np.pi, 6, endpoint=False):
        r = sim.grasp(float(x), float(y), theta, target=k, obs=obs, execute=False)
        ran_physics += r.physics_steps > 0
        sim.restore_state(state)
        after = sim.object_poses()
        for label, (pos, orn) in before.items():
            assert np.array_equal(pos, after[label][0]) and np.array_equal(orn, after[label][1])
    assert ran_physics > 0  # at least one of the grasps really moved the scene before the restore


def test_restore_refuses_a_state_saved_before_an_object_was_removed(sim):
    sim.load_layout([Placement(CUBE, 0.0, 0.0, 0.0), Placement(CUBE, 0.1, 0.1, 0.0)])
    state = sim.save_state()
    sim.remove_object(2)
    with pytest.raises(RuntimeError, match="cannot restore"):
        sim.restore_state(state)


def test_height_map_shows_a_box_at_the_right_pixels_and_height(sim):
    spec = ObjectSpec("box_hm", "box", "test", (0.03, 0.02, 0.02), 0.1)  # 6 x 4 x 4 cm
    sim.load_layout([Placement(spec, 0.05, -0.04, 0.0)])
    obs = sim.observe()
    px = sim.space.pixel_size_m
    inside = obs.height_m > 0.02
    rows, cols = np.nonzero(inside)
    x, y = sim.space.pixel_to_xy(rows, cols)
    assert abs(x.min() - (0.05 - 0.03)) <= px and abs(x.max() - (0.05 + 0.03)) <= px
    assert abs(y.min() - (-0.04 - 0.02)) <= px and abs(y.max() - (-0.04 + 0.02)) <= px
    assert abs(inside.sum() - (0.06 * 0.04) / px**2) < 0.12 * (0.06 * 0.04) / px**2
    assert np.median(obs.height_m[inside]) == pytest.approx(0.04, abs=1e-3)
    assert obs.height_m[~inside].max() < 0.005 or obs.height_m[obs.label == 0].max() < 0.005


def test_label_image_ids_match_the_bodies(sim):
    sim.reset_scene(8, seed=2)
    obs = sim.observe()
    for k, _o in sim.objects.items():
        pos = sim.object_poses()[k][0]
        r, c = sim.space.xy_to_pixel(pos[0], pos[1])
        mask = obs.label == k
        assert mask.any(), f"object {k} not visible"
        # the body's centre lies within (or right next to) its own mask
        rows, cols = np.nonzero(mask)
        assert np.min(np.hypot(rows - r, cols - c)) <= 3
    assert set(np.unique(obs.label)) - {0} <= set(sim.objects)


def test_same_seed_gives_the_same_scene(sim):
    sim.reset_scene(12, seed=11)
    a, ha = sim.object_poses(), sim.observe().height_m
    names_a = [o.spec.name for o in sim.objects.values()]
    sim.reset_scene(12, seed=12)
    b = sim.object_poses()
    sim.reset_scene(12, seed=11)
    c, hc = sim.object_poses(), sim.observe().height_m
    assert names_a == [o.spec.name for o in sim.objects.values()]
    assert all(np.array_equal(a[k][0], c[k][0]) for k in a)
    assert np.array_equal(ha, hc)
    assert not all(np.allclose(a[k][0], b[k][0]) for k in a)


def test_scene_objects_settle_inside_the_workspace(sim):
    for seed in range(3):
        sim.reset_scene(15, seed=seed)
        assert sim.outside_workspace() == []
        assert len(sim.objects) == 15


@pytest.mark.parametrize("n_objects", [5, 10, 15, 20, 25])
def test_reset_scenes_are_really_at_rest(sim, n_objects):
    """Called settled only if nothing moves more than 2 mm when everything is woken and stepped 1 s (test split,
    the counts evaluation uses)."""
    moved = []
    for seed in range(5):
        sim.reset_scene(n_objects, seed=seed, split="test")
        moved.append(moved_when_woken_mm(sim))
    assert max(moved) <= 2.0, moved


# Scenes that the rest check used to pass although they moved 2.6-6 mm when woken: a cylinder rolling at 1.4 mm/s
# at the end of the window, objects starting to topple (the window's end-speed test allowed 2 mm/s).
@pytest.mark.parametrize(("n_objects", "seed", "split"), [(10, 112, "test"), (15, 106, "test"), (25, 102, "train"),
                                                          (25, 104, "train")])
def test_scenes_that_crept_at_the_end_of_the_rest_check_are_settled_now(sim, n_objects, seed, split):
    sim.reset_scene(n_objects, seed=seed, split=split)
    assert sim.last_settle_ok
    assert moved_when_woken_mm(sim) <= 2.0


def test_rest_check_rejects_a_window_that_ends_drifting(sim):
    """Under the window's tolerance over its length, but drifting at 1 mm/s at its end: not at rest."""
    sim.load_layout([Placement(CUBE, 0.0, 0.0, 0.0)])
    dt, chunk = sim.s.timestep_s, 12
    steps = np.arange(21) * chunk  # a 1 s window in 12-step chunks
    still = [(int(n), np.array([[0.0, 0.0, 0.0]])) for n in steps]
    ramp = [(int(n), np.array([[max(0.0, n * dt - 0.75) * 0.001, 0.0, 0.0]])) for n in steps]  # 0.25 mm, last 0.25 s
    assert sim._still_at_end(still)
    assert not sim._still_at_end(ramp)


def test_rest_check_accepts_jitter_that_goes_nowhere(sim):
    """A resting pile jitters: +-0.1 mm from chunk to chunk (about 2 mm/s of instantaneous speed, what the old end
    test judged) but no drift; at rest."""
    sim.load_layout([Placement(CUBE, 0.0, 0.0, 0.0)])
    jitter = [(12 * k, np.array([[1e-4 * (k % 2), 0.0, 0.0]])) for k in range(21)]
    assert sim._still_at_end(jitter)


def test_rest_check_times_a_short_last_chunk_as_it_is(sim):
    """A window of 241 steps ends with a 1-step chunk: a steady drift of 0.45 mm/s (over the 0.4 mm/s allowed) is
    caught. Timing the last 5 entries as 5 whole chunks (60 steps for the 49 taken) read it as 0.37 mm/s."""
    sim.load_layout([Placement(CUBE, 0.0, 0.0, 0.0)])
    dt = sim.s.timestep_s
    steps = [*range(0, 241, 12), 241]
    drift = [(n, np.array([[0.00045 * n * dt, 0.0, 0.0]])) for n in steps]
    assert not sim._still_at_end(drift)
    slow = [(n, np.array([[0.00035 * n * dt, 0.0, 0.0]])) for n in steps]
    assert sim._still_at_end(slow)


def test_settle_refuses_a_window_that_is_not_positive(sim):
    """``window_s=0`` is an error, not the default window."""
    sim.load_layout([Placement(CUBE, 0.0, 0.0, 0.0)])
    with pytest.raises(ValueError, match="window_s must be positive"):
        sim.settle(window_s=0.0)


def test_a_push_ends_with_the_push_window_not_the_reset_window(sim):
    """The rest check after a push lasts ``sim.push_rest_check_s``: a push that touches nothing costs exactly the
    longer window's extra steps when the window grows."""
    import dataclasses

    steps, settings = [], sim.s
    try:
        for window in (0.25, 0.5):
            sim.s = dataclasses.replace(settings, push_rest_check_s=window)
            sim.load_layout([Placement(CUBE, 0.1, 0.1, 0.0)])
            r = sim.push(-0.1, -0.1, 0.0)  # along +x at y = -0.1: far from the cube
            assert not r.blocked and max(r.moved_m.values()) < 1e-6
            steps.append(r.physics_steps)
    finally:
        sim.s = settings
    assert steps[1] - steps[0] == round(0.25 / settings.timestep_s)


def test_scene_after_a_push_is_at_rest(sim):
    rng = np.random.default_rng(0)
    moved = []
    for seed in range(3):
        sim.reset_scene(15, seed=seed, split="test")
        obs = sim.observe()
        for k in list(sim.objects)[:3]:
            state = sim.save_state()
            ys, xs = np.nonzero(obs.label == k)
            if not len(ys):
                continue
            cx, cy = sim.space.pixel_to_xy(ys.mean(), xs.mean())
            th = rng.uniform(0, 2 * np.pi)
            r = sim.push(float(cx - 0.06 * np.cos(th)), float(cy - 0.06 * np.sin(th)), th, obs=obs)
            if not r.blocked:
                moved.append(moved_when_woken_mm(sim))
            sim.restore_state(state)
            sim.release_state(state)
    assert moved and max(moved) <= 2.0, moved


@pytest.mark.slow
@pytest.mark.parametrize("split", ["train", "test"])
def test_many_reset_scenes_are_really_at_rest(sim, split):
    """The same check over 20 seeds per object count, both object splits (minutes: -m slow)."""
    worst = max(moved_when_woken_mm((sim.reset_scene(n, seed=100 + seed, split=split), sim)[1])
                for n in (5, 10, 15, 20, 25) for seed in range(20))
    assert worst <= 2.0


@pytest.mark.slow
def test_many_pushed_scenes_are_really_at_rest():
    """61 unblocked pushes on 30 test scenes (``epg.bench.rest_check``, the default window after a push): none
    leaves a scene that moves more than 2 mm when woken."""
    from epg.bench.rest_check import LIMIT_MM, run

    r = run(scenes=30, pushes_per_scene=4)
    assert r["pushes"] >= 50, r  # enough pushes ran unblocked for the check to mean something
    assert r["max_mm"] <= LIMIT_MM, r


def test_rest_check_of_a_window_without_a_step_is_not_rest(sim):
    """A trail with only the window's start shows nothing about rest (and divides by no time)."""
    sim.load_layout([Placement(CUBE, 0.0, 0.0, 0.0)])
    assert not sim._still_at_end([(0, np.zeros((1, 3)))])
