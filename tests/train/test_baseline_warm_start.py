"""The baselines' warm start: their grasp net learns to rank the store's grasp trials (held-out scenes), for the
goal-conditioned and the goal-agnostic net, and bad input is named."""

import numpy as np
import pytest
import torch

from epg.action_space import ActionSpace
from epg.baselines.nets import BaselineNets
from epg.baselines.network import QNetSettings
from epg.baselines.warm_start import GraspTrials, ranking_auc, warm_start_grasp
from epg.data.store import GraspStore

SIZE = 32
SMALL = QNetSettings(stem_width=8, growth=6, layers_per_block=(2, 2), head_width=16)


@pytest.mark.parametrize("goal_input", [True, False])
def test_the_warm_start_teaches_the_grasp_net_to_rank_trials_of_held_out_scenes(synthetic_store, goal_input):
    space = ActionSpace(image_size=SIZE, workspace_m=0.4)
    trials = GraspTrials(GraspStore(synthetic_store))
    train, held_out = np.flatnonzero(trials.obs < 8), np.flatnonzero(trials.obs >= 8)  # scenes 0-7 | 8-9
    torch.manual_seed(0)
    nets = BaselineNets("xu2021", goal_input=goal_input, settings=SMALL)
    before = ranking_auc(nets, trials, space, held_out)
    history = warm_start_grasp(nets, trials, space, steps=150, batch_size=8, lr=1e-3, weight_decay=0.0,
                               rng=np.random.default_rng(0), among=train)
    after = ranking_auc(nets, trials, space, held_out)
    assert len(history) == 150 and not nets.grasp.training
    assert np.mean([h["loss"] for h in history[-30:]]) < np.mean([h["loss"] for h in history[:30]])
    assert after > 0.85 and after > before + 0.2, (before, after)


def test_the_warm_start_names_bad_settings(synthetic_store):
    space = ActionSpace(image_size=SIZE, workspace_m=0.4)
    trials = GraspTrials(GraspStore(synthetic_store))
    nets = BaselineNets("xu2021", goal_input=True, settings=SMALL)
    with pytest.raises(ValueError, match="batch_size"):
        warm_start_grasp(nets, trials, space, 1, 0, 1e-3, 0.0, np.random.default_rng(0))
    with pytest.raises(ValueError, match="among is empty"):
        warm_start_grasp(nets, trials, space, 1, 4, 1e-3, 0.0, np.random.default_rng(0), among=np.array([], int))


class _Store:
    """The arrays GraspTrials reads, as a store's ``load`` gives them."""

    def __init__(self, arrays: dict):
        self.arrays, self.path = arrays, "fake.zarr"

    def load(self, name: str) -> np.ndarray:
        return self.arrays[name]


def test_trials_whose_pixel_lies_outside_the_image_are_left_out():
    """A grasp centre drawn near the border (mask pixel plus 4 mm noise) can land outside the image, where a Q map
    has no pixel: such trials are not samples (the default store holds some at row 130 of 128)."""
    index = np.array([[0, 5, 5], [3, 130, 7], [2, 7, -1], [17, 31, 31]], np.int16)
    store = _Store({"grasp/obs": np.zeros(4, np.int32), "grasp/target": np.ones(4, np.uint8), "grasp/index": index,
                    "grasp/label": np.array([1, 0, 1, 0], np.uint8),
                    "obs/height": np.zeros((1, SIZE, SIZE), np.float32),
                    "obs/label": np.ones((1, SIZE, SIZE), np.uint8)})
    trials = GraspTrials(store)
    assert len(trials) == 2 and trials.dropped == 2
    assert trials.index.tolist() == [[0, 5, 5], [17, 31, 31]] and trials.success.tolist() == [1, 0]
