"""One implementation each of what the policies, the bandit and the evaluation share (issue 18): clearing's target
(``best_target``), the mask source named by a setting, the "did anything move" thresholds and the two scene
seeds; and the push-gain check's scenes, dropped fewer times, give the same records as before."""

import numpy as np
import pytest
import torch

from epg.action_space import ActionSpace
from epg.baselines.nets import BaselineNets
from epg.baselines.network import QNetSettings
from epg.baselines.policy import QGraspModule, QPushGraspPolicy
from epg.policy.decision import PushGraspPolicy, best_target
from epg.policy.grasp_module import EPGGraspModule
from epg.policy.grasping import best_grasp_in_mask
from epg.sim.config import SimSettings

SPACE = ActionSpace(image_size=32)
SMALL = QNetSettings(stem_width=4, growth=4, layers_per_block=(1,), head_width=4)


def _scene():
    height = np.zeros((32, 32), np.float32)
    labels = np.zeros((32, 32), np.uint8)
    for k, (r, c, h) in enumerate([(4, 4, 0.03), (4, 18, 0.05), (18, 6, 0.02), (20, 20, 0.04)], 1):
        height[r:r + 6, c:c + 7], labels[r:r + 6, c:c + 7] = h, k
    labels[30:32, 0:2] = 5  # a 4 px sliver: below a min_area_px of 10
    height[30:32, 0:2] = 0.01
    return height, labels


def _epg_module(tiny_checkpoints):
    from epg.models.checkpoint import load_checkpoint

    return EPGGraspModule(load_checkpoint(tiny_checkpoints["graspnet"])[0],
                          load_checkpoint(tiny_checkpoints["criticnet"])[0], SPACE, 16)


def _q_module(goal_input, seed=0):
    torch.manual_seed(seed)
    return QGraspModule(BaselineNets("xu2021" if goal_input else "wang2022", goal_input, SMALL).eval(), SPACE)


def test_both_rules_pick_clearings_target_with_the_one_function(tiny_checkpoints):
    assert QPushGraspPolicy.best_target is PushGraspPolicy.best_target  # no second implementation
    height, labels = _scene()
    for grasp in (_epg_module(tiny_checkpoints), _q_module(True), _q_module(False)):
        for min_area in (1, 10, 100):
            want = best_target(grasp, SPACE, height, labels, min_area)
            assert PushGraspPolicy(grasp, None, SPACE, 0.1, 0.8, 0).best_target(height, labels, min_area) == want
            assert QPushGraspPolicy(grasp, None, SPACE, 0.1, 0.8, 0).best_target(height, labels, min_area) == want
        assert best_target(grasp, SPACE, height, 0 * labels) == 0
    assert best_target(_q_module(True), SPACE, height, labels, 100) == 0  # no mask of 100 px


def test_clearing_ranks_masks_as_before(tiny_checkpoints):
    """EPG: each mask's best GraspNet entry, as ``propose`` finds it (the former ``hasattr(graspnet)`` branch);
    a baseline: its grasp Q with all objects as the goal (the former ``isinstance(QGraspModule)`` branch)."""
    height, labels = _scene()
    ids = [1, 2, 3, 4]

    def first_best(values):  # the lower id on a tie, as both former implementations
        return max(ids, key=lambda k: (values[k], -k))

    epg = _epg_module(tiny_checkpoints)
    q = {k: epg.propose(height, labels, k).q for k in ids}
    assert best_target(epg, SPACE, height, labels, 10) == first_best(q)
    for goal_input in (True, False):
        g = _q_module(goal_input, seed=3)
        maps = g.nets.grasp_maps(height, labels > 0, SPACE)
        q = {k: best_grasp_in_mask(maps, labels == k, SPACE).q for k in ids}
        assert best_target(g, SPACE, height, labels, 10) == first_best(q)


def test_a_setting_names_its_mask_source_and_an_unknown_name_is_refused():
    from epg.evaluation.settings import MASK_SOURCES as EVAL_NAMES
    from epg.sim.masks import MASK_SOURCES, DepthEdgeMasks, SimMasks, mask_source
    from epg.train.push_settings import PushSettings

    assert type(mask_source("sim")) is SimMasks and mask_source("depth") == DepthEdgeMasks()
    assert set(MASK_SOURCES) == set(EVAL_NAMES)
    for name in MASK_SOURCES:
        PushSettings(masks=name).validate()
    with pytest.raises(ValueError, match=r"unknown mask source 'sam2'; known: 'sim', 'depth'"):
        mask_source("sam2")


