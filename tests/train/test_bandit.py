"""Step 2: the bandit's episode logic, its rewards and edge cases, the Huber target, the critic fine-tune trap."""

import numpy as np
import pytest
import torch

from epg.action_space import ActionSpace
from epg.models.configuration import ModelSettings
from epg.models.factory import build_criticnet, build_pushnet
from epg.policy.episodes import PushEpisodes, Transition
from epg.policy.grasping import GraspChoice
from epg.policy.imagination import GraspImagination
from epg.policy.pushing import PushChoice, choose_push, push_candidates
from epg.sim.config import SimSettings
from epg.sim.constrained import constrained_case
from epg.sim.env import Placement, PushGraspSim
from epg.sim.masks import SimMasks
from epg.sim.objects import ObjectSpec
from epg.train.push_learner import CriticFineTuner, PushLearner, huber
from epg.train.push_settings import PushSettings

CUBE = ObjectSpec("box_test_cube", "box", "test", (0.015, 0.015, 0.015), 0.1)


class AcrossAxisGrasp:
    """A scripted grasp module: the target's mask centre, jaws closing along a fixed angle; constant score."""

    def __init__(self, space: ActionSpace, theta: float, score: float = 0.3):
        self.space, self.theta, self.value = space, theta, score

    def propose(self, height, labels, target):
        rows, cols = np.nonzero(labels == target)
        if not len(rows):
            return None
        x, y = self.space.pixel_to_xy(rows.mean(), cols.mean())
        return GraspChoice(float(x), float(y), self.theta, (0, int(rows.mean()), int(cols.mean())), 0.5)

    def score(self, height, labels, target, choice):
        return self.value


@pytest.fixture(scope="module")
def bsim():
    s = PushGraspSim(SimSettings(render_rgb=False))
    yield s
    s.close()


def _env(sim, grasp, max_pushes=5, remove_fallen=True):
    return PushEpisodes(sim, GraspImagination(sim, grasp), SimMasks(), max_pushes, 5, 10, "test",
                        np.random.default_rng(0), remove_fallen=remove_fallen)


def test_a_push_that_frees_a_boxed_in_target_gets_reward_one_and_ends_the_episode(bsim):
    cc = constrained_case(1, seed=0)  # a slot: the target cannot be grasped until pushed out of it
    bsim.load_layout(cc.placements)
    across = cc.placements[0].yaw + np.pi / 2  # jaws across the slot: blocked by its walls until the push
    env = _env(bsim, AcrossAxisGrasp(bsim.space, across))
    ep = env.episode_for(1)
    assert ep is not None and not ep.before.success and not ep.done
    x, y, th = cc.freeing_push
    t = env.push(ep, PushChoice(x, y, th, (0, 0, 0), float("nan")))
    assert t.reward == 1.0 and ep.before.success and ep.done and ep.pushes == 1
    assert len(env.imagined) == 2 and env.imagined[-1][-1] is True  # both imagined grasps, for the critic


def _lone_cube(sim, x=0.0, y=0.0):
    sim.load_layout([Placement(CUBE, x, y, 0.0), Placement(CUBE, -0.12, -0.12, 0.0)])


class NeverGrasp(AcrossAxisGrasp):
    def propose(self, height, labels, target):
        c = super().propose(height, labels, target)
        return None if c is None else GraspChoice(c.x + 0.3, c.y, c.theta, c.index, c.q)  # off the image: fails


class CountingScore(NeverGrasp):
    """Fails every grasp; its score goes up each time it is asked, so a re-imagined grasp would change reward."""

    def __init__(self, space):
        super().__init__(space, 0.0)
        self.calls = 0

    def score(self, height, labels, target, choice):
        self.calls += 1
        return 0.1 * self.calls


def test_a_push_that_moves_nothing_gets_reward_zero_and_the_episode_goes_on(bsim):
    _lone_cube(bsim)
    grasp = CountingScore(bsim.space)
    env = _env(bsim, grasp)
    ep = env.episode_for(1)
    poses = bsim.object_poses()
    t = env.push(ep, PushChoice(0.1, 0.15, 0.0, (0, 0, 0), float("nan")))  # in empty space, away from both cubes
    assert t.reward == 0.0 and not ep.done and ep.pushes == 1 and grasp.calls == 1
    assert all(np.allclose(poses[k][0], bsim.object_poses()[k][0], atol=1e-4) for k in poses)
    t = env.push(ep, PushChoice(-0.06, 0.0, 0.0, (0, 0, 0), float("nan")))  # through the cube at the centre
    assert grasp.calls == 2 and t.reward == pytest.approx(0.1)  # the scene changed: imagined again


