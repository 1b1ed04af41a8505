"""Step 2's learners: PushNet by the Huber loss of eq. 3 on the chosen push's Q against its reward, and
CriticNet fine-tuned with MSE on the imagined grasps and their simulated outcomes.

Both nets stay in train mode for the whole of step 2 and act under ``torch.no_grad()``: escnn caches expanded
filters in eval mode, so a net put in eval mode and then updated would keep acting with its old filters (and a
second backward through the cache fails).
"""

from __future__ import annotations

from collections import deque

import numpy as np
import torch
import torch.nn.functional as F

from epg.action_space import ActionSpace
from epg.devices import device_of
from epg.models.augmentation import random_rotation_deg, rotation_augment
from epg.models.inputs import critic_inputs
from epg.policy.episodes import Transition
from epg.precision import autocast, check_precision


class PushLearner:
    """Huber regression of Q(chosen push) on its reward; a batch is the newest transition plus others drawn from
    a replay of recent ones. ``augment`` (the twin): each sample becomes ``rotations`` rotated copies, evenly spaced
    from a random multiple of 20 degrees (6: the C6 orbit that the equivariant net learns from for free; 1: one
    random rotation)."""

    def __init__(self, pushnet: torch.nn.Module, space: ActionSpace, lr: float, huber_delta: float, batch_size: int,
                 replay_size: int, augment: bool, rng: np.random.Generator, rotations: int = 1,
                 precision: str = "fp32"):
        if rotations < 1 or space.n_push % rotations:
            raise ValueError(f"rotations must divide the {space.n_push} push directions (got {rotations})")
        self.net, self.space, self.delta, self.batch_size = pushnet.train(), space, huber_delta, batch_size
        self.augment, self.rng, self.rotations = augment, rng, rotations
        self.precision = check_precision(precision, "precision")
        self.opt = torch.optim.Adam(pushnet.parameters(), lr=lr)
        self.replay: deque[Transition] = deque(maxlen=replay_size)

    def add(self, t: Transition) -> None:
        self.replay.append(t)

    def _samples(self, t: Transition) -> list[Transition]:
        """The transition as the update sees it: itself, or (the twin) its rotated copies."""
        if not self.augment:
            return [t]
        if self.rotations == 1:
            return [self._sample(t)]
        base = random_rotation_deg(self.rng, 360.0 / self.space.n_push)
        return [self._sample(t, (base + j * 360.0 / self.rotations) % 360.0) for j in range(self.rotations)]

    def _sample(self, t: Transition, angle: float | None = None) -> Transition:
        if not self.augment:
            return t
        angle = random_rotation_deg(self.rng, 360.0 / self.space.n_push) if angle is None else angle
        k, r, c = t.action
        rot = rotation_augment(self.space, angle, images=t.height, masks=t.labels,
                               push_index=(np.array([k]), np.array([r]), np.array([c])))
        if not rot.push_valid[0] or not (rot.masks == t.target).any():
            return t  # the rotated push left the image or the target vanished: keep the sample unrotated
        (k2, r2, c2) = (int(v[0]) for v in rot.push_index)
        return Transition(rot.images.astype(np.float32), rot.masks, t.target, (k2, r2, c2), t.reward)

    def update(self) -> float:
        """One Adam step; returns the Huber loss."""
        newest = self.replay[-1]
        others = [self.replay[i] for i in self.rng.integers(len(self.replay), size=self.batch_size - 1)]
        batch = [s for t in [newest, *others] for s in self._samples(t)]
        dev = device_of(self.net)
        height = torch.from_numpy(np.stack([t.height for t in batch]).astype(np.float32))[:, None].to(dev)
        labels = torch.from_numpy(np.stack([t.labels for t in batch]).astype(np.int64)).to(dev)
        target = torch.tensor([t.target for t in batch], device=dev)
        tmask = (labels == target[:, None, None]).to(torch.float32)[:, None]
        with autocast(self.precision, dev):  # bf16: the convolutions in bfloat16 (epg.precision)
            q = self.net(height, tmask, labels, target)
        k, r, c = (torch.tensor(v, device=dev) for v in zip(*(t.action for t in batch), strict=True))
        q_a = q[torch.arange(len(batch), device=dev), k, r, c].float()
        reward = torch.tensor([t.reward for t in batch], dtype=q_a.dtype, device=dev)
        loss = huber(q_a, reward, self.delta)
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        self.opt.step()
        return float(loss.detach())


def huber(q: torch.Tensor, target: torch.Tensor, delta: float) -> torch.Tensor:
    """Eq. 3, mean over the batch: 0.5 (r - Q)^2 where |r - Q| <= delta, else delta (|r - Q| - 0.5 delta)."""
    return F.huber_loss(q, target, delta=delta)


class CriticFineTuner:
    """MSE between sigmoid(CriticNet) and the simulated outcome of the grasps the imagination module tried."""

    def __init__(self, criticnet: torch.nn.Module, space: ActionSpace, crop_px: int, lr: float, batch_size: int,
                 replay_size: int, rng: np.random.Generator):
        self.net, self.space, self.crop, self.batch_size, self.rng = criticnet.train(), space, crop_px, batch_size, rng
        self.opt = torch.optim.Adam(criticnet.parameters(), lr=lr) if lr > 0 else None
        self.replay: deque = deque(maxlen=replay_size)

    def add(self, height: np.ndarray, labels: np.ndarray, target: int, choice, success: bool) -> None:
        maps = critic_inputs(height, labels, target, (choice.x, choice.y, choice.theta), self.space, self.crop)
        self.replay.append((maps, float(success)))

    def update(self) -> float | None:
        """One Adam step on a batch of recent imagined grasps; returns the MSE (None: nothing to learn yet)."""
        if self.opt is None or not self.replay:
            return None
        pick = self.rng.integers(len(self.replay), size=min(self.batch_size, len(self.replay)))
        dev = device_of(self.net)
        x = torch.from_numpy(np.stack([self.replay[i][0] for i in pick])).to(dev)
        y = torch.tensor([self.replay[i][1] for i in pick], dtype=torch.float32, device=dev)
        self.net.train()
        loss = F.mse_loss(torch.sigmoid(self.net(x)).reshape(-1), y)
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        self.opt.step()
        return float(loss.detach())
