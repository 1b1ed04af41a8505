"""LightningModules of step 1: GraspNet with BCE on labelled map entries (eq. 1), CriticNet with MSE (eq. 2)."""

from __future__ import annotations

import math

import lightning as L
import numpy as np
import torch
import torch.nn.functional as F

from epg.precision import full_precision
from epg.train.metrics import calibration, roc_auc


class _StepOne(L.LightningModule):
    def __init__(self, net: torch.nn.Module, lr: float, weight_decay: float):
        super().__init__()
        self.net, self.lr, self.weight_decay = net, lr, weight_decay
        self.nan_stop = False
        self.history: list[dict] = []
        self._val_scores, self._val_labels, self._train_losses = [], [], []
        self.calibration_tables: list = []  # one per entry of ``history``

    def configure_optimizers(self):
        return torch.optim.Adam(self.net.parameters(), lr=self.lr, weight_decay=self.weight_decay)

    def _guard(self, loss: torch.Tensor) -> torch.Tensor | None:
        """Stop training on a non-finite loss; the last good checkpoint (saved after each finite epoch) stays.

        Under DDP every rank takes the same decision (a non-finite loss on any rank stops all of them) and skips
        the step with a zero loss rather than None, so that no rank waits in a gradient all-reduce alone."""
        finite = bool(torch.isfinite(loss))
        world = self.trainer.world_size if self._trainer is not None else 1
        if world > 1:
            finite = self.trainer.strategy.reduce_boolean_decision(finite, all=True)
        if not finite:
            self.nan_stop = True
            self.trainer.should_stop = True
            print(f"[train] non-finite loss at step {self.global_step}: stopping; keeping the last good checkpoint")
            if world > 1:
                return sum(p.sum() for p in self.net.parameters()) * 0.0  # finite zero gradients, on every rank
            return None
        self._train_losses.append(float(loss.detach()))
        self.log("train_loss", loss, prog_bar=True, on_step=True, on_epoch=False)
        return loss

    def on_validation_epoch_start(self) -> None:
        self._val_scores, self._val_labels = [], []

    def on_validation_epoch_end(self) -> None:
        if not self._val_scores or self.nan_stop:
            return
        p = np.concatenate(self._val_scores)
        y = np.concatenate(self._val_labels)
        eps = 1e-6
        bce = float(-np.mean(y * np.log(p + eps) + (1 - y) * np.log(1 - p + eps)))
        ece, table = calibration(p, y)
        metrics = {"val_bce": bce, "val_mse": float(np.mean((p - y) ** 2)),
                   "val_accuracy": float(np.mean((p > 0.5) == (y > 0.5))), "val_auc": roc_auc(p, y), "val_ece": ece,
                   "val_positive_rate": float(y.mean())}
        train = float(np.mean(self._train_losses)) if self._train_losses else math.nan
        self._train_losses = []
        self.log_dict({k: v for k, v in metrics.items() if not math.isnan(v)}, prog_bar=False)
        if not self.trainer.sanity_checking:
            self.history.append({"epoch": int(self.current_epoch), "step": int(self.global_step), "train_loss": train,
                                 **metrics})
            self.calibration_tables.append(table)


class GraspNetModule(_StepOne):
    """BCE between GraspNet's logits and the success labels at the labelled (orientation, pixel) entries."""

    val_loss_key = "val_bce"

    def training_step(self, batch, batch_idx):
        height, index, target, valid = batch
        logits = self._gather(self.net(height), index).float()  # bf16-mixed: the loss in float32
        loss = F.binary_cross_entropy_with_logits(logits[valid], target[valid])
        return self._guard(loss)

    @staticmethod
    def _gather(maps: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
        b = torch.arange(maps.shape[0])[:, None].expand(-1, index.shape[1])
        return maps[b, index[..., 0], index[..., 1], index[..., 2]]

    def validation_step(self, batch, batch_idx):
        height, index, target, valid = batch
        with full_precision(height.device):  # validated as it is used: in float32, whatever the training's precision
            p = torch.sigmoid(self._gather(self.net(height), index))
        self._val_scores.append(p[valid].detach().cpu().numpy())
        self._val_labels.append(target[valid].cpu().numpy())


class CriticNetModule(_StepOne):
    """MSE between CriticNet's score (sigmoid of its output) and the grasp's success label."""

    val_loss_key = "val_mse"

    def training_step(self, batch, batch_idx):
        maps, y = batch
        loss = F.mse_loss(torch.sigmoid(self.net(maps).float()), y)
        return self._guard(loss)

    def validation_step(self, batch, batch_idx):
        maps, y = batch
        with full_precision(maps.device):
            self._val_scores.append(torch.sigmoid(self.net(maps)).detach().cpu().numpy())
        self._val_labels.append(y.cpu().numpy())