def test_an_episode_excludes_the_pushes_that_moved_nothing_until_one_moves_something(bsim):
    """``Episode.futile``: what every push-choosing rule (bandit, check, evaluation) keeps off its candidates."""
    _lone_cube(bsim)
    env = _env(bsim, CountingScore(bsim.space))
    ep = env.episode_for(1)
    assert ep.futile == frozenset()
    env.push(ep, PushChoice(0.1, 0.15, 0.0, (0, 1, 1), float("nan")))  # in empty space: moves nothing
    env.push(ep, PushChoice(0.1, -0.15, 0.0, (3, 2, 2), float("nan")))
    assert ep.futile == {(0, 1, 1), (3, 2, 2)} and not ep.done
    mask = ep.labels == ep.target
    every = push_candidates(ep.obs.height_m, mask, bsim.space, 0.1)
    k, r, c = (int(v) for v in np.argwhere(every)[0])
    kept = push_candidates(ep.obs.height_m, mask, bsim.space, 0.1, exclude=ep.futile | {(k, r, c)})
    assert not kept[k, r, c] and kept.sum() == every.sum() - 1
    env.push(ep, PushChoice(-0.06, 0.0, 0.0, (5, 3, 3), float("nan")))  # through the cube: the scene is new
    assert ep.futile == frozenset()


def test_target_pushed_out_of_the_workspace_ends_with_minus_its_score_and_is_taken_out(bsim):
    _lone_cube(bsim, x=0.17)
    env = _env(bsim, NeverGrasp(bsim.space, 0.0, score=0.4))
    ep = env.episode_for(1)
    t = env.push(ep, PushChoice(0.12, 0.0, 0.0, (0, 0, 0), float("nan")))  # shoves it over the +x edge
    assert ep.done and ep.target == 0 and t.reward == pytest.approx(-0.4)
    assert 1 not in bsim.objects  # objects off the table leave the scene


def test_push_max_zero_means_episodes_end_before_any_push(bsim):
    cc = constrained_case(1, seed=0)
    bsim.load_layout(cc.placements)
    env = _env(bsim, AcrossAxisGrasp(bsim.space, cc.placements[0].yaw + np.pi / 2), max_pushes=0)
    ep = env.episode_for(1)
    assert ep.done and ep.pushes == 0
    with pytest.raises(RuntimeError, match="finished episode"):
        env.push(ep, PushChoice(*cc.freeing_push, (0, 0, 0), float("nan")))
    with pytest.raises(ValueError, match="push.max must be >= 0"):
        PushSettings(max=-1).validate()


def test_candidates_start_on_free_table_near_the_target_and_run_into_something(bsim):
    _lone_cube(bsim)
    obs = bsim.observe()
    cands = push_candidates(obs.height_m, obs.label == 1, bsim.space, 0.10)
    assert cands.any()
    k, r, c = np.nonzero(cands)
    assert (obs.height_m[r, c] < 0.004).all()  # the start pixel is table
    rng = np.random.default_rng(0)
    choice = choose_push(None, cands, bsim.space, 1.0, rng)
    assert cands[choice.index] and np.isnan(choice.q)
    q = np.zeros(cands.shape, np.float32)
    q[tuple(np.argwhere(cands)[5])] = 3.0
    best = choose_push(q, cands, bsim.space, 0.0, rng)
    assert best.index == tuple(np.argwhere(cands)[5]) and best.q == 3.0


def test_candidate_pushes_point_at_the_object():
    """A +x push (channel 0) starts left of a lone cube, a -x push (channel 9) right of it, an 80-degree push
    (channel 4, up the image) below it."""
    space = ActionSpace(image_size=64, workspace_m=0.4)
    height = np.zeros((64, 64), np.float32)
    height[30:34, 30:34] = 0.03
    cands = push_candidates(height, height > 0, space, 0.10)
    assert cands[0].any() and cands[9].any() and cands[4].any()
    assert np.nonzero(cands[0])[1].max() < 30 and np.nonzero(cands[9])[1].min() > 33
    assert np.nonzero(cands[4])[0].min() > 33


def _towards_target(t: Transition, space: ActionSpace) -> float:
    """How far the target's centre lies ahead of the push start along the push direction (pixels)."""
    k, row, col = t.action
    rows, cols = np.nonzero(t.labels == t.target)
    th = space.push_index_to_angle(k)
    return float(np.array([rows.mean() - row, cols.mean() - col]) @ np.array([-np.sin(th), np.cos(th)]))


