"""CriticNet (the paper's sigma): (height, target mask, object mask, drawn grasp) -> one invariant grasp score.

The grasp to evaluate is drawn on a blank image (``draw_grasp``), so rotating the whole scene together with the
grasp must leave the score unchanged: an equivariant ResNet on C_N regular fields, group pooling (max over each
field's |C_N| channels) to invariant features, and global spatial pooling.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from epg.action_space import ActionSpace
from epg.gripper_geometry import DEFAULT_GRIPPER, GripperGeometry
from epg.models.configuration import HEIGHT_SCALE_PER_M, ModelSettings
from epg.models.unet import apply_module, equivariant_conv, regular_type, rotation_gspace, trivial_type

CRITIC_INPUTS = ("height", "target_mask", "object_mask", "grasp_image")
"""Channel order of CriticNet's ``(B, 4, H, W)`` input."""


def draw_grasp(action_space: ActionSpace, x, y, theta, geometry: GripperGeometry = DEFAULT_GRIPPER,
               open_value: float = 0.5, finger_value: float = 1.0) -> np.ndarray:
    """Draw top-down gripper footprints on blank images in the action space's pixel convention.

    A pixel whose centre lies between the open jaws (``|u| < opening/2``, ``|v| < finger_width/2`` in the grasp
    frame, u along the closing axis at angle theta CCW from +x) gets ``open_value``; one inside a finger
    (``opening/2 <= |u| < opening/2 + finger_thickness``) gets ``finger_value``; every other pixel is 0.

    Args:
        x, y: grasp centres in world metres; scalars or arrays of shape (N,).
        theta: grasp angles in radians (theta and theta + pi draw the same footprint).

    Returns:
        float32 ``(H, W)`` for scalar poses, ``(N, H, W)`` for arrays. Only a window around each pose is evaluated
        (about 40 x 40 pixels at 128 px over 0.4 m), so a training batch of a few hundred poses costs milliseconds.
    """
    scalar = np.ndim(x) == 0 and np.ndim(y) == 0 and np.ndim(theta) == 0
    x, y, theta = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (x, y, theta))
    x, y, theta = np.broadcast_arrays(x, y, theta)
    n, size, p = x.shape[0], action_space.image_size, action_space.pixel_size_m
    half_open, half_width = geometry.opening_m / 2, geometry.finger_width_m / 2
    half_span = half_open + geometry.finger_thickness_m
    reach = int(np.ceil(np.hypot(half_span, half_width) / p)) + 1
    offsets = np.arange(-reach, reach + 1)

    row0, col0 = action_space.xy_to_pixel(x, y)
    rows = row0[:, None] + offsets[None, :]  # (N, S)
    cols = col0[:, None] + offsets[None, :]
    px, _ = action_space.pixel_to_xy(0, cols)  # (N, S): x of each window column
    _, py = action_space.pixel_to_xy(rows, 0)  # (N, S): y of each window row
    dx = (px - x[:, None])[:, None, :]  # (N, 1, S)
    dy = (py - y[:, None])[:, :, None]  # (N, S, 1)
    c, s = np.cos(theta)[:, None, None], np.sin(theta)[:, None, None]
    u = np.abs(c * dx + s * dy)  # along the closing axis
    v = np.abs(-s * dx + c * dy)  # along the finger width
    across = v < half_width
    window = np.where(across & (u < half_open), open_value,
                      np.where(across & (u >= half_open) & (u < half_span), finger_value, 0.0)).astype(np.float32)

    out = np.zeros((n, size, size), dtype=np.float32)
    inside = ((rows >= 0) & (rows < size))[:, :, None] & ((cols >= 0) & (cols < size))[:, None, :]
    idx_n, idx_r, idx_c = np.nonzero(inside & (window != 0))
    out[idx_n, rows[idx_n, idx_r], cols[idx_n, idx_c]] = window[idx_n, idx_r, idx_c]
    return out[0] if scalar else out


