import numpy as np
import pytest

from epg.sim.constrained import N_CASES, YELLOW, constrained_layout
from epg.sim.env import Placement
from epg.sim.masks import DepthEdgeMasks, SimMasks, match_to_truth
from epg.sim.objects import ObjectSpec, catalog, objects_of

CUBE = ObjectSpec("box_test_cube", "box", "test", (0.015, 0.015, 0.015), 0.1)
TALL = ObjectSpec("box_test_tall", "box", "test", (0.015, 0.015, 0.035), 0.1)


def test_object_split_is_fixed_disjoint_and_covers_every_family():
    train, test = objects_of("train"), objects_of("test")
    assert not {s.name for s in train} & {s.name for s in test}
    assert len(train) + len(test) == len(catalog())
    for family in ("urdf", "box", "cylinder", "prism"):
        assert objects_of("test", family) and objects_of("train", family)
    assert all(int(s.name.split("_")[1]) % 5 == 0 for s in test)


def test_depth_edge_masks_find_separate_objects_and_match_the_truth(sim):
    sim.load_layout([Placement(CUBE, -0.08, 0.0, 0.0), Placement(TALL, 0.0, 0.06, 0.3),
                     Placement(CUBE, 0.08, -0.05, 0.0)])
    obs = sim.observe()
    pred = DepthEdgeMasks().labels(obs)
    assert pred.max() == 3
    mapping = match_to_truth(pred, obs.label)
    assert sorted(mapping.values()) == [1, 2, 3]
    for k, true_k in mapping.items():  # each mask covers most of its object
        overlap = ((pred == k) & (obs.label == true_k)).sum() / (obs.label == true_k).sum()
        assert overlap > 0.8
    assert np.array_equal(SimMasks().labels(obs), obs.label)


def test_depth_edge_masks_split_touching_objects_of_different_heights(sim):
    sim.load_layout([Placement(CUBE, 0.0, 0.0, 0.0), Placement(TALL, 0.0305, 0.0, 0.0)])
    pred = DepthEdgeMasks().labels(sim.observe())
    assert pred.max() == 2


@pytest.mark.parametrize("case", range(1, N_CASES + 1))
def test_constrained_layouts_load_with_a_yellow_target_among_boxes(sim, case):
    layout = constrained_layout(case, seed=1)
    assert layout[0].color == YELLOW and len(layout) >= 3
    sim.load_layout(layout)
    assert sim.outside_workspace() == [] and len(sim.objects) == len(layout)
    obs = sim.observe()
    assert (obs.label == 1).sum() > 100  # the target is visible
    if case in (1, 2, 4, 5):  # a neighbour on each jaw side: grasping across those sides must collide
        rot = layout[0].yaw
        reason, _ = sim.grasp_precheck(layout[0].x, layout[0].y, rot, obs)
        assert reason == "collision"


def test_layouts_differ_by_seed():
    a, b = constrained_layout(3, seed=0), constrained_layout(3, seed=1)
    assert (a[0].x, a[0].yaw) != (b[0].x, b[0].yaw)
