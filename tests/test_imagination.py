"""Grasp Imagination Module: simulates the chosen grasp, scores it, and leaves the scene exactly as it was."""

import numpy as np
import torch

from epg.models.configuration import ModelSettings
from epg.models.factory import build_criticnet, build_graspnet
from epg.policy.imagination import GraspImagination, ImaginedGrasp, push_reward
from epg.sim.config import SimSettings
from epg.sim.env import Placement, PushGraspSim
from epg.sim.objects import ObjectSpec

CUBE = ObjectSpec("box_test_cube", "box", "test", (0.015, 0.015, 0.015), 0.1)


class _PreferAngle(torch.nn.Module):
    """A stand-in GraspNet that prefers orientation channel 0 (jaws along x) at every pixel."""

    def forward(self, height):
        out = torch.zeros(height.shape[0], 18, *height.shape[-2:])
        out[:, 0] = 5.0
        return out


def test_imagined_grasp_is_simulated_scored_and_the_scene_restored():
    torch.manual_seed(0)
    with PushGraspSim(SimSettings(image_size=64)) as sim:
        sim.load_layout([Placement(CUBE, 0.0, 0.0, 0.0), Placement(CUBE, 0.1, 0.1, 0.0)])
        before = sim.object_poses()
        critic = build_criticnet(ModelSettings(image_size=64, critic_widths=(2,)))
        gim = GraspImagination(sim, _PreferAngle(), critic, critic_crop_px=32)
        out = gim.imagine(target=1)
        after = sim.object_poses()
        assert all(np.array_equal(before[k][0], after[k][0]) for k in before)
        assert out.choice is not None and out.choice.index[0] == 0
        assert sim.observe().label[out.choice.index[1], out.choice.index[2]] == 1  # the grasp centre is on the target
        assert 0.0 <= out.score <= 1.0
        # executing the chosen grasp from the restored scene gives the imagined outcome
        again = sim.grasp(out.choice.x, out.choice.y, out.choice.theta, target=1, execute=False)
        assert again.success == out.success


def test_imagining_a_hidden_target_returns_no_grasp():
    with PushGraspSim(SimSettings(image_size=64)) as sim:
        sim.load_layout([Placement(CUBE, 0.0, 0.0, 0.0)])
        gim = GraspImagination(sim, build_graspnet(ModelSettings(image_size=64, grasp_widths=(2, 2))),
                               build_criticnet(ModelSettings(image_size=64, critic_widths=(2,))), 32)
        out = gim.imagine(target=7)
        assert out.choice is None and out.score == 0.0 and not out.success


def test_push_reward_follows_the_paper():
    fail = ImaginedGrasp(None, 0.3, False, 0)
    assert push_reward(fail, ImaginedGrasp(None, 0.1, True, 1)) == 1.0  # success after the push
    assert abs(push_reward(fail, ImaginedGrasp(None, 0.7, False, 0)) - 0.4) < 1e-9  # score gain
    assert abs(push_reward(fail, ImaginedGrasp(None, 0.1, False, 0)) + 0.2) < 1e-9  # a push that made it worse
