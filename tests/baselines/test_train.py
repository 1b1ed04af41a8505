"""Training the baselines in the simulator: the stages, which net learns when, rewards and relabelling."""

import numpy as np
import pytest
import torch

from epg.baselines.nets import BaselineNets
from epg.baselines.network import QNetSettings
from epg.baselines.settings import BaselineSettings
from epg.baselines.train import BaselineTrainer
from epg.sim.config import SimSettings
from epg.sim.env import PushGraspSim
from epg.sim.masks import SimMasks

SMALL = QNetSettings(stem_width=4, growth=4, layers_per_block=(1,), head_width=4)


def test_the_stages_split_the_budget_and_alternate():
    s = BaselineSettings(steps=100, grasp_fraction=0.4, push_fraction=0.3, alternate_every=10).validate()
    stages = [s.stage(i) for i in range(100)]
    assert stages[:40] == ["grasp"] * 40 and stages[40:70] == ["push"] * 30
    assert stages[70:80] == ["alternate_push"] * 10 and stages[80:90] == ["alternate_grasp"] * 10
    assert s.epsilon(0) == 0.5 and s.epsilon(100) == pytest.approx(0.1)
    with pytest.raises(ValueError, match="grasp_fraction"):
        BaselineSettings(grasp_fraction=0.8, push_fraction=0.5).validate()
    # a goal-agnostic Wang grasping any object would be told that lifting a non-goal object fails
    with pytest.raises(ValueError, match="wang_relaxed_grasp needs baselines.wang_goal_input"):
        BaselineSettings(wang_relaxed_grasp=True, wang_goal_input=False).validate()


def _weights(net):
    return torch.cat([p.detach().flatten() for p in net.parameters()]).clone()


@pytest.fixture(scope="module")
def sim():
    s = PushGraspSim(SimSettings(image_size=64, render_rgb=False))
    yield s
    s.close()


@pytest.mark.parametrize("goal_input", [True, False])
def test_each_stage_updates_only_its_net_and_every_action_is_a_row(sim, goal_input):
    torch.manual_seed(0)
    nets = BaselineNets("xu2021" if goal_input else "wang2022", goal_input, SMALL).eval()
    # threshold above any Q: the push stage pushes until the limit (2), so both kinds of action happen
    s = BaselineSettings(steps=12, grasp_fraction=0.25, push_fraction=0.75, grasp_q_threshold=5.0, max_pushes=2,
                         min_objects=5, max_objects=6).validate()
    trainer = BaselineTrainer(sim, nets, s, 0.1, 0.12, np.random.default_rng(0), SimMasks())
    g0, p0 = _weights(nets.grasp), _weights(nets.push)
    seen, after_grasp_stage = [], []

    def on_step(row):
        seen.append((row["stage"], row["kind"], not torch.equal(_weights(nets.grasp), g0),
                     not torch.equal(_weights(nets.push), p0)))
        if len(seen) == 3:
            after_grasp_stage.append(_weights(nets.grasp))

    history = trainer.run(on_step)
    assert len(history) == 12 and [h["stage"] for h in history] == ["grasp"] * 3 + ["push"] * 9
    assert all(h["kind"] == "grasp" for h in history[:3])
    assert {h["kind"] for h in history[3:]} == {"push", "grasp"}
    # the grasp stage trains the grasp net only; the push stage trains the push net only, the grasp net frozen
    assert seen[2][2] and not seen[2][3]
    assert torch.equal(after_grasp_stage[0], _weights(nets.grasp)) and seen[-1][3]
    for h in history:
        if h["kind"] == "push":
            assert h["reward"] in (-0.5, 0.0, 0.5) and np.isfinite(h["loss"])
        else:
            assert h["success"] in (0.0, 1.0) and h["lifted_any"] in (0.0, 1.0)


def test_the_push_stage_leaves_the_grasp_net_as_the_grasp_stage_left_it(sim):
    torch.manual_seed(1)
    nets = BaselineNets("xu2021", True, SMALL).eval()
    s = BaselineSettings(steps=8, grasp_fraction=0.0, push_fraction=1.0, grasp_q_threshold=5.0, max_pushes=3,
                         min_objects=5, max_objects=6).validate()
    g0 = _weights(nets.grasp)
    history = BaselineTrainer(sim, nets, s, 0.1, 0.12, np.random.default_rng(1), SimMasks()).run()
    assert any(h["kind"] == "grasp" for h in history) and any(h["kind"] == "push" for h in history)
    assert torch.equal(_weights(nets.grasp), g0)  # the discriminator is frozen (Xu Sec. III-B)


class _FakeSim:
    """Two objects on a 32 px table; grasps and pushes scripted by the test."""

    def __init__(self, grasp_lifts=0, push_moves=True):
        from types import SimpleNamespace

        from epg.action_space import ActionSpace

        self.space = ActionSpace(image_size=32)
        self.objects = {1: None, 2: None}
        self.grasp_lifts, self.push_moves = grasp_lifts, push_moves
        height, label = np.zeros((32, 32), np.float32), np.zeros((32, 32), np.int64)
        height[12:18, 12:18], label[12:18, 12:18] = 0.03, 1
        height[12:18, 19:24], label[12:18, 19:24] = 0.03, 2
        self.obs = SimpleNamespace(height_m=height, label=label)
        self._ns = SimpleNamespace

    def observe(self):
        return self.obs

    def grasp(self, x, y, theta, target=None, obs=None, execute=True):
        lifted = self.grasp_lifts
        return self._ns(success=lifted == target and lifted != 0, lifted=lifted)

    def push(self, x, y, theta, obs=None):
        return self._ns(blocked=False, moved_m={1: 0.05 if self.push_moves else 0.0}, left_workspace=[])

    def remove_object(self, k):
        self.objects.pop(k, None)


