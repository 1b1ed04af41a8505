"""Shared fixtures for the network tests: small settings, smooth disk-masked scenes, rotation-error measures."""

from __future__ import annotations

from types import SimpleNamespace

import cv2
import numpy as np
import pytest
import torch

from epg.action_space import ActionSpace
from epg.models import ModelSettings

torch.set_num_threads(1)

SMALL = dict(grasp_widths=(4, 8, 8), critic_widths=(4, 8), push_unet1_widths=(4, 8, 8),
             push_unet2_widths=(4, 8, 8), push_graph_fields=4, graph_edge_threshold_px=20.0)
"""Widths small enough for a 1-core test run; equivariance does not depend on width."""


@pytest.fixture(scope="session")
def small_settings():
    def make(image_size: int = 48, **kw) -> ModelSettings:
        return ModelSettings(image_size=image_size, **{**SMALL, **kw}).validate()
    return make


def disk(size: int, radius_frac: float) -> np.ndarray:
    """Boolean disk of radius ``radius_frac * size`` about the image centre."""
    yy, xx = np.mgrid[:size, :size] - (size - 1) / 2
    return yy**2 + xx**2 < (radius_frac * size) ** 2


def make_scene(rng: np.random.Generator, size: int, n_objects: int) -> tuple[np.ndarray, np.ndarray]:
    """Smooth height map (float32, zero outside an inscribed disk) and label image (int64, 0 = background).

    Objects are random rotated boxes, each with its own height; the height is blurred so that rotating by
    non-90-degree angles (bilinear) barely changes it.
    """
    height = np.zeros((size, size), np.float32)
    labels = np.zeros((size, size), np.int64)
    lo, hi = 0.28 * size, 0.72 * size
    for i in range(n_objects):
        r, c = rng.uniform(lo, hi, 2)
        w, h = rng.uniform(0.08, 0.18, 2) * size
        box = np.round(cv2.boxPoints(((c, r), (w, h), rng.uniform(0, 180)))).astype(np.int32)
        cv2.fillPoly(height, [box], float(rng.uniform(0.3, 1.0)))
        lab = np.zeros((size, size), np.uint8)
        cv2.fillPoly(lab, [box], 1)
        labels[lab > 0] = i + 1
    height = cv2.GaussianBlur(height, (0, 0), 1.5)
    outside = ~disk(size, 0.5 - 2.0 / size)
    height[outside] = 0
    labels[outside] = 0
    return height, labels


def relative_error(a: np.ndarray, b: np.ndarray, region: np.ndarray | None = None) -> float:
    """||a - b|| / ||b|| over the pixels of ``region`` (all pixels if None)."""
    if region is not None:
        a, b = a[..., region], b[..., region]
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def max_relative_error(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


def perturb_plain_convs(model: torch.nn.Module, rel_std: float, seed: int = 0) -> None:
    """Add Gaussian noise (``rel_std`` times each filter's std) to every plain Conv2d of an exported net.

    Independent noise on each tap breaks the weight sharing between rotated filters that makes the net
    equivariant, while keeping the output's scale: the control for the loose 60-degree bounds.
    """
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for m in model.modules():
            if isinstance(m, torch.nn.Conv2d):
                m.weight += rel_std * m.weight.std() * torch.randn(m.weight.shape, generator=g)


@pytest.fixture(scope="session")
def tools() -> SimpleNamespace:
    """The helpers above, as a fixture (test modules here are not importable packages)."""
    return SimpleNamespace(disk=disk, make_scene=make_scene, relative_error=relative_error,
                           max_relative_error=max_relative_error, perturb_plain_convs=perturb_plain_convs,
                           action_space=lambda size: ActionSpace(image_size=size))
