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


def test_a_window_around_the_grasp_gives_the_whole_image_q():
    # the net is fully convolutional with a receptive field under the window: at orientation 0 (no resampling)
    # and a grasp pixel on the stride-4 grid of both paddings, the window's centre Q is the whole image's exactly
    from epg.baselines.network import GoalQNet
    from epg.baselines.warm_start import _windows, receptive_field_px

    settings = QNetSettings()
    assert receptive_field_px(settings) <= 64
    torch.manual_seed(0)
    net = GoalQNet(settings).eval()
    rng = np.random.default_rng(0)
    height = np.zeros((1, 128, 128), np.float32)
    for _ in range(12):
        r, c = rng.integers(10, 118, size=2)
        height[0, r - 6:r + 6, c - 8:c + 8] = rng.uniform(0.02, 0.06)
    goal = (height > 0).astype(np.float32)
    full = net(GoalQNet.inputs(torch.from_numpy(height), torch.from_numpy(goal)), torch.zeros(1))[0]
    pix = np.array([[0, r, c] for r in (2, 30, 62, 98, 126) for c in (6, 42, 66, 122)])
    win = net(GoalQNet.inputs(torch.from_numpy(_windows(np.repeat(height, len(pix), 0), pix, 64)),
                              torch.from_numpy(_windows(np.repeat(goal, len(pix), 0), pix, 64))),
              torch.zeros(len(pix)))[:, 32, 32]
    torch.testing.assert_close(win, full[pix[:, 1], pix[:, 2]], rtol=1e-4, atol=1e-5)
    # at other orientations the two resample differently (another sub-pixel grid): close, not equal (0.87 here)
    angle = torch.full((len(pix),), 0.7)
    full = net(GoalQNet.inputs(torch.from_numpy(height), torch.from_numpy(goal)), angle[:1])[0]
    win = net(GoalQNet.inputs(torch.from_numpy(_windows(np.repeat(height, len(pix), 0), pix, 64)),
                              torch.from_numpy(_windows(np.repeat(goal, len(pix), 0), pix, 64))), angle)[:, 32, 32]
    assert np.corrcoef(win.detach().numpy(), full[pix[:, 1], pix[:, 2]].detach().numpy())[0, 1] > 0.8


def test_the_windowed_warm_start_learns_and_refuses_a_window_under_the_receptive_field(synthetic_store):
    space = ActionSpace(image_size=SIZE, workspace_m=0.4)
    trials = GraspTrials(GraspStore(synthetic_store))
    train, held_out = np.flatnonzero(trials.obs < 8), np.flatnonzero(trials.obs >= 8)
    torch.manual_seed(0)
    nets = BaselineNets("xu2021", goal_input=True, settings=SMALL)
    warm_start_grasp(nets, trials, space, steps=150, batch_size=8, lr=1e-3, weight_decay=0.0,
                     rng=np.random.default_rng(0), among=train, crop_px=36)
    assert ranking_auc(nets, trials, space, held_out) > 0.85  # scored on whole images
    with pytest.raises(ValueError, match="receptive field"):
        warm_start_grasp(nets, trials, space, 1, 8, 1e-3, 0.0, np.random.default_rng(0), crop_px=8)
