"""Clutter clearing's and the goal task's protocols (``epg.evaluation.tasks``) on a scripted stand-in for the
simulator: each end condition of clearing, the push cap between grasps, failed masks waiting, fallen objects not
counted, DR = removed / objects, and lost targets in the goal task's GSR denominator. The real decision rule
(``PushGraspPolicy``) runs on a grasp module and a PushNet without nets, so every step is known in advance."""

from types import SimpleNamespace

import numpy as np
import pytest
import torch

from epg.evaluation.results import summarize
from epg.evaluation.settings import EvalSettings
from epg.evaluation.tasks import Config, Context, Unit, clearing_round, goal_round
from epg.policy.decision import PushGraspPolicy
from epg.policy.grasping import GraspChoice
from epg.sim.camera import Observation
from epg.sim.config import SimSettings

SIZE = 32
SIM = SimSettings(image_size=SIZE)
SPACE = SIM.action_space
CORNERS = [(4, 4), (4, 20), (20, 4), (20, 20)]  # top-left pixel of object k = 1, 2, ...: 6 x 6 px boxes


class ScriptedSim:
    """Objects are 6 x 6 px boxes of a 32 px height map. ``grasps``: the outcome of each grasp in turn ("ok": the
    object under the jaws is lifted and taken out; "fail": nothing happens; "nudge": it fails but moves something),
    "fail" once the script is used up; ``knock_off``: {push number: object} pushed off the table by that push. Every
    push moves something (a pixel of the map changes). ``log`` records every action."""

    def __init__(self, grasps=(), knock_off=None):
        self.space, self.s = SPACE, SIM
        self.script, self.knock_off = list(grasps), dict(knock_off or {})
        self.log, self.pushes_done, self.redraws = [], 0, 0

    def reset_scene(self, n_objects, seed, objects="test"):
        self.objects = {k: CORNERS[k - 1] for k in range(1, n_objects + 1)}
        self.off, self.moves = set(), 0

    def observe(self):
        h, lab = np.zeros((SIZE, SIZE), np.float32), np.zeros((SIZE, SIZE), np.uint8)
        for k, (r, c) in self.objects.items():
            if k not in self.off:
                h[r:r + 6, c:c + 6], lab[r:r + 6, c:c + 6] = 0.03, k
        h[31, 31] = 0.003 * (self.moves % 2)  # "something moved": below table height, but a change of the map
        return Observation(h, lab)

    def outside_workspace(self):
        return sorted(self.off & set(self.objects))

    def remove_object(self, k):
        del self.objects[k]
        self.off.discard(k)

    def push(self, x, y, theta, obs=None):
        self.log.append("push")
        if self.pushes_done in self.knock_off:
            self.off.add(self.knock_off[self.pushes_done])
        self.pushes_done += 1
        self.moves += 1

    def grasp(self, x, y, theta, target=None, obs=None, execute=True):
        r, c = self.space.xy_to_pixel(x, y)
        under = int(self.observe().label[int(r), int(c)])
        outcome = self.script.pop(0) if self.script else "fail"
        self.log.append(("grasp", under, outcome))
        if outcome == "ok":
            del self.objects[under]
        elif outcome == "nudge":
            self.moves += 1
        return SimpleNamespace(success=outcome == "ok", reason="lifted" if outcome == "ok" else "missed")

    def save_state(self):
        return dict(self.objects), set(self.off), self.moves

    def restore_state(self, state):
        objects, off, self.moves = state
        self.objects, self.off = dict(objects), set(off)

    def release_state(self, state):
        pass


class RankedGrasps:
    """A grasp module without nets: the grasp is at the centre of the target's box, its score is ``score``, and
    GraspNet's value is higher for lower ids (so clearing's target is the lowest id it may choose)."""

    def __init__(self, score):
        self.s = score

    def propose(self, height, labels, target):
        rows, cols = np.nonzero(labels == target)
        if not len(rows):
            return None
        r, c = int(rows.min()) + 3, int(cols.min()) + 3
        x, y = SPACE.pixel_to_xy(r, c)
        return GraspChoice(float(x), float(y), 0.0, (0, r, c), 1.0 - target / 100)

    def score(self, height, labels, target, choice):
        return self.s

    def scene_grasp_map(self, height, labels):
        # the same values as ``propose``'s: 1 - id / 100 on each mask (clearing ranks the masks by them)
        return np.where(labels > 0, 1.0 - labels / 100, -np.inf)[None]


class FlatQ(torch.nn.Module):
    """A PushNet whose every push has the same value (the rule takes its first candidate)."""

    def forward(self, height, target_mask, labels, target):
        return torch.zeros(1, SPACE.n_push, SIZE, SIZE)


def _run(task, sim, n, *, tau, max_pushes, **settings):
    config = Config("scripted", "sim", max_pushes, tau)
    policy = PushGraspPolicy(RankedGrasps(0.5), FlatQ() if max_pushes else None, SPACE, SIM.push_distance_m, tau,
                             max_pushes)
    es = EvalSettings(object_counts=(n,), **settings).validate()
    ctx = Context(sim, {}, es, policies={config: policy})
    runner = clearing_round if task == "clearing" else goal_round
    out = runner(ctx, Unit(task, config, n, 0, 0))
    out.update(config=config.name, key=n, seed=0, round=0)
    return out


