"""The scorer a gate records (epg.evaluation.gate, and its piles as tasks, epg.evaluation.gate_tasks): the grasp
module's score where asked for (EPG's calibration: CriticNet's score of GraspNet's grasp), the proposal's q
otherwise, in one process and on any number of workers."""

import numpy as np
import torch

from epg.evaluation.gate import run_gate
from epg.evaluation.gate_tasks import GateSetup, run_gate_tasks
from epg.policy.grasping import GraspChoice
from epg.sim.config import SimSettings
from epg.sim.env import PushGraspSim
from epg.sim.masks import SimMasks


class Centre:
    """Grasps the goal's mask centre: q 0.5, score 0.125 (a scorer that is not the proposer, as CriticNet)."""

    def __init__(self, space):
        self.space = space

    def propose(self, height, labels, target):
        r, c = np.nonzero(labels == target)
        x, y = self.space.pixel_to_xy(r.mean(), c.mean())
        return GraspChoice(float(x), float(y), 0.0, (0, int(r.mean()), int(c.mean())), 0.5)

    def score(self, height, labels, target, choice):
        return 0.125


def centre_module(space):
    return Centre(space)


def test_the_gate_records_the_scorer_given_instead_of_the_proposals_q():
    """EPG's calibration scores the greedy grasp with CriticNet (``score``), not with GraspNet's ``q``."""
    with PushGraspSim(SimSettings(image_size=64, render_rgb=False)) as sim:
        grasp = Centre(sim.space)
        scored = run_gate(sim, grasp, SimMasks(), 3, 3, 4, np.random.default_rng(0), score=lambda *a: 0.125)
        plain = run_gate(sim, grasp, SimMasks(), 3, 3, 4, np.random.default_rng(0))
    assert [q for q, _ in scored.greedy] == [0.125] * 3 and [q for q, _ in plain.greedy] == [0.5] * 3
    assert [s for _, s in scored.greedy] == [s for _, s in plain.greedy]  # the same trials


def test_the_trials_carry_the_modules_score_where_asked_on_one_worker_and_on_two():
    threads = torch.get_num_threads()
    try:
        sim = SimSettings(image_size=64, render_rgb=False)
        runs = {}
        for scored in (True, False):
            setup = GateSetup(sim, f"{__name__}:centre_module", (), "sim", 3, 4, seed=5, score_with_module=scored)
            runs[scored] = [run_gate_tasks(setup, 4, workers) for workers in (1, 2)]
    finally:
        torch.set_num_threads(threads)  # the in-process path acts on one thread, as a worker
    for scored, q in ((True, 0.125), (False, 0.5)):
        one, two = runs[scored]
        assert [s for s, _ in one.greedy] == [q] * 4 and one == two
    # the same piles and grasps either way: only the recorded score differs
    assert [ok for _, ok in runs[True][0].greedy] == [ok for _, ok in runs[False][0].greedy]
    assert runs[True][0].random == runs[False][0].random
