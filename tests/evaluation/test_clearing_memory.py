"""Clutter clearing's memory of what was tried on the current scene to no effect: a failed grasp that moved
nothing keeps its mask out of the next choice, a push that moved nothing keeps that push out, and both last
exactly as long as the scene stays as it was (``epg.evaluation.tasks.clearing_round`` with a scripted simulator
and policy, so that each case happens on cue)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from epg.evaluation.settings import EvalSettings
from epg.evaluation.tasks import Config, Context, Unit, clearing_round

PUSH = (3, 10, 12)  # a push-map index (channel, row, col)


class ScriptedSim:
    """Three objects (labels 1-3); each action moves the scene or not, and each grasp succeeds or not, as scripted
    (a successful grasp lifts the highest-numbered object left, whatever was aimed at)."""

    def __init__(self, moves: list[bool], successes: list[bool] | None = None):
        self.moves, self.successes = list(moves), list(successes or [])
        self.objects, self.space = [1, 2, 3], SimpleNamespace(pixel_size_m=0.4 / 128)
        self.height = np.zeros((16, 16), np.float32)
        self.label = np.zeros((16, 16), np.uint8)
        self.label[2:6, 2:6], self.label[9:13, 9:13], self.label[2:6, 10:14] = 1, 2, 3
        self.height[self.label > 0] = 0.03

    def reset_scene(self, *args):
        pass

    def observe(self):
        return SimpleNamespace(height_m=self.height.copy(), label=self.label.copy())

    def outside_workspace(self):
        return []

    def _act(self):
        if self.moves and self.moves.pop(0):  # after the script: nothing moves
            self.height[0, 0] += 0.01  # a change well over epg.policy.episodes.STILL_HEIGHT_M

    def push(self, *args, **kwargs):
        self._act()

    def remove_object(self, k):
        self.objects.remove(k)
        self.height[self.label == k], self.label[self.label == k] = 0.0, 0

    def grasp(self, *args, **kwargs):
        self._act()
        success = bool(self.successes and self.successes.pop(0))
        if success:
            self.remove_object(self.objects[-1])
        return SimpleNamespace(success=success)


class ScriptedPolicy:
    """Chooses the lowest choosable mask and plays the scripted decisions; records what it was offered."""

    def __init__(self, kinds: list[str]):
        self.kinds, self.offered, self.futile = list(kinds), [], []

    def best_target(self, height, choosable, min_px):
        ids = sorted(int(k) for k in np.unique(choosable) if k > 0)
        self.offered.append(ids)
        return ids[0] if ids else 0

    def decide(self, height, labels, target, since_grasp, futile):
        self.futile.append(set(futile))
        kind = self.kinds.pop(0) if self.kinds else "grasp"
        move = SimpleNamespace(x=0.0, y=0.0, theta=0.0, index=PUSH)
        return SimpleNamespace(kind=kind, push=move if kind == "push" else None,
                               grasp=move if kind == "grasp" else None)


def _clear(kinds: list[str], moves: list[bool], successes: list[bool] | None = None) -> ScriptedPolicy:
    config = Config("scripted", "sim", 5, 0.8)
    policy, sim = ScriptedPolicy(kinds), ScriptedSim(moves, successes)
    es = EvalSettings(object_counts=(3,), clearing_actions_per_object=(len(kinds) + 2) // 3, clearing_max_failures=99)
    ctx = Context(sim=sim, models={}, eval_settings=es, policies={config: policy})
    clearing_round(ctx, Unit("clearing", config, 3, 0, 0))
    return policy


def test_a_mask_whose_grasp_failed_comes_back_once_a_push_moves_the_scene():
    # grasp on 1 fails, nothing moves -> 1 is left out; a push (on 2) moves the scene -> 1 is choosable again
    policy = _clear(["grasp", "push", "grasp"], [False, True, False])
    assert policy.offered[:3] == [[1, 2, 3], [2, 3], [1, 2, 3]]


def test_a_mask_whose_grasp_failed_stays_out_while_a_push_moves_nothing():
    policy = _clear(["grasp", "push", "grasp"], [False, False, False])
    assert policy.offered[:3] == [[1, 2, 3], [2, 3], [2, 3]]


def test_a_push_that_moved_nothing_stays_out_after_a_grasp_that_moved_nothing():
    # the push moves nothing, then a grasp fails without moving anything: the scene is the same, so is the push
    policy = _clear(["push", "grasp", "push", "grasp"], [False, False, False, False])
    assert policy.futile[:3] == [set(), {PUSH}, {PUSH}]


def test_what_moved_nothing_is_forgotten_once_a_grasp_moves_the_scene():
    policy = _clear(["push", "grasp", "push", "grasp"], [False, True, False, False])
    assert policy.futile[:3] == [set(), {PUSH}, set()]
    assert policy.offered[:3] == [[1, 2, 3], [1, 2, 3], [1, 2, 3]]


def test_a_successful_grasp_forgets_both_memories():
    # grasp on 1 fails and moves nothing, a push moves nothing, then a grasp succeeds (object 3 leaves): 1 and the
    # push are choosable again
    policy = _clear(["grasp", "push", "grasp", "push"], [False, False, True, False], [False, True])
    assert policy.offered[:4] == [[1, 2, 3], [2, 3], [2, 3], [1, 2]]
    assert policy.futile[:4] == [set(), set(), {PUSH}, set()]