def _grasped(sim):
    return [entry[1] for entry in sim.log if entry != "push"]


def test_clearing_ends_after_five_failed_grasps_in_a_row():
    # a success in between starts the count again: fail, fail, ok, then five failures
    sim = ScriptedSim(["nudge", "nudge", "ok"] + ["nudge"] * 6)
    r = _run("clearing", sim, 4, tau=0.0, max_pushes=0)
    assert r["end"] == "failures"
    assert (r["grasps"], r["successes"], r["removed"], r["actions"], r["pushes"]) == (8, 1, 1, 8, 0)
    assert r["left"] == 3 and r["fallen"] == 0 and len(sim.script) == 1  # the ninth grasp was never tried


def test_clearing_ends_at_the_action_limit_and_caps_the_pushes_between_two_grasps():
    # tau 1: the rule pushes until push.max (2) pushes since the last grasp, then grasps; 3 x 2 objects = 6 actions
    sim = ScriptedSim(["nudge"] * 10)
    r = _run("clearing", sim, 2, tau=1.0, max_pushes=2)
    assert sim.log == ["push", "push", ("grasp", 1, "nudge"), "push", "push", ("grasp", 1, "nudge")]
    assert r["end"] == "action limit"
    assert (r["actions"], r["pushes"], r["grasps"], r["successes"], r["left"]) == (6, 4, 2, 0, 2)
    assert _run("clearing", ScriptedSim(), 2, tau=1.0, max_pushes=9, clearing_actions_per_object=2)["actions"] == 4


def test_a_mask_whose_grasp_failed_waits_until_something_moves():
    # object 1 is the preferred target; its failed grasp that moved something is retried, one that moved nothing
    # is not: then object 2, and with both waiting the episode ends
    sim = ScriptedSim(["nudge", "fail", "fail"])
    r = _run("clearing", sim, 2, tau=0.0, max_pushes=0)
    assert _grasped(sim) == [1, 1, 2]
    assert r["end"] == "only failed masks left" and r["grasps"] == 3 and r["left"] == 2
    # object 1 waits after its grasp moved nothing, until object 2's failed grasp moves something
    sim = ScriptedSim(["fail", "nudge", "fail", "fail"])
    assert _run("clearing", sim, 2, tau=0.0, max_pushes=0)["end"] == "only failed masks left"
    assert _grasped(sim) == [1, 2, 1, 2]


def test_fallen_objects_leave_the_scene_uncounted_and_dr_is_removed_over_objects():
    # the first push knocks object 3 off the table; two grasps lift objects 1 and 2: the table is clear
    sim = ScriptedSim(["ok", "ok"], knock_off={0: 3})
    r = _run("clearing", sim, 3, tau=1.0, max_pushes=1)
    assert sim.log == ["push", ("grasp", 1, "ok"), "push", ("grasp", 2, "ok")]
    assert r["end"] == "cleared" and r["left"] == 0
    assert (r["removed"], r["fallen"], r["successes"], r["grasps"], r["objects"]) == (2, 1, 2, 2, 3)
    s = summarize("clearing", [r])["scripted"]["3"]
    assert s["dr"]["rate"] == pytest.approx(2 / 3) and s["gsr"]["rate"] == 1.0 and s["fallen"] == 1
    # over episodes: DR = removed / objects, GSR = successes / grasps, summed
    s = summarize("clearing", [r, {**r, "removed": 1, "successes": 1, "grasps": 5, "end": "failures"}])
    s = s["scripted"]["3"]
    assert (s["dr"]["count"], s["dr"]["of"], s["gsr"]["count"], s["gsr"]["of"]) == (3, 6, 3, 7)
    assert s["ends"] == {"cleared": 1, "failures": 1}


def test_a_lost_target_is_a_failed_attempt_in_the_goal_tasks_gsr():
    # one push per target (tau 1, push.max 1), then the grasp: target 1 is pushed off the table (lost), target 2
    # is lifted, target 3 is not
    sim = ScriptedSim(["ok", "fail"], knock_off={0: 1})
    r = _run("goal", sim, 3, tau=1.0, max_pushes=1)
    eps = r["episodes"]
    assert [e["object"] for e in eps] == [1, 2, 3]
    assert [(e["lost"], e["success"], e["pushes"], e["grasps"]) for e in eps] == [
        (True, False, 1, 0), (False, True, 1, 1), (False, False, 1, 1)]
    s = summarize("goal", [r])["scripted"]["3"]
    assert s["targets"] == 3 and s["lost"] == 1
    assert s["gsr"]["count"] == 1 and s["gsr"]["of"] == 3  # not 1 / 2: the lost target counts
    assert s["me"]["count"] == 2 and s["me"]["of"] == 5  # grasps / actions (the lost target's push included)
