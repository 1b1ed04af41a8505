"""Mixed precision (epg.precision): which passes run in bfloat16, and that what is ranked stays float32."""

import numpy as np
import pytest
import torch

from epg.baselines.nets import BaselineNets
from epg.baselines.network import GoalQNet, QNetSettings
from epg.baselines.settings import BaselineSettings
from epg.precision import autocast, check_precision, lightning_precision
from epg.train.push_settings import PushSettings

SMALL = QNetSettings(stem_width=4, growth=4, layers_per_block=(1,), head_width=4)


def test_a_precision_that_does_not_exist_is_refused_by_name():
    with pytest.raises(ValueError, match="push.precision"):
        PushSettings(precision="fp16").validate()
    with pytest.raises(ValueError, match="baselines.precision"):
        BaselineSettings(precision="half").validate()
    with pytest.raises(ValueError, match="where"):
        check_precision("bf8", "where")
    assert lightning_precision("bf16") == "bf16-mixed" and lightning_precision("fp32") == "32-true"


def test_autocast_runs_convolutions_in_bfloat16_only_for_bf16():
    conv, x = torch.nn.Conv2d(1, 2, 3), torch.rand(1, 1, 8, 8)
    with autocast("bf16"):
        assert conv(x).dtype == torch.bfloat16
    with autocast("fp32"):
        assert conv(x).dtype == torch.float32


def test_a_bf16_baseline_net_gives_float32_q_values_close_to_its_fp32_twin():
    torch.manual_seed(0)
    fp32 = GoalQNet(SMALL).eval()
    bf16 = GoalQNet(SMALL, precision="bf16").eval()
    bf16.load_state_dict(fp32.state_dict())
    height, goal = torch.rand(32, 32) * 0.05, torch.zeros(32, 32)
    goal[10:20, 10:20] = 1
    angles = torch.arange(4, dtype=torch.float32) * np.pi / 4
    with torch.no_grad():
        a, b = fp32.q_maps(height, goal, angles), bf16.q_maps(height, goal, angles)
    assert b.dtype == torch.float32
    assert not torch.equal(a, b)  # the trunk did run in bfloat16
    assert (a - b).abs().max() <= 0.05 * a.abs().max()
    # ranked maps have no ties from bfloat16's 8 significant bits: the head is float32
    assert len(torch.unique(b)) > 0.5 * b.numel()


def test_a_baseline_checkpoint_keeps_the_precision_it_was_trained_in(tmp_path):
    path = BaselineNets("xu2021", True, SMALL, precision="bf16").save(tmp_path / "xu.pt")
    nets = BaselineNets.load(path)
    assert nets.precision == "bf16" and nets.grasp.precision == "bf16" and nets.push.precision == "bf16"
    ck = torch.load(path, weights_only=False)
    del ck["precision"]  # a checkpoint from before precision was kept: float32, as it was trained
    torch.save(ck, tmp_path / "old.pt")
    assert BaselineNets.load(tmp_path / "old.pt").grasp.precision == "fp32"


def test_pushnets_graph_is_the_same_in_bf16_as_in_float32():
    """Under bfloat16 autocast (PushNet's bandit updates) the object graph's edges come from float32 masks: summed in
    bfloat16, a 750 px mask's centroid row comes out 111.5 instead of 112.0, and a distance of 58.002 px comes out
    58.0 (bfloat16's step there is 0.25 px), across a threshold between the two."""
    from epg.models.configuration import ModelSettings
    from epg.models.factory import build_pushnet

    size = 128
    net = build_pushnet(ModelSettings(image_size=size, push_unet1_widths=(2, 2), push_unet2_widths=(2, 2),
                                      push_graph_fields=2, critic_widths=(2,), graph_edge_threshold_px=58.001)).eval()
    labels = torch.zeros(1, size, size, dtype=torch.int64)
    labels[0, 98:128, 98:128] = 1  # the target, centroid (112.5, 112.5)
    labels[0, 100:125, 40:70] = 2  # centroid (112, 54.5): 58.002 px away
    seen = []
    net.attention.register_forward_hook(lambda mod, args, out: seen.append(args[1].clone()))
    height = torch.rand(1, 1, size, size) * 0.05
    tmask = (labels == 1).float()[:, None]
    with torch.no_grad():
        net(height, tmask, labels, torch.tensor([1]))
        with autocast("bf16"):
            net(height, tmask, labels, torch.tensor([1]))
    assert not seen[0][0, 0, 1]  # no edge: 58.002 px is over the threshold
    assert torch.equal(seen[0], seen[1])


def test_a_bf16_pushnet_update_gives_a_float32_loss_and_learns(tmp_path):
    from epg.action_space import ActionSpace
    from epg.models.configuration import ModelSettings
    from epg.models.factory import build_pushnet
    from epg.policy.episodes import Transition
    from epg.train.push_learner import PushLearner

    ms = ModelSettings(image_size=32, push_unet1_widths=(2, 2), push_unet2_widths=(2, 2), push_graph_fields=2,
                       critic_widths=(2,))
    torch.manual_seed(0)
    learner = PushLearner(build_pushnet(ms), ActionSpace(image_size=32), 1e-2, 1.0, 1, 4, augment=False,
                          rng=np.random.default_rng(0), precision="bf16")
    labels = np.zeros((32, 32), np.int64)
    labels[10:20, 10:20] = 1
    learner.add(Transition(np.full((32, 32), 0.02, np.float32), labels, 1, (3, 15, 15), 1.0))
    losses = [learner.update() for _ in range(30)]
    assert all(np.isfinite(losses)) and isinstance(losses[0], float)
    assert losses[-1] < 0.5 * losses[0]