def test_rotated_training_samples_keep_the_push_aimed_at_the_target():
    space = ActionSpace(image_size=32, workspace_m=0.4)
    height = np.zeros((32, 32), np.float32)
    labels = np.zeros((32, 32), np.int64)
    height[14:18, 18:22], labels[14:18, 18:22] = 0.03, 1
    t = Transition(height, labels, 1, (0, 16, 12), 0.5)  # a +x push from left of the object
    assert _towards_target(t, space) > 5
    learner = PushLearner(build_pushnet(TINY), space, 1e-3, 1.0, 1, 4, augment=True, rng=np.random.default_rng(3))
    rotated = [learner._sample(t) for _ in range(12)]
    moved = [r for r in rotated if r.action != t.action]
    assert len(moved) >= 6
    for r in moved:
        assert _towards_target(r, space) > 4 and r.reward == t.reward and r.height.max() > 0.02


def test_the_twin_learns_from_the_whole_c6_orbit_of_each_sample():
    """With ``rotations=6`` a twin's sample becomes its six 60-degree rotations (what the C6 net gets for free)."""
    space = ActionSpace(image_size=32, workspace_m=0.4)
    height = np.zeros((32, 32), np.float32)
    labels = np.zeros((32, 32), np.int64)
    height[14:18, 14:18], labels[14:18, 14:18] = 0.03, 1
    t = Transition(height, labels, 1, (0, 16, 9), 0.5)  # a +x push from left of the centred object
    learner = PushLearner(build_pushnet(TINY), space, 1e-3, 1.0, 1, 4, augment=True, rng=np.random.default_rng(3),
                          rotations=6)
    orbit = learner._samples(t)
    assert len(orbit) == 6
    channels = sorted(r.action[0] for r in orbit)
    assert [(c - channels[0]) % 18 for c in channels] == [0, 3, 6, 9, 12, 15]
    for r in orbit:
        assert _towards_target(r, space) > 4 and r.reward == t.reward and (r.labels == 1).any()
    learner.add(t)
    assert np.isfinite(learner.update())
    with pytest.raises(ValueError, match="divide"):
        PushLearner(build_pushnet(TINY), space, 1e-3, 1.0, 1, 4, augment=True, rng=np.random.default_rng(0),
                    rotations=4)


def test_huber_is_the_paper_eq3():
    q, r = torch.tensor([0.0, 0.0]), torch.tensor([0.5, 3.0])
    expected = (0.5 * 0.5**2 + 1.0 * (3.0 - 0.5)) / 2
    assert float(huber(q, r, 1.0)) == pytest.approx(expected)


TINY = ModelSettings(image_size=32, push_unet1_widths=(2, 2), push_unet2_widths=(2, 2), push_graph_fields=2,
                     critic_widths=(2,))


@pytest.mark.parametrize("equivariant", [True, False])
def test_updates_move_the_chosen_q_towards_the_reward(equivariant):
    torch.manual_seed(0)
    settings = ModelSettings(**{**TINY.__dict__, "equivariant": equivariant})
    net = build_pushnet(settings)
    space = ActionSpace(image_size=32, workspace_m=0.4)
    learner = PushLearner(net, space, 1e-2, 1.0, 1, 10, augment=False, rng=np.random.default_rng(0))
    height = np.zeros((32, 32), np.float32)
    labels = np.zeros((32, 32), np.int64)
    height[12:18, 12:18], labels[12:18, 12:18] = 0.03, 1
    t = Transition(height, labels, 1, (4, 10, 20), 1.0)
    learner.add(t)

    def q_now():
        with torch.no_grad():
            h = torch.from_numpy(height)[None, None]
            lab = torch.from_numpy(labels)[None]
            return float(net(h, (lab == 1).float()[:, None], lab, torch.tensor([1]))[0, 4, 10, 20])

    start = abs(q_now() - 1.0)
    for _ in range(20):
        learner.update()
    assert abs(q_now() - 1.0) < 0.5 * start