class _Labels:
    def labels(self, obs):
        return obs.label


def _trainer(sim, **kw):
    torch.manual_seed(0)
    nets = BaselineNets("xu2021", True, SMALL).eval()
    s = BaselineSettings(steps=10, **kw).validate()
    t = BaselineTrainer(sim, nets, s, 0.1, 0.12, np.random.default_rng(0), _Labels())
    calls = []
    t.learner.update = lambda kind, samples: calls.append((kind, samples)) or 0.0
    return t, calls


def test_a_grasp_that_lifts_another_object_is_relabelled_with_that_goal():
    sim = _FakeSim(grasp_lifts=2)
    t, calls = _trainer(sim)
    obs = sim.observe()
    goal = obs.label == 1
    row = t._grasp(1, obs, obs.label, goal, t.nets.grasp_maps(obs.height_m, goal, sim.space), "grasp", 0.0)
    (kind, samples), = calls
    assert kind == "grasp" and row["success"] == 0.0 and row["lifted_any"] == 1.0
    assert [s.target for s in samples] == [0.0, 1.0]  # the goal's sample fails; the relabelled one succeeds
    assert samples[0].goal[14, 14] and not samples[0].goal[14, 20] and samples[1].goal[14, 20]
    assert samples[0].action == samples[1].action
    # in a push stage the grasp net is frozen: nothing is learned from the grasp
    t._grasp(1, obs, obs.label, goal, t.nets.grasp_maps(obs.height_m, goal, sim.space), "push", 0.0)
    assert len(calls) == 1


@pytest.mark.parametrize("moves, gain, reward", [(False, 0.0, -0.5), (True, 0.05, 0.0), (True, 0.3, 0.5)])
def test_push_reward_and_target(moves, gain, reward, monkeypatch):
    sim = _FakeSim(push_moves=moves)
    t, calls = _trainer(sim, push_gain_margin=0.1, gamma=0.5)
    obs = sim.observe()
    goal = obs.label == 1
    q_before = 0.2
    import epg.baselines.train as train_mod

    monkeypatch.setattr(train_mod, "best_grasp_in_mask", lambda q, m, s: type("C", (), {"q": q_before + gain})())
    cands = np.zeros((18, 32, 32), bool)
    cands[0, 15, 8] = True
    row, _, _ = t._push(1, obs, obs.label, goal, q_before, cands, "push", 0.0)
    (kind, (sample,)), = calls
    assert kind == "push" and row["reward"] == reward and sample.action == (0, 15, 8)
    assert sample.target == pytest.approx(reward + 0.5 * (q_before + gain))
    assert t.stale == (0 if moves else 1)


def test_alternating_stages_train_one_net_at_a_time():
    sim = _FakeSim(grasp_lifts=1)
    t, calls = _trainer(sim)
    obs = sim.observe()
    goal = obs.label == 1
    q = t.nets.grasp_maps(obs.height_m, goal, sim.space)
    cands = np.zeros((18, 32, 32), bool)
    cands[0, 15, 8] = True
    t._grasp(1, obs, obs.label, goal, q, "alternate_push", 0.0)
    t._push(1, obs, obs.label, goal, 0.1, cands, "alternate_grasp", 0.0)
    assert calls == []
    t._grasp(1, obs, obs.label, goal, q, "alternate_grasp", 0.0)
    t._push(1, obs, obs.label, goal, 0.1, cands, "alternate_push", 0.0)
    assert [k for k, _ in calls] == ["grasp", "push"]


@pytest.mark.parametrize("relaxed", [False, True])
def test_wang_grasps_on_the_goal_mask_as_its_code_unless_relaxed(relaxed):
    # Wang's public code multiplies the grasp Q by the goal mask in every stage: its training grasps, greedy or
    # explored, land on the goal; its paper's relaxation (a setting) acts on the peak over all objects
    sim = _FakeSim(grasp_lifts=0)
    torch.manual_seed(0)
    nets = BaselineNets("wang2022", relaxed, SMALL).eval()  # the relaxation needs the mask-input variant
    s = BaselineSettings(steps=10, wang_relaxed_grasp=relaxed, wang_goal_input=relaxed).validate()
    t = BaselineTrainer(sim, nets, s, 0.1, 0.12, np.random.default_rng(0), _Labels())
    calls = []
    t.learner.update = lambda kind, samples: calls.append((kind, samples)) or 0.0
    obs = sim.observe()
    goal = obs.label == 1
    q = nets.grasp_maps(obs.height_m, goal, sim.space)
    for _ in range(40):
        t._grasp(1, obs, obs.label, goal, q, "grasp", 1.0)  # epsilon 1: every grasp explores
    on = {int(obs.label[a.action[1], a.action[2]]) for _, samples in calls for a in samples}
    assert on == ({1, 2} if relaxed else {1})


def test_a_goal_agnostic_net_gets_no_relabelled_sample():
    # without the goal channel both goals' samples would be the same input with opposite labels
    sim = _FakeSim(grasp_lifts=2)
    torch.manual_seed(0)
    nets = BaselineNets("wang2022", False, SMALL).eval()
    t = BaselineTrainer(sim, nets, BaselineSettings(steps=10).validate(), 0.1, 0.12, np.random.default_rng(0),
                        _Labels())
    calls = []
    t.learner.update = lambda kind, samples: calls.append((kind, samples)) or 0.0
    obs = sim.observe()
    goal = obs.label == 1
    t._grasp(1, obs, obs.label, goal, nets.grasp_maps(obs.height_m, goal, sim.space), "grasp", 0.0)
    (kind, samples), = calls
    assert [s.target for s in samples] == [0.0]
