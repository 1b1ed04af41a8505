"""The baselines' Q-network: the rotation convention and the rotate-in/rotate-out structure, which makes the maps
equivariant (up to float rounding) to scene rotations by multiples of the channel step."""

import numpy as np
import pytest
import torch

from epg.action_space import ActionSpace
from epg.baselines.nets import BaselineNets
from epg.baselines.network import GoalQNet, QNetSettings, rotate


def test_rotate_turns_counter_clockwise_as_np_rot90():
    x = torch.zeros(1, 1, 8, 8)
    x[0, 0, 0, 1] = 1.0
    out = rotate(x, torch.tensor([np.pi / 2]))[0, 0].numpy()
    assert np.allclose(out, np.rot90(x[0, 0].numpy()), atol=1e-5)


@pytest.fixture(scope="module")
def nets():
    torch.manual_seed(0)
    n = BaselineNets("xu2021", goal_input=True, settings=QNetSettings(stem_width=8, growth=4, layers_per_block=(2,)))
    for net in (n.grasp, n.push):  # untrained BatchNorm statistics would make every map flat
        with torch.no_grad():
            for m in net.modules():
                if isinstance(m, torch.nn.BatchNorm2d):
                    m.running_mean.uniform_(-0.5, 0.5), m.running_var.uniform_(0.5, 2.0)
    return n.eval()


def _scene(rng, size=32):
    height = np.zeros((size, size), np.float32)
    height[8:14, 10:20] = 0.03
    height[18:26, 6:12] = 0.05
    height[20:23, 18:28] = 0.02
    return height + rng.uniform(0, 0.002, height.shape).astype(np.float32), height > 0.04


def test_grasp_maps_follow_a_quarter_turn_of_the_scene(nets):
    space = ActionSpace(image_size=32)
    height, goal = _scene(np.random.default_rng(0))
    q = nets.grasp_maps(height, goal, space)
    q_rot = nets.grasp_maps(np.rot90(height).copy(), np.rot90(goal).copy(), space)
    assert q.shape == (18, 32, 32) and np.ptp(q) > 1e-3
    # 90 degrees at 10 degrees per grasp channel: channel k of the turned scene is channel k - 9 turned. Only for
    # k >= 9: below, k - 9 wraps to a grasp 180 degrees round, the same grasp for the gripper but an input turned
    # by 180 degrees for the net (VPG-style nets are not symmetric under it; Xu labels both, we do not)
    expected = np.stack([np.rot90(q[k - 9]) for k in range(9, 18)])
    assert np.abs(q_rot[9:] - expected).max() < 1e-3 * np.abs(q).max()
    # and it is not trivially so: the channels differ from each other
    assert np.abs(q - q[:1]).max() > 1e-3


def test_push_maps_follow_a_half_turn_of_the_scene(nets):
    space = ActionSpace(image_size=32)
    height, goal = _scene(np.random.default_rng(1))
    q = nets.push_maps(height, goal, space)
    q_rot = nets.push_maps(np.rot90(height, 2).copy(), np.rot90(goal, 2).copy(), space)
    expected = np.stack([np.rot90(q[(k - 9) % 18], 2) for k in range(18)])  # 180 degrees at 20 per channel
    assert np.abs(q_rot - expected).max() < 1e-3 * np.abs(q).max()


def test_goal_channel_matters_only_for_the_goal_conditioned_net(nets):
    space = ActionSpace(image_size=32)
    height, goal = _scene(np.random.default_rng(2))
    other = np.zeros_like(goal)
    other[8:14, 10:20] = True
    assert np.abs(nets.grasp_maps(height, goal, space) - nets.grasp_maps(height, other, space)).max() > 1e-4
    agnostic = BaselineNets("wang2022", goal_input=False, settings=nets.settings)
    agnostic.grasp.load_state_dict(nets.grasp.state_dict())
    agnostic.eval()
    assert np.array_equal(agnostic.grasp_maps(height, goal, space), agnostic.grasp_maps(height, other, space))


def test_checkpoint_round_trip_and_a_clear_error_for_other_files(nets, tmp_path):
    space = ActionSpace(image_size=32)
    height, goal = _scene(np.random.default_rng(3))
    path = nets.save(tmp_path / "b.pt")
    back = BaselineNets.load(path)
    assert back.method == "xu2021" and back.goal_input
    for mine, theirs in ((nets.grasp, back.grasp), (nets.push, back.push)):
        saved, loaded = mine.state_dict(), theirs.state_dict()
        assert saved.keys() == loaded.keys() and all(torch.equal(saved[k], loaded[k]) for k in saved)
        # the loaded nets run channels-last (faster on CPU): the same maps up to float rounding
        assert theirs.trunk[0].weight.is_contiguous(memory_format=torch.channels_last)
    np.testing.assert_allclose(back.grasp_maps(height, goal, space), nets.grasp_maps(height, goal, space), atol=1e-5)
    np.testing.assert_allclose(back.push_maps(height, goal, space), nets.push_maps(height, goal, space), atol=1e-5)
    torch.save({"kind": "graspnet"}, tmp_path / "epg.pt")
    with pytest.raises(ValueError, match="not a baseline checkpoint"):
        BaselineNets.load(tmp_path / "epg.pt")
    with pytest.raises(FileNotFoundError, match="train_baseline"):
        BaselineNets.load(tmp_path / "missing.pt")


def test_settings_are_checked():
    with pytest.raises(ValueError, match="layers_per_block"):
        GoalQNet(QNetSettings(layers_per_block=()))


def test_q_maps_with_kept_rotation_grids_are_the_uncached_forward_exactly(nets):
    # q_maps keeps the two rotation grids of an orientation set (an evaluation asks for the same 18 angles at
    # every decision); the maps must be the very tensors of the plain forward, on a second call and after a
    # change of angles or image size
    net, space = nets.grasp, ActionSpace(image_size=32)
    height, goal = (torch.from_numpy(a.astype(np.float32)) for a in _scene(np.random.default_rng(2)))
    grasp_angles = torch.arange(space.n_grasp, dtype=torch.float32) * space.grasp_step_rad
    push_angles = torch.arange(space.n_push, dtype=torch.float32) * space.push_step_rad
    with torch.no_grad():
        for angles, h, g in ((grasp_angles, height, goal), (grasp_angles, height.flip(0), goal.flip(0)),
                             (push_angles, height, goal), (grasp_angles, height[:24, :24], goal[:24, :24])):
            x = GoalQNet.inputs(h[None], g[None]).expand(len(angles), -1, -1, -1)
            assert torch.equal(net.q_maps(h, g, angles), net(x, angles))
    assert not any(isinstance(v, torch.Tensor) and k.endswith("grid_cache") for k, v in net.state_dict().items())
