"""U-Nets shared by GraspNet and PushNet: a C_N-equivariant one (escnn, regular fields) and a plain-torch twin.

Both take and return plain ``torch.Tensor``s. The equivariant one wraps tensors into escnn ``GeometricTensor``s only
around its escnn blocks (``apply_module``), so skip connections, pooling and upsampling are plain tensor operations
and ``epg.models.checkpoint.export_for_inference`` can replace every escnn block by its exported torch module without
touching the wiring (escnn cannot export branching modules itself).

Exactness: 2x2 average pooling and bilinear 2x upsampling (align_corners=False) are linear and act channel by
channel, so they commute with every fiber representation and, on images whose side is a multiple of
2 ** (levels - 1), with every 90-degree rotation of the pixel grid. Hence the nets are exactly equivariant to the
elements of C_N that map the square grid onto itself (180 degrees for C6) and approximately to the others (60 and
120 degrees). Max pooling + nearest upsampling would be exact at 180 degrees too, but they alias: measured at 60
degrees on smooth 64 x 64 scenes, one conv + pool + upsample deviated 16-21 % from equivariance against 1.4-3.5 %
with average pooling + bilinear upsampling (the same as the conv alone).
"""

from __future__ import annotations

import contextlib
import functools
import math
from collections.abc import Sequence

import torch
import torch.nn.functional as F
from escnn import gspaces
from escnn import nn as enn
from torch import nn


def rotation_gspace(group_order: int) -> gspaces.GSpace2D:
    """The gspace of C_N acting on the plane (escnn's element 1 rotates the pixel grid like ``np.rot90``: CCW)."""
    return gspaces.rot2dOnR2(N=group_order)


def regular_type(gspace: gspaces.GSpace2D, n_fields: int) -> enn.FieldType:
    return enn.FieldType(gspace, n_fields * [gspace.regular_repr])


def trivial_type(gspace: gspaces.GSpace2D, n_fields: int) -> enn.FieldType:
    return enn.FieldType(gspace, n_fields * [gspace.trivial_repr])


def apply_module(module: nn.Module, x: torch.Tensor) -> torch.Tensor:
    """Run an escnn module on a plain tensor (wrapping it in the module's input type) or a plain module as is."""
    if isinstance(module, enn.EquivariantModule):
        return module(enn.GeometricTensor(x, module.in_type)).tensor
    return module(x)


_INITIALIZE = [True]  # whether r2conv draws initial weights (False only inside ``weights_loaded_after``)


@contextlib.contextmanager
def weights_loaded_after():
    """Build escnn convolutions without drawing their initial weights, for a net whose weights are loaded right after
    (``epg.models.checkpoint.load_checkpoint``, which loads strictly: every weight is overwritten). escnn's
    generalized He initialisation is about 0.1 s per convolution, 90 % of the time to build EPG's three nets
    (3.3 of 3.7 s, measured), paid by every process that loads them: each evaluation worker, the bandit, its
    calibration's and check's workers. It draws from torch's generator, as the plain layers' initialisation still
    does: whoever builds a fresh net after loading one seeds first (``epg.train.bandit.new_bandit``)."""
    _INITIALIZE[0] = False
    try:
        yield
    finally:
        _INITIALIZE[0] = True


def r2conv(in_type: enn.FieldType, out_type: enn.FieldType, kernel_size: int, **kwargs) -> enn.R2Conv:
    """``enn.R2Conv``, its weights drawn unless built inside ``weights_loaded_after``."""
    return enn.R2Conv(in_type, out_type, kernel_size, initialize=_INITIALIZE[0], **kwargs)


