import numpy as np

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
