"""The baselines' goal-conditioned Q-network: VPG-style fully convolutional, over rotated inputs (Zeng et al. 2018,
as used by Xu et al. 2021 and Wang et al. 2022).

For orientation channel ``k`` (angle ``theta_k`` in the action space's convention: a grasp's closing axis, a push's
direction of motion) the input is rotated by ``-theta_k``, so the action points along image +x; the trunk and head
give one Q value per pixel for that axis-aligned action, and the map is rotated back by ``+theta_k``. So the
orientation comes from rotating the input, not from output channels, and the net is shared by all orientations.

Departures from the papers (stated in the README's differences):
- Both papers use two ImageNet-pretrained DenseNet-121 trunks (colour and depth). No pretrained weights can be
  downloaded here, so the trunk has DenseNet's structure (dense blocks, transition layers) but is small enough for a
  CPU and trained from scratch; the input is the height map and the goal mask (no colour: our nets see depth only).
- The orientations are the action space's (18 grasp angles over 180 degrees, 18 push directions over 360), not
  VPG's 16 rotations over 360: the simulator, the pictures and the evaluation all share one action space.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from epg.models.configuration import HEIGHT_SCALE_PER_M
from epg.precision import autocast, check_precision, full_precision


@dataclass(frozen=True)
class QNetSettings:
    """Size of one Q-network (grasp or push)."""

    stem_width: int = 16  # channels after the strided stem
    growth: int = 12  # DenseNet growth rate
    layers_per_block: tuple[int, ...] = (3, 3)  # dense blocks, each followed by a transition (but the last)
    head_width: int = 32  # the two 1x1 convolutions of VPG's head
    # 26k parameters per net, two nets per method (EPG's GraspNet: 169k, its PushNet twin 178k): 0.11 s for 18
    # orientations at 128 px on 2 cores; twice the width costs twice the time per action

    def validate(self) -> QNetSettings:
        if self.stem_width < 1 or self.growth < 1 or self.head_width < 1:
            raise ValueError("stem_width, growth and head_width must be >= 1")
        if not self.layers_per_block or min(self.layers_per_block) < 1:
            raise ValueError(f"layers_per_block must be a non-empty list of counts >= 1 (got {self.layers_per_block})")
        return self


class _DenseLayer(nn.Module):
    def __init__(self, c_in: int, growth: int):
        super().__init__()
        self.body = nn.Sequential(nn.BatchNorm2d(c_in), nn.ReLU(inplace=True),
                                  nn.Conv2d(c_in, growth, 3, padding=1, bias=False))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.cat([x, self.body(x)], dim=1)


def _dense_trunk(c_in: int, s: QNetSettings) -> tuple[nn.Sequential, int, int]:
    """Stem (stride 2), dense blocks with transitions (1x1 conv halving the channels, 2x2 average pool) between
    them; returns the trunk, its output channels and its total stride."""
    mods: list[nn.Module] = [nn.Conv2d(c_in, s.stem_width, 3, stride=2, padding=1, bias=False)]
    c, stride = s.stem_width, 2
    for i, n in enumerate(s.layers_per_block):
        for _ in range(n):
            mods.append(_DenseLayer(c, s.growth))
            c += s.growth
        if i < len(s.layers_per_block) - 1:
            mods += [nn.BatchNorm2d(c), nn.ReLU(inplace=True), nn.Conv2d(c, c // 2, 1, bias=False), nn.AvgPool2d(2)]
            c, stride = c // 2, stride * 2
    mods += [nn.BatchNorm2d(c), nn.ReLU(inplace=True)]
    return nn.Sequential(*mods), c, stride


def rotate(images: torch.Tensor, angles: torch.Tensor, grid: torch.Tensor | None = None) -> torch.Tensor:
    """Rotate ``(B, C, H, W)`` images counter-clockwise as displayed (row 0 on top, +y up) by ``angles`` (B,)
    radians about the image centre; bilinear, zeros outside. ``grid``: ``rotation_grid(angles, ...)`` of these
    images, computed before (the same tensor; ``q_maps`` keeps one per orientation set and image size)."""
    if grid is None:
        grid = rotation_grid(angles, images.shape, images.dtype)
    return F.grid_sample(images, grid, mode="bilinear", padding_mode="zeros", align_corners=False)


def rotation_grid(angles: torch.Tensor, shape, dtype: torch.dtype) -> torch.Tensor:
    """The sampling grid of ``rotate`` for images of ``shape`` (B, C, H, W) and ``angles`` (B,)."""
    cos, sin = torch.cos(angles), torch.sin(angles)
    # grid_sample maps output coordinates (x right, y down) to input ones: the inverse of the display rotation
    theta = torch.stack([torch.stack([cos, -sin, torch.zeros_like(cos)], -1),
                         torch.stack([sin, cos, torch.zeros_like(cos)], -1)], 1)
    return F.affine_grid(theta.to(dtype), list(shape), align_corners=False)


class GoalQNet(nn.Module):
    """``(B, 2, H, W)`` [height map, goal mask] and one angle per sample -> ``(B, H, W)`` Q values of the action at
    that angle at every pixel. ``q_maps`` gives all orientations of one observation.

    ``precision`` "bf16": the dense trunk runs in bfloat16 under autocast; the rotations and the 1x1 head run in
    float32, so the Q values (which the policies rank and the losses regress) are float32 (``epg.precision``)."""

    def __init__(self, settings: QNetSettings | None = None, precision: str = "fp32"):
        super().__init__()
        self.precision = check_precision(precision, "precision")
        self.settings = s = (settings or QNetSettings()).validate()
        self.trunk, c, self.stride = _dense_trunk(2, s)
        self.head = nn.Sequential(nn.Conv2d(c, s.head_width, 1), nn.BatchNorm2d(s.head_width), nn.ReLU(inplace=True),
                                  nn.Conv2d(s.head_width, 1, 1))

    @staticmethod
    def inputs(height: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """Stack ``(B, H, W)`` height maps (metres) and goal masks into the net's ``(B, 2, H, W)`` input."""
        return torch.stack([height * HEIGHT_SCALE_PER_M, goal.to(height.dtype)], 1)

    def forward(self, x: torch.Tensor, angles: torch.Tensor) -> torch.Tensor:
        return self._forward(x, angles, None)

    def _forward(self, x: torch.Tensor, angles: torch.Tensor, grids: tuple[torch.Tensor, torch.Tensor] | None
                 ) -> torch.Tensor:
        h, w = x.shape[-2:]
        pad = _pad_for(h, self.stride)  # so that no part of the scene leaves the frame when rotated
        xp = F.pad(x, (pad, pad, pad, pad))
        to_action, back = grids if grids is not None else (None, None)
        rotated = rotate(xp, -angles, to_action)  # float32, as the map's rotation back: the two stay exact inverses
        with autocast(self.precision, x.device):
            features = self.trunk(rotated)
        with full_precision(x.device):
            q = self.head(features.float())
        q = F.interpolate(q, size=xp.shape[-2:], mode="bilinear", align_corners=False)
        return rotate(q, angles, back)[:, 0, pad:pad + h, pad:pad + w]

    def q_maps(self, height: torch.Tensor, goal: torch.Tensor, angles: torch.Tensor) -> torch.Tensor:
        """``(n, H, W)`` Q maps of one ``(H, W)`` observation and goal mask at each of the ``n`` angles.

        The two rotation grids (to each action's frame and back) depend only on the angles and the image size, so
        they are computed once and kept (an evaluation asks for the same 18 orientations at every decision: 14 % of
        a decision's time went into recomputing them, measured); the maps are the same tensors as without."""
        x = self.inputs(height[None], goal[None]).expand(len(angles), -1, -1, -1)
        return self._forward(x, angles, self._grids(angles, x.shape[-2:]))

    def _grids(self, angles: torch.Tensor, size) -> tuple[torch.Tensor, torch.Tensor]:
        key = (tuple(angles.tolist()), tuple(size), angles.device)
        cache = self.__dict__.setdefault("_grid_cache", {})  # not a buffer: never saved, never moved
        if key not in cache:
            pad = _pad_for(size[0], self.stride)
            shape = (len(angles), 1, size[0] + 2 * pad, size[1] + 2 * pad)
            cache.clear()  # one orientation set per net in practice: keep the newest only
            cache[key] = (rotation_grid(-angles, shape, torch.float32), rotation_grid(angles, shape, torch.float32))
        return cache[key]


def _pad_for(size: int, stride: int) -> int:
    """Padding on each side so that the padded image holds the image's diagonal and divides by the stride."""
    full = math.ceil(size * math.sqrt(2) / stride) * stride
    full += (full - size) % 2
    return (full - size) // 2
