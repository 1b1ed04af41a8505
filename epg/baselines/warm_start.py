"""A supervised warm start of a baseline's grasp net on the grasp store that EPG's GraspNet learns from.

It stands in for what the originals start from and we cannot download here: ImageNet-pretrained DenseNet-121
trunks (Xu et al. 2021 and Wang et al. 2022) and Xu's pretrained goal-agnostic grasp net that guides exploration.
Each labelled grasp trial of the store is a goal-conditioned sample: the observation's height map, the mask of the
object the grasp was tried on as the goal (the goal channel, for nets that read one), the grasp's orientation
channel and pixel, and its outcome (1: that object was lifted). The loss is the online training's (Huber of the Q
value of the chosen action against its target, ``epg.baselines.train.QLearner``), so Q keeps its meaning there
(the chance of lifting the goal) and the decision threshold applies to it unchanged.

A difference from both papers (their nets start from ImageNet features, not from grasp trials of our simulator).
``pipeline.train_baseline`` runs it before the online stages when ``baselines.warm_start_steps`` > 0.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from epg.action_space import ActionSpace
from epg.baselines.nets import BaselineNets
from epg.baselines.network import GoalQNet
from epg.data.store import GraspStore
from epg.train.metrics import roc_auc

EVAL_CHUNK = 64  # trials per forward pass when scoring (a batch of thousands would hold gigabytes of activations)


class GraspTrials:
    """The store's labelled grasps as goal-conditioned samples, every observation in memory (the default store:
    about 240 height maps of 128 x 128)."""

    def __init__(self, store: GraspStore):
        self.height = store.load("obs/height")
        self.label = store.load("obs/label")
        index = store.load("grasp/index").astype(np.int64)  # orientation channel, row, column
        # a grasp centre drawn near the border (a mask pixel plus noise) can lie outside the image, where a Q map
        # has no pixel: not a sample
        h, w = self.height.shape[-2:]
        keep = (index[:, 1] >= 0) & (index[:, 1] < h) & (index[:, 2] >= 0) & (index[:, 2] < w) & (index[:, 0] >= 0)
        self.dropped = int((~keep).sum())
        self.index = index[keep]
        self.obs = store.load("grasp/obs").astype(np.int64)[keep]
        self.target = store.load("grasp/target").astype(np.int64)[keep]
        self.success = store.load("grasp/label").astype(np.float32)[keep]
        if not len(self.obs):
            raise ValueError(f"{store.path}: the grasp store holds no labelled grasps to warm start from")

    def __len__(self) -> int:
        return len(self.obs)

    def batch(self, pick: np.ndarray, nets: BaselineNets,
              crop_px: int = 0) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(net input (B, 2, H, W), the actions (B, 3), the outcomes (B,)) of the samples ``pick``.

        ``crop_px`` > 0: each sample is the ``crop_px`` square window of its observation centred on its grasp pixel
        (the table's height, 0, and an empty goal outside the image), its action read at the window's centre. The
        net is fully convolutional and its receptive field (``receptive_field_px``) is smaller than such a window,
        so a window gives the grasp's Q as the whole image does, up to the resampling of the rotation, at a
        fraction of the cost (the whole 128 px image is padded to 184 px for the rotation, a 64 px window to 92)."""
        o = self.obs[pick]
        goal = np.stack([nets.goal_channel(self.label[i] == t) for i, t in zip(o, self.target[pick], strict=True)])
        height, index = self.height[o].astype(np.float32), self.index[pick].copy()
        if crop_px:
            height, goal = _windows(height, index, crop_px), _windows(goal.astype(np.float32), index, crop_px)
            index[:, 1:] = crop_px // 2
        x = GoalQNet.inputs(torch.from_numpy(height), torch.from_numpy(goal.astype(np.float32)))
        return x, torch.from_numpy(index), torch.from_numpy(self.success[pick])


def _windows(images: np.ndarray, index: np.ndarray, size: int) -> np.ndarray:
    """(B, size, size) windows of (B, H, W) images, window b centred on pixel index[b, 1:], zeros outside."""
    from epg.models.inputs import crop_window

    return np.stack([crop_window(img, int(r), int(c), size) for img, (r, c) in zip(images, index[:, 1:],
                                                                                    strict=True)])


def receptive_field_px(settings) -> int:
    """The receptive field of a ``GoalQNet`` trunk and head in input pixels (3x3 convolutions at the stem's stride
    2 and after each transition's 2x2 pool; the bilinear upsampling adds one output cell)."""
    rf, stride = 3, 2
    for i, n in enumerate(settings.layers_per_block):
        rf += 2 * stride * n
        if i < len(settings.layers_per_block) - 1:
            rf += stride
            stride *= 2
    return rf + stride


def grasp_q(net: GoalQNet, x: torch.Tensor, actions: torch.Tensor, space: ActionSpace) -> torch.Tensor:
    """Q of each sample's action: the map at its orientation, read at its pixel."""
    maps = net(x, actions[:, 0].to(torch.float32) * space.grasp_step_rad)
    return maps[torch.arange(len(x)), actions[:, 1], actions[:, 2]]


def warm_start_grasp(nets: BaselineNets, trials: GraspTrials, space: ActionSpace, steps: int, batch_size: int,
                     lr: float, weight_decay: float, rng: np.random.Generator,
                     among: np.ndarray | None = None, crop_px: int = 0) -> list[dict]:
    """``steps`` Adam steps of the grasp net on random batches of the store's trials (``among``: only these
    trials, e.g. all but a validation share; ``crop_px``: windows around each grasp, see ``GraspTrials.batch``);
    returns one row per step (``step``, ``loss``). The net is left in eval mode, as the online training expects
    it between updates."""
    if steps < 0 or batch_size < 1:
        raise ValueError(f"warm start: steps must be >= 0 and batch_size >= 1 (got {steps}, {batch_size})")
    if crop_px and crop_px < receptive_field_px(nets.settings):
        raise ValueError(f"warm start: a window of {crop_px} px is smaller than the grasp net's receptive field "
                         f"({receptive_field_px(nets.settings)} px); set baselines.warm_start_crop_px to at least "
                         f"that, or 0 for whole images")
    among = np.arange(len(trials)) if among is None else np.asarray(among)
    if not len(among):
        raise ValueError("warm start: no trials to train on (among is empty)")
    net = nets.grasp
    opt = torch.optim.Adam(net.parameters(), lr=lr, weight_decay=weight_decay, betas=(0.9, 0.99))
    history = []
    for step in range(steps):
        x, actions, y = trials.batch(among[rng.integers(len(among), size=batch_size)], nets, crop_px)
        net.train()
        loss = F.smooth_l1_loss(grasp_q(net, x, actions, space), y)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        history.append({"step": step + 1, "loss": float(loss.detach())})
    net.eval()
    return history


@torch.no_grad()
def ranking_auc(nets: BaselineNets, trials: GraspTrials, space: ActionSpace, pick: np.ndarray) -> float:
    """How well the grasp net's Q ranks the trials ``pick`` (``roc_auc``: 0.5 is chance; nan without both
    outcomes)."""
    nets.grasp.eval()
    q, y = [], []
    for i in range(0, len(pick), EVAL_CHUNK):
        x, actions, outcome = trials.batch(pick[i:i + EVAL_CHUNK], nets)
        q.append(grasp_q(nets.grasp, x, actions, space).numpy())
        y.append(outcome.numpy() > 0.5)
    return roc_auc(np.concatenate(q), np.concatenate(y)) if q else float("nan")