def equivariant_conv(in_type: enn.FieldType, out_type: enn.FieldType, kernel_size: int, relu: bool = True
                     ) -> enn.EquivariantModule:
    """'Same'-padded R2Conv, optionally followed by a pointwise ReLU (valid for regular/quotient fields)."""
    conv = r2conv(in_type, out_type, kernel_size, padding=kernel_size // 2)
    return enn.SequentialModule(conv, enn.ReLU(out_type, inplace=True)) if relu else conv


def plain_conv(c_in: int, c_out: int, kernel_size: int, relu: bool = True) -> nn.Module:
    conv = nn.Conv2d(c_in, c_out, kernel_size, padding=kernel_size // 2)
    return nn.Sequential(conv, nn.ReLU(inplace=True)) if relu else conv


@functools.cache
def twin_width_factor(group_order: int, kernel_size: int) -> float:
    """Plain channels per regular field that give a plain conv the free parameters of the equivariant one.

    A k x k R2Conv between single regular fields of C_N has ``n_basis`` free weights (escnn's band-limited basis,
    e.g. 36 for C6 at 3 x 3), a plain conv between c channels ``c * c * k * k``; so c = sqrt(n_basis) / k per field
    (2.0 for C6 at 3 x 3, 1.62 at 5 x 5; sqrt(N) for 1 x 1).
    """
    gs = rotation_gspace(group_order)
    conv = enn.R2Conv(regular_type(gs, 1), regular_type(gs, 1), kernel_size, bias=False, initialize=False)
    return math.sqrt(conv.weights.numel()) / kernel_size


def twin_channels(n_fields: int, group_order: int, kernel_size: int = 3) -> int:
    """Channels of the plain layer standing in for ``n_fields`` regular fields (about equal parameter count)."""
    return max(1, math.ceil(twin_width_factor(group_order, kernel_size) * n_fields))


class SharedBiasConv1x1(nn.Module):
    """1x1 convolution whose output channels share one bias (the twin PushNet's head).

    With a free bias per channel, a plain net regressing the reward of one push direction per sample can fit a
    constant per direction and ignore the scene: the default run's twin PushNet did (Q spread within a direction
    channel 0.007 against 0.096 between the channels' means, one direction chosen on 12 of 12 probe targets). The
    C6 PushNet cannot: escnn ties each regular field's bias over its six rotations (3 biases for 18 directions);
    one bias here is stricter still. The weights can still turn constant features into offsets per direction.
    """

    def __init__(self, c_in: int, c_out: int):
        super().__init__()
        self.conv = nn.Conv2d(c_in, c_out, 1, bias=False)
        self.bias = nn.Parameter(torch.zeros(1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.conv(x) + self.bias


def _check_side(x: torch.Tensor, levels: int) -> None:
    d = 2 ** (levels - 1)
    if x.shape[-1] % d or x.shape[-2] % d:
        raise ValueError(f"image sides {tuple(x.shape[-2:])} must be multiples of {d} for this U-Net")


class _UNetWiring(nn.Module):
    """Encoder/decoder wiring on plain tensors: enc[l] -> avg pool -> ... -> upsample, concat skip -> dec[l] -> head."""

    enc: nn.ModuleList
    dec: nn.ModuleList
    head: nn.Module | None

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        levels = len(self.enc)
        _check_side(x, levels)
        skips = []
        for level, block in enumerate(self.enc):
            if level:
                x = F.avg_pool2d(x, 2)
            x = apply_module(block, x)
            skips.append(x)
        for level in range(levels - 2, -1, -1):
            x = F.interpolate(x, scale_factor=2, mode="bilinear", align_corners=False)
            x = apply_module(self.dec[level], torch.cat([x, skips[level]], dim=1))
        return x if self.head is None else apply_module(self.head, x)


class EquivariantUNet(_UNetWiring):
    """C_N-equivariant U-Net on regular fields.

    Args:
        in_type: input field type (e.g. trivial fields for height maps and masks).
        widths: regular fields per level, full resolution first.
        out_type: field type of a final 1x1 conv (no ReLU) giving logits; None returns the last decoder features
            (``widths[0]`` regular fields, after ReLU).
        convs_per_level: conv+ReLU layers per encoder level and per decoder step.

    Departure from the paper (which gives no depths or widths): sizes from ``ModelSettings``; 2x2 average pooling
    and bilinear upsampling (see the module docstring for why not max pooling).
    """

    def __init__(self, in_type: enn.FieldType, widths: Sequence[int], out_type: enn.FieldType | None = None,
                 kernel_size: int = 3, convs_per_level: int = 1):
        super().__init__()
        gs = in_type.gspace
        self.in_type = in_type
        self.feature_type = regular_type(gs, widths[0])
        self.out_type = out_type if out_type is not None else self.feature_type
        types = [regular_type(gs, w) for w in widths]

        def block(t_in: enn.FieldType, t_out: enn.FieldType) -> enn.EquivariantModule:
            convs = [equivariant_conv(t_in if i == 0 else t_out, t_out, kernel_size) for i in range(convs_per_level)]
            return convs[0] if convs_per_level == 1 else enn.SequentialModule(*convs)

        self.enc = nn.ModuleList([block(in_type if level == 0 else types[level - 1], types[level])
                                  for level in range(len(widths))])
        self.dec = nn.ModuleList([block(regular_type(gs, widths[level + 1] + widths[level]), types[level])
                                  for level in range(len(widths) - 1)])
        self.head = None if out_type is None else equivariant_conv(types[0], out_type, 1, relu=False)


class UNet(_UNetWiring):
    """Plain-torch twin of ``EquivariantUNet`` (channels sized by ``twin_channels``)."""

    def __init__(self, in_channels: int, channels: Sequence[int], out_channels: int | None = None,
                 kernel_size: int = 3, convs_per_level: int = 1, shared_head_bias: bool = False):
        """``shared_head_bias``: the output channels share one bias (``SharedBiasConv1x1``); else one each."""
        super().__init__()
        self.out_channels = out_channels if out_channels is not None else channels[0]

        def block(c_in: int, c_out: int) -> nn.Module:
            return nn.Sequential(*[plain_conv(c_in if i == 0 else c_out, c_out, kernel_size)
                                   for i in range(convs_per_level)])

        self.enc = nn.ModuleList([block(in_channels if level == 0 else channels[level - 1], channels[level])
                                  for level in range(len(channels))])
        self.dec = nn.ModuleList([block(channels[level + 1] + channels[level], channels[level])
                                  for level in range(len(channels) - 1)])
        if out_channels is None:
            self.head = None
        elif shared_head_bias:
            self.head = SharedBiasConv1x1(channels[0], out_channels)
        else:
            self.head = plain_conv(channels[0], out_channels, 1, relu=False)