def test_critic_fine_tuning_changes_its_eval_mode_output():
    """escnn caches filters in eval mode: fine-tuning must run in train mode and the eval output must follow."""
    torch.manual_seed(0)
    critic = build_criticnet(ModelSettings(image_size=32, critic_widths=(2,)))
    space = ActionSpace(image_size=32, workspace_m=0.4)
    height = np.zeros((32, 32), np.float32)
    labels = np.zeros((32, 32), np.int64)
    height[12:18, 12:18], labels[12:18, 12:18] = 0.03, 1
    x, y = space.pixel_to_xy(15, 15)
    choice = GraspChoice(float(x), float(y), 0.0, (0, 15, 15), 0.5)
    from epg.models.inputs import critic_inputs

    maps = torch.from_numpy(critic_inputs(height, labels, 1, (choice.x, choice.y, 0.0), space, 0))[None]
    critic.eval()
    with torch.no_grad():
        before = float(critic(maps))
    tuner = CriticFineTuner(critic, space, 0, 1e-2, 4, 10, np.random.default_rng(0))
    tuner.add(height, labels, 1, choice, True)
    assert tuner.update() is not None and tuner.update() is not None  # a second backward works too
    critic.eval()
    with torch.no_grad():
        after = float(critic(maps))
    assert after != before
    assert after > before  # trained towards success


def test_depth_only_masks_track_the_target_through_a_freeing_push(bsim):
    """With the depth-edge segmenter the target is whichever mask covers the simulator's object, before and after."""
    from epg.sim.masks import DepthEdgeMasks

    cc = constrained_case(1, seed=0)
    bsim.load_layout(cc.placements)
    env = PushEpisodes(bsim, GraspImagination(bsim, AcrossAxisGrasp(bsim.space, cc.placements[0].yaw + np.pi / 2)),
                       DepthEdgeMasks(), 5, 5, 10, "test", np.random.default_rng(0))
    ep = env.episode_for(1)
    assert ep is not None and ep.target > 0
    obs = bsim.observe()
    overlap = ((ep.labels == ep.target) & (obs.label == 1)).sum() / (obs.label == 1).sum()
    assert overlap > 0.5
    t = env.push(ep, PushChoice(*cc.freeing_push, (0, 0, 0), float("nan")))
    assert ep.target > 0 and t.reward == 1.0


def test_a_hidden_target_has_no_episode(bsim):
    _lone_cube(bsim)
    env = _env(bsim, NeverGrasp(bsim.space, 0.0))
    assert env.episode_for(99) is None  # no such object in view: nothing to push for


def test_episode_picture_highlights_nothing_when_the_target_has_no_mask():
    from epg.report.episodes import episode_picture

    space = ActionSpace(image_size=32, workspace_m=0.4)
    height = np.zeros((32, 32), np.float32)
    labels = np.zeros((32, 32), np.int64)
    gone = episode_picture(space, height, labels, 0, [], 0.1, scale=1)
    assert (gone[..., 0] == gone[..., 1]).all()  # grey table, no red tint
    labels[5:9, 5:9] = 1
    shown = episode_picture(space, height, labels, 1, [], 0.1, scale=1)
    assert shown[6, 6, 0] > shown[6, 6, 1] + 50


def test_the_bandit_never_chooses_again_a_push_that_moved_nothing():
    """``epg.train.push_train.train_push`` keeps ``Episode.futile`` off its candidates, as the evaluation does: a
    greedy step on an unchanged scene would otherwise repeat its last push, one wasted sample after another."""
    from types import SimpleNamespace

    from epg.policy.episodes import Episode, Transition, futile_after
    from epg.policy.pushing import push_candidates
    from epg.train.push_settings import PushSettings
    from epg.train.push_train import train_push

    space = ActionSpace(image_size=32)
    height = np.zeros((32, 32), np.float32)
    labels = np.zeros((32, 32), np.uint8)
    for k, (r, c) in enumerate([(4, 18), (18, 6), (12, 12)], 1):
        height[r:r + 6, c:c + 7], labels[r:r + 6, c:c + 7] = 0.03, k
    peak_first = np.argwhere(push_candidates(height, labels == 2, space, 0.1))
    assert len(peak_first) >= 4

    class RankedNet(torch.nn.Module):
        """Q falls along the candidates' order: a greedy choice takes the first one not excluded."""

        def forward(self, height, target_mask, labels, target_id):
            q = torch.zeros(1, space.n_push, *height.shape[-2:])
            for i, (k, r, c) in enumerate(peak_first):
                q[0, k, r, c] = 1.0 - i / len(peak_first)
            return q

    class StillEnv:
        """Every push moves nothing (``PushEpisodes`` keeps the same observation and updates ``futile``)."""

        sim = SimpleNamespace(space=space)
        imagined: list = []

        def next_episode(self):
            return Episode(1, SimpleNamespace(height_m=height), labels, 2, SimpleNamespace(success=False, score=0.1))

        def push(self, ep, choice):
            ep.history.append((choice, 0.0, ep.before, height))
            ep.futile = futile_after(ep.futile, choice.index, height, height)
            ep.pushes += 1
            ep.done = ep.pushes >= 4
            return Transition(height, labels, 2, choice.index, 0.0)

    chosen = []
    env = StillEnv()
    real_push = env.push
    env.push = lambda ep, choice: chosen.append(choice.index) or real_push(ep, choice)
    learner = SimpleNamespace(net=RankedNet(), add=lambda t: None, update=lambda: 0.0)
    critic = SimpleNamespace(add=lambda *a: None, update=lambda: None)
    settings = PushSettings(steps=8, epsilon_start=0.0, epsilon_end=0.0, reach_m=0.12)
    train_push(env, learner, critic, settings, 0.1, np.random.default_rng(0))
    first_four = [tuple(int(v) for v in i) for i in peak_first[:4]]
    assert chosen == first_four * 2  # each episode: its four best pushes in turn, none twice; a new episode anew


