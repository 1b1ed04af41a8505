"""Build GraspNet, CriticNet and PushNet, equivariant or their plain twins, from ``ModelSettings``."""

from __future__ import annotations

from collections.abc import Callable

from torch import nn

from epg.models.configuration import ModelSettings
from epg.models.criticnet import CriticNet
from epg.models.graspnet import GraspNet
from epg.models.pushnet import PushNet
from epg.models.twins import CriticNetCNN, GraspNetCNN, PushNetCNN


def build_graspnet(settings: ModelSettings | None = None) -> nn.Module:
    """``GraspNet`` if ``settings.equivariant`` else ``GraspNetCNN``: (B, 1, H, W) -> (B, n_grasp, H, W) logits."""
    settings = settings or ModelSettings()
    return GraspNet(settings) if settings.equivariant else GraspNetCNN(settings)


def build_criticnet(settings: ModelSettings | None = None) -> nn.Module:
    """``CriticNet`` if ``settings.equivariant`` else ``CriticNetCNN``: (B, 4, H, W) -> (B,) score logits."""
    settings = settings or ModelSettings()
    return CriticNet(settings) if settings.equivariant else CriticNetCNN(settings)


def build_pushnet(settings: ModelSettings | None = None) -> nn.Module:
    """``PushNet`` if ``settings.equivariant`` else ``PushNetCNN``: (height, target mask, labels) -> Q-maps."""
    settings = settings or ModelSettings()
    return PushNet(settings) if settings.equivariant else PushNetCNN(settings)


BUILDERS: dict[str, Callable[[ModelSettings], nn.Module]] = {
    "graspnet": build_graspnet,
    "criticnet": build_criticnet,
    "pushnet": build_pushnet,
}
"""Builders by the nets' ``kind`` attribute."""


def build_model(kind: str, settings: ModelSettings | None = None) -> nn.Module:
    if kind not in BUILDERS:
        raise ValueError(f"unknown model kind {kind!r}; expected one of {sorted(BUILDERS)}")
    return BUILDERS[kind](settings)
