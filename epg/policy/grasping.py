"""Choosing grasps from GraspNet's dense map, and scoring them with CriticNet."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from epg.action_space import ActionSpace
from epg.devices import device_of
from epg.models.inputs import critic_inputs


@dataclass
class GraspChoice:
    x: float
    y: float
    theta: float
    index: tuple[int, int, int]  # channel, row, col
    q: float  # GraspNet's probability at that entry


@torch.no_grad()
def grasp_map(graspnet: torch.nn.Module, height: np.ndarray) -> np.ndarray:
    """GraspNet's success probabilities (n_grasp, H, W) for one height map (H, W) in metres."""
    x = torch.from_numpy(np.ascontiguousarray(height, dtype=np.float32))[None, None].to(device_of(graspnet))
    return torch.sigmoid(graspnet(x))[0].cpu().numpy()


def best_grasp_in_mask(q: np.ndarray, mask: np.ndarray, space: ActionSpace) -> GraspChoice | None:
    """The highest-scoring grasp whose centre lies on the mask (the paper filters the target's grasps by its
    mask); None for an empty mask."""
    if not mask.any():
        return None
    masked = np.where(mask[None], q, -np.inf)
    k, r, c = np.unravel_index(int(np.argmax(masked)), masked.shape)
    x, y, th = space.grasp_index_to_pose(k, r, c)
    return GraspChoice(float(x), float(y), float(th), (int(k), int(r), int(c)), float(q[k, r, c]))


@torch.no_grad()
def critic_score(criticnet: torch.nn.Module, height: np.ndarray, label: np.ndarray, target: int,
                 choice: GraspChoice, space: ActionSpace, crop_px: int) -> float:
    """CriticNet's score in [0, 1] of one grasp on the target (label id ``target`` of the label image)."""
    maps = critic_inputs(height, label, target, (choice.x, choice.y, choice.theta), space, crop_px)
    return float(torch.sigmoid(criticnet(torch.from_numpy(maps)[None].to(device_of(criticnet))))[0])