@pytest.mark.parametrize("equivariant", [True, False])
def test_the_twin_pushnet_updates_on_its_own_batch_size(bsim, equivariant):
    """``push.twin_batch_size`` sets the non-equivariant twin's replayed transitions per update; the C6 PushNet keeps
    ``push.batch_size``. An update draws that many transitions (the newest and replayed ones)."""
    from epg.train.bandit import bandit_env

    ps = PushSettings(batch_size=2, twin_batch_size=5, replay_size=20)
    ms = ModelSettings(**{**TINY.__dict__, "equivariant": equivariant})
    net = build_pushnet(ms)
    _, learner = bandit_env(bsim, AcrossAxisGrasp(bsim.space, 0.0), net, ps, ms, np.random.default_rng(0),
                            np.random.default_rng(1))
    assert learner.batch_size == (2 if equivariant else 5)
    space = ActionSpace(image_size=32, workspace_m=0.4)
    learner.space = space
    height = np.zeros((32, 32), np.float32)
    labels = np.zeros((32, 32), np.int64)
    height[14:18, 14:18], labels[14:18, 14:18] = 0.03, 1
    for i in range(3):
        learner.add(Transition(height, labels, 1, (i, 16, 9), 0.1 * i))
    seen = []
    learner._samples = lambda t: seen.append(t) or [t]
    assert np.isfinite(learner.update())
    assert len(seen) == learner.batch_size and seen[0] is learner.replay[-1]


def test_a_bandit_step_records_where_its_time_went(tmp_path):
    """``search_s`` (finding a target), ``choose_s``, ``push_s`` (the push and its imagined grasp) and ``learn_s``
    (the updates) of each step add up to its wall time, and the curve file has them."""
    import time
    from types import SimpleNamespace

    from epg.policy.episodes import Episode, Transition
    from epg.train.bandit import STEP_TIMES, write_curve
    from epg.train.push_settings import PushSettings
    from epg.train.push_train import train_push

    space = ActionSpace(image_size=32)
    height, labels = np.zeros((32, 32), np.float32), np.zeros((32, 32), np.uint8)
    height[12:18, 12:19], labels[12:18, 12:19] = 0.03, 1
    height[4:10, 18:25], labels[4:10, 18:25] = 0.03, 2

    class SlowEnv:
        sim = SimpleNamespace(space=space)
        imagined: list = []

        def next_episode(self):
            time.sleep(0.03)
            return Episode(1, SimpleNamespace(height_m=height), labels, 1, SimpleNamespace(success=False, score=0.1))

        def push(self, ep, choice):
            time.sleep(0.02)
            ep.pushes += 1
            ep.done = True  # one push per episode: every step searches anew
            return Transition(height, labels, 1, choice.index, 0.0)

    learner = SimpleNamespace(net=None, add=lambda t: None, update=lambda: time.sleep(0.01) or 0.0)
    critic = SimpleNamespace(add=lambda *a: None, update=lambda: None)
    settings = PushSettings(steps=3, epsilon_start=1.0, epsilon_end=1.0, reach_m=0.12)  # explore: no PushNet maps
    history = train_push(SlowEnv(), learner, critic, settings, 0.1, np.random.default_rng(0))
    for row in history:
        assert row["search_s"] >= 0.03 and row["push_s"] >= 0.02 and row["learn_s"] >= 0.01 and row["choose_s"] >= 0
    assert sum(sum(row[k] for k in STEP_TIMES) for row in history) == pytest.approx(history[-1]["wall_s"])
    write_curve(history, tmp_path)
    assert set(STEP_TIMES) <= set((tmp_path / "curve.csv").read_text().splitlines()[0].split(","))