def test_the_stillness_thresholds_and_scene_seeds_have_one_definition_each():
    import epg.baselines.train as baseline_train
    import epg.evaluation.push_gain as push_gain
    import epg.evaluation.push_gain_tasks as push_gain_tasks
    import epg.evaluation.tasks as tasks
    import epg.policy.episodes as episodes

    assert (episodes.STILL_OBJECT_M, episodes.STILL_HEIGHT_M) == (0.001, 0.002)  # the values the results used
    assert baseline_train.STILL_OBJECT_M is episodes.STILL_OBJECT_M
    assert episodes.unchanged.__defaults__ == (episodes.STILL_HEIGHT_M,)
    # the evaluation decides "nothing moved" only through the episodes' rule
    assert tasks.futile_after is episodes.futile_after and tasks.kept_if_unchanged is episodes.kept_if_unchanged
    assert not hasattr(tasks, "unchanged")
    for module in (episodes, baseline_train, tasks):
        assert not hasattr(module, "STILL_M")
    assert (tasks.TABLE_SCENES_SEED, push_gain.PUSH_GAIN_SCENES_SEED) == (424242, 515151)
    assert push_gain_tasks.CheckSetup.__dataclass_fields__["seed"].default == push_gain.PUSH_GAIN_SCENES_SEED
    assert not hasattr(tasks, "EVAL_SEED") and not hasattr(push_gain, "EVAL_SEED")
    # what counts as table in a height map: one threshold for the simulator's grasp checks and the push candidates
    import epg.action_space as action_space
    import epg.policy.pushing as pushing
    import epg.sim.actions as actions

    assert action_space.TABLE_HEIGHT_M == 0.004
    assert pushing.TABLE_HEIGHT_M is actions.TABLE_HEIGHT_M is action_space.TABLE_HEIGHT_M
    for module in (pushing, actions):
        assert not hasattr(module, "FREE_HEIGHT_M") and not hasattr(module, "EMPTY_HEIGHT_M")
    # a baseline's checkpoint loader is named in the registry only
    assert not hasattr(tasks, "BASELINE_LOADER")


def _scene_targets_with_every_reset(env, pushnet, pushers, scene, n_objects, seed):
    """The push-gain check's scene loop as it was (futile pushes excluded, as there since), with a drop before
    listing the objects, before each target and before each pusher: the reference for the loop that drops fewer
    times."""
    scene_seed = seed + scene
    env.new_scene(n_objects, seed=scene_seed)
    out = []
    for obj in sorted(env.sim.objects):
        env.new_scene(n_objects, seed=scene_seed)
        first = env.episode_for(obj)
        if first is None:
            continue
        record, mismatches = {"scene": scene, "object": obj, "before": first.before.score}, 0
        for name, choose in pushers.items():
            env.new_scene(n_objects, seed=scene_seed)
            ep = env.episode_for(obj)
            if ep is None or ep.before != first.before:
                mismatches += 1
                if ep is None:
                    record[name] = {"success": False, "pushes": []}
                    continue
            rng = np.random.default_rng([seed, scene, obj])
            while not ep.done:  # pushes that moved nothing are not repeated (the episode's ``futile``)
                choice = choose(ep, pushnet, rng)
                if choice is None:
                    break
                env.push(ep, choice)
            record[name] = {"success": bool(ep.before.success), "pushes": [(c.x, c.y, c.theta) for c, *_ in
                                                                            ep.history]}
        env.imagined.clear()
        out.append({"record": record, "mismatches": mismatches, "pictures": []})
    return out


def test_the_push_gain_scenes_give_the_same_records_with_fewer_drops(tiny_checkpoints):
    from epg.evaluation.push_gain import pushnet_pusher, random_pusher, scene_targets
    from epg.models.checkpoint import load_checkpoint
    from epg.policy.episodes import PushEpisodes
    from epg.policy.imagination import GraspImagination
    from epg.sim.env import PushGraspSim
    from epg.sim.masks import SimMasks

    sim_s = SimSettings(image_size=32, render_rgb=False)
    pushnet = load_checkpoint(tiny_checkpoints["pushnet"], train=True)[0]
    with PushGraspSim(sim_s) as sim:
        grasp = _epg_module(tiny_checkpoints)
        grasp.criticnet.train()  # as the check runs it
        env = PushEpisodes(sim, GraspImagination(sim, grasp), SimMasks(), 2, 1, 1, "test", np.random.default_rng(0))
        d = sim_s.push_distance_m
        pushers = {"random": random_pusher(sim.space, d, 0.12), "pushnet": pushnet_pusher(sim.space, d, 0.12)}
        for scene in (0, 1):
            before = env.scenes
            now = scene_targets(env, pushnet, pushers, scene, 4, seed=515151)
            drops = env.scenes - before
            old = _scene_targets_with_every_reset(env, pushnet, pushers, scene, 4, seed=515151)
            assert now == old and sum(t["mismatches"] for t in now) == 0
            # one drop per object but the first, one per pusher but the first on each target (was 1 + 4 + 2 each)
            assert drops == 1 + 3 + len(now) * (len(pushers) - 1)
        assert any(t["record"]["pushnet"]["pushes"] for t in now)


