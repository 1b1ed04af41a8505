"""Non-equivariant twins of GraspNet, CriticNet and PushNet: same inputs, outputs and wiring, plain torch layers.

Each regular field (N channels) becomes ``twin_width_factor`` plain channels (2.0 for C6 with 3 x 3 kernels), which
gives about the same parameter count (``epg.bench.nets`` prints both) at (6 / 2)^2 = 9x fewer multiply-adds for C6.
Plain nets learn rotations only from data, so train them with ``epg.models.augmentation.rotation_augment``.
"""

from __future__ import annotations

import torch
from torch import nn

from epg.models.configuration import HEIGHT_SCALE_PER_M, ModelSettings
from epg.models.criticnet import CRITIC_INPUTS, _CriticWiring, _mlp_head, _ResidualBlock
from epg.models.graph_attention import GraphAttention
from epg.models.pushnet import PUSH_UNET1_INPUTS, _PushWiring
from epg.models.unet import UNet, plain_conv, twin_channels


def he_init_(*modules: nn.Module) -> None:
    """He (Kaiming) normal weights, fan-in, for ReLU, and zero biases in every ``nn.Conv2d`` and ``nn.Linear`` of
    ``modules``: how escnn initialises the C6 nets' convolutions (generalized He init, zero bias). PyTorch's default
    (uniform weights and biases of +-1/sqrt(fan-in)) left the twin PushNet's output at initialisation dominated by
    a constant per push direction: spread over the image within a channel 0.0019 against 0.023 between the
    channels' means, where the C6 net has 0.0069 within and 0.0015 between (one test scene); with this init
    0.085 and 0.044. CriticNet's MLP head is the same torch module in both nets and keeps PyTorch's init."""
    for module in modules:
        for m in module.modules():
            if isinstance(m, (nn.Conv2d, nn.Linear)):
                nn.init.kaiming_normal_(m.weight, nonlinearity="relu")
                if m.bias is not None:
                    nn.init.zeros_(m.bias)


def _channels(widths, settings: ModelSettings) -> list[int]:
    return [twin_channels(w, settings.group_order, settings.kernel_size) for w in widths]


class GraspNetCNN(nn.Module):
    """Plain U-Net: ``(B, 1, H, W)`` height map -> ``(B, n_grasp, H, W)`` logits."""

    kind = "graspnet"

    def __init__(self, settings: ModelSettings | None = None):
        super().__init__()
        self.settings = settings = (settings or ModelSettings()).validate()
        self.unet = UNet(1, _channels(settings.grasp_widths, settings), settings.n_grasp_orientations,
                         settings.kernel_size, settings.unet_convs_per_level)
        he_init_(self.unet)

    def forward(self, height: torch.Tensor) -> torch.Tensor:
        return self.unet(height * HEIGHT_SCALE_PER_M)


class CriticNetCNN(_CriticWiring):
    """Plain ResNet critic: ``(B, 4, H, W)`` -> ``(B,)`` score logits (no group pooling)."""

    kind = "criticnet"

    def __init__(self, settings: ModelSettings | None = None):
        super().__init__()
        self.settings = settings = (settings or ModelSettings()).validate()
        k, widths = settings.kernel_size, _channels(settings.critic_widths, settings)
        self.stem = plain_conv(len(CRITIC_INPUTS), widths[0], k)
        stages, prev = [], widths[0]
        for w in widths:
            blocks = []
            for _ in range(settings.critic_blocks):
                shortcut = None if prev == w else plain_conv(prev, w, 1, relu=False)
                blocks.append(_ResidualBlock(plain_conv(prev, w, k), plain_conv(w, w, k, relu=False), shortcut))
                prev = w
            stages.append(nn.ModuleList(blocks))
        self.stages = nn.ModuleList(stages)
        self.group_pool = None
        he_init_(self.stem, self.stages)
        self.head = _mlp_head(widths[-1])


class PushNetCNN(_PushWiring):
    """Plain PushNet: U-Net1 -> plain graph attention (``nn.Linear``) -> U-Net2 -> ``(B, n_push, H, W)``.

    U-Net2's head has one bias for all push directions (``SharedBiasConv1x1``): with one free bias per direction
    the twin fitted a constant per direction and ignored the scene (see there)."""

    kind = "pushnet"

    def __init__(self, settings: ModelSettings | None = None):
        super().__init__(settings)
        settings = self.settings
        k, n = settings.kernel_size, settings.unet_convs_per_level
        c1 = _channels(settings.push_unet1_widths, settings)
        g = twin_channels(settings.push_graph_fields, settings.group_order, 1)  # 1x1 maps in the graph layer
        self.unet1 = UNet(len(PUSH_UNET1_INPUTS), c1, None, k, n)
        self.attention = GraphAttention(nn.Linear(c1[0], g), nn.Linear(c1[0], g), nn.Linear(c1[0], g), g)
        self.unet2 = UNet(c1[0] + g, _channels(settings.push_unet2_widths, settings),
                          settings.n_push_orientations, k, n, shared_head_bias=True)
        he_init_(self.unet1, self.attention, self.unet2)
        self.register_buffer("channel_order", torch.arange(settings.n_push_orientations), persistent=False)