class _ResidualBlock(nn.Module):
    """relu(conv(relu(conv(x))) + shortcut(x)); the modules may be escnn or plain torch."""

    def __init__(self, conv1: nn.Module, conv2: nn.Module, shortcut: nn.Module | None):
        super().__init__()
        self.conv1, self.conv2, self.shortcut = conv1, conv2, shortcut

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        skip = x if self.shortcut is None else apply_module(self.shortcut, x)
        # pointwise ReLU on plain tensors: equivariant for regular fields, identical to escnn's ReLU
        return F.relu(apply_module(self.conv2, apply_module(self.conv1, x)) + skip)


class GroupMaxPool(nn.Module):
    """Group pooling of regular fields: max over each field's |G| channels, ``(B, F*|G|, H, W) -> (B, F, H, W)``.

    The same operation as escnn's ``GroupPooling`` on regular fields, written in plain torch so that the exported
    critic needs nothing from escnn (escnn exports ``GroupPooling`` to its own ``MaxPoolChannels``).
    """

    def __init__(self, group_order: int):
        super().__init__()
        self.group_order = group_order

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, c = x.shape[:2]
        return x.reshape(b, c // self.group_order, self.group_order, *x.shape[2:]).amax(dim=2)


class _CriticWiring(nn.Module):
    """stem -> [avg pool 2x -> residual blocks] per stage -> invariant pooling -> global mean & max -> MLP."""

    stem: nn.Module
    stages: nn.ModuleList
    group_pool: nn.Module | None
    head: nn.Module

    def forward(self, inputs: torch.Tensor) -> torch.Tensor:
        """``(B, 4, H, W)`` (channels as ``CRITIC_INPUTS``) -> ``(B,)`` unbounded score logits."""
        if inputs.shape[1] != len(CRITIC_INPUTS):
            raise ValueError(f"CriticNet expects {len(CRITIC_INPUTS)} input channels {CRITIC_INPUTS}, "
                             f"got {inputs.shape[1]}")
        scale = inputs.new_tensor([HEIGHT_SCALE_PER_M, 1.0, 1.0, 1.0]).view(1, -1, 1, 1)
        x = apply_module(self.stem, inputs * scale)
        for stage in self.stages:
            x = F.avg_pool2d(x, 2)
            for block in stage:
                x = block(x)
        if self.group_pool is not None:
            x = self.group_pool(x)
        pooled = torch.cat([x.mean(dim=(-2, -1)), x.amax(dim=(-2, -1))], dim=1)
        return self.head(pooled).squeeze(1)


def _mlp_head(n_features: int) -> nn.Module:
    return nn.Sequential(nn.Linear(2 * n_features, n_features), nn.ReLU(inplace=True), nn.Linear(n_features, 1))


class CriticNet(_CriticWiring):
    """C_N-invariant ResNet grasp critic.

    Departures from the paper (which gives only "ResNet, C6, group pooling at the end"): residual blocks of two
    3x3 convolutions at 1/2, 1/4, ... resolution after a full-resolution stem, 2x2 average pooling between stages
    (exact at 180 degrees, low aliasing at 60), and global mean + max pooling of the group-pooled features into a
    two-layer MLP. Sizes from ``ModelSettings.critic_widths`` / ``critic_blocks``.
    """

    kind = "criticnet"

    def __init__(self, settings: ModelSettings | None = None):
        super().__init__()
        self.settings = settings = (settings or ModelSettings()).validate()
        gs, k = rotation_gspace(settings.group_order), settings.kernel_size
        widths = settings.critic_widths
        self.stem = equivariant_conv(trivial_type(gs, len(CRITIC_INPUTS)), regular_type(gs, widths[0]), k)
        stages, prev = [], widths[0]
        for w in widths:
            blocks = []
            for _ in range(settings.critic_blocks):
                t_in, t_out = regular_type(gs, prev), regular_type(gs, w)
                shortcut = None if prev == w else equivariant_conv(t_in, t_out, 1, relu=False)
                blocks.append(_ResidualBlock(equivariant_conv(t_in, t_out, k),
                                             equivariant_conv(t_out, t_out, k, relu=False), shortcut))
                prev = w
            stages.append(nn.ModuleList(blocks))
        self.stages = nn.ModuleList(stages)
        self.group_pool = GroupMaxPool(settings.group_order)
        self.head = _mlp_head(widths[-1])