class _StillEnv:
    """A bandit environment whose pushes move nothing (as ``PushEpisodes.push`` records a blocked push or one that
    moved nothing: the same observation, reward 0, the episode goes on to its push limit), except the pushes
    numbered in ``moving`` (1 = the first), after which the height map has changed."""

    def __init__(self, max_pushes: int, moving: tuple[int, ...] = ()):
        from types import SimpleNamespace

        self.max_pushes, self.moving, self.scenes, self.imagined = max_pushes, moving, 0, []
        self.sim = SimpleNamespace(objects={1: None})
        self.obs = SimpleNamespace(height_m=np.zeros((8, 8), np.float32))

    def new_scene(self, n_objects=None, seed=None):
        self.scenes += 1

    def episode_for(self, obj):
        from types import SimpleNamespace

        from epg.policy.episodes import Episode

        before = SimpleNamespace(success=False, score=0.1)
        return Episode(obj, self.obs, np.ones((8, 8), np.int64), 1, before)

    def push(self, ep, choice):
        from types import SimpleNamespace

        from epg.policy.episodes import futile_after

        ep.history.append((choice, 0.0, ep.before, ep.obs.height_m))
        ep.pushes += 1
        before = ep.obs.height_m
        if ep.pushes in self.moving:
            ep.obs = SimpleNamespace(height_m=ep.obs.height_m + 0.01)  # something moved: a new observation
        ep.futile = futile_after(ep.futile, choice.index, before, ep.obs.height_m)  # as PushEpisodes._record
        ep.done = ep.pushes >= self.max_pushes


def _greedy(seen: list, order: list):
    """A pusher that records the episode's exclusions and takes the first push of ``order`` not excluded."""
    from epg.policy.pushing import PushChoice

    def choose(ep, pushnet, rng):
        exclude = ep.futile
        seen.append(set(exclude))
        best = next((i for i in order if i not in exclude), None)
        return None if best is None else PushChoice(0.0, 0.0, 0.0, best, 1.0)
    return choose


def test_the_push_gain_check_does_not_repeat_a_push_that_moved_nothing():
    """The check's loop over an episode: its pushers see the episode's exclusions as they grow and reset, and the
    episode ends when nothing is left to choose. Without the exclusion a greedy PushNet, deterministic on an
    unchanged scene, spent the rest of its pushes repeating it: in the default run's check 57 of the twin's 129
    pushes (12 of EPG's 70) repeated the push before them, random pushes none. The pieces are tested on the real
    code: ``PushEpisodes`` keeping ``Episode.futile`` (tests/train/test_bandit.py) and the pushers taking it off
    their candidates (below); the env here keeps it as ``PushEpisodes._record`` does."""
    from epg.evaluation.push_gain import scene_targets

    order = [(0, 1, 1), (1, 2, 2), (2, 3, 3), (3, 4, 4)]
    seen = []
    out = scene_targets(_StillEnv(max_pushes=3), None, {"pushnet": _greedy(seen, order)}, scene=0, n_objects=1)
    assert len(out[0]["record"]["pushnet"]["pushes"]) == 3
    assert seen == [set(), {(0, 1, 1)}, {(0, 1, 1), (1, 2, 2)}]
    # a push that moved something clears the exclusions: the scene is new, so every push is worth trying again
    seen = []
    scene_targets(_StillEnv(max_pushes=4, moving=(2,)), None, {"pushnet": _greedy(seen, order)}, 0, 1)
    assert seen == [set(), {(0, 1, 1)}, set(), {(0, 1, 1)}]
    # every candidate excluded: the episode ends there, before its push limit
    seen = []
    out = scene_targets(_StillEnv(max_pushes=5), None, {"pushnet": _greedy(seen, order[:2])}, 0, 1)
    assert len(out[0]["record"]["pushnet"]["pushes"]) == 2 and len(seen) == 3


def test_the_checks_pushers_never_choose_an_excluded_push():
    """``random_pusher`` and ``pushnet_pusher`` take the episode's ``futile`` pushes off their candidates: PushNet's
    best push when it is not excluded, another when it is; random pushes only ever the one candidate left."""
    from types import SimpleNamespace

    from epg.evaluation.push_gain import pushnet_pusher, random_pusher
    from epg.policy.episodes import NO_GRASP, Episode
    from epg.policy.pushing import push_candidates

    height, labels = _scene()
    ep = Episode(object_id=2, obs=SimpleNamespace(height_m=height), labels=labels, target=2, before=NO_GRASP)
    cands = push_candidates(height, labels == 2, SPACE, 0.1, reach_m=0.12)
    idx = [tuple(int(v) for v in i) for i in np.argwhere(cands)]
    assert len(idx) > 2
    peak = idx[len(idx) // 2]

    class PeakNet(torch.nn.Module):
        def forward(self, height, target_mask, labels, target_id):
            q = torch.zeros(1, SPACE.n_push, *height.shape[-2:])
            q[0, peak[0], peak[1], peak[2]] = 1.0
            return q

    greedy = pushnet_pusher(SPACE, 0.1, 0.12)
    rng = np.random.default_rng(0)
    assert greedy(ep, PeakNet(), rng).index == peak
    ep.futile = frozenset({peak})
    assert greedy(ep, PeakNet(), rng).index != peak
    rand = random_pusher(SPACE, 0.1, 0.12)
    ep.futile = frozenset(idx[1:])
    for seed in range(5):
        assert rand(ep, None, np.random.default_rng(seed)).index == idx[0]
    ep.futile = frozenset(idx)
    assert rand(ep, None, rng) is None

