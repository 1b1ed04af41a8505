"""Shared training loop of the step-1 stages: Lightning Trainer (CPU or GPU, ``accelerator``), MLflow logging,
last-good checkpoints."""

from __future__ import annotations

import csv
import math
import os
import time
from pathlib import Path

import lightning as L
import torch
from lightning.pytorch.callbacks import TQDMProgressBar

from epg.devices import resolve_device
from epg.models.checkpoint import save_checkpoint
from epg.precision import check_device_supports, lightning_precision
from epg.report.curves import plot_curves
from epg.train.seeding import seed_everything  # noqa: F401  (the stages' seeding, re-exported)


def is_rank_zero() -> bool:
    """False in the extra processes of a DDP run (started by Lightning, torchrun or SLURM): they train, and
    leave the MLflow run, the checkpoint and the reports to rank 0."""
    return all(os.environ.get(k, "0") == "0" for k in ("RANK", "LOCAL_RANK", "NODE_RANK", "SLURM_PROCID"))


class LastGoodCheckpoint(L.Callback):
    """After every validation with finite metrics, overwrite ``path`` with the net's weights.

    With ``patience`` > 0 (early stopping), only a validation whose loss (``module.val_loss_key``) is the lowest so
    far writes the checkpoint, and training stops after ``patience`` validations in a row without one: the
    checkpoint is then the best epoch's net. ``best`` is the index in ``module.history`` of the epoch kept. A
    validation with a non-finite loss counts as one without improvement. Under DDP every rank decides on rank 0's
    loss (broadcast), so that all ranks stop at the same epoch: a rank that stopped alone would leave the others
    waiting in their next gradient all-reduce."""

    def __init__(self, path: Path, settings, crop_px: int | None = None, patience: int = 0):
        self.path, self.settings, self.crop_px, self.saved = Path(path), settings, crop_px, 0
        self.patience, self.best, self.best_loss, self.waited = patience, None, math.inf, 0

    def on_validation_end(self, trainer, module) -> None:
        if trainer.sanity_checking or module.nan_stop or not module.history:
            return
        last = module.history[-1]
        finite = all(math.isfinite(v) for k, v in last.items() if k.startswith("val_") and k != "val_auc")
        loss = float(trainer.strategy.broadcast(last[module.val_loss_key] if finite else math.inf, src=0))
        if not math.isfinite(loss) or (self.patience and loss >= self.best_loss):
            self.waited += 1
            if self.patience and self.waited >= self.patience:
                trainer.should_stop = True
            return
        self.best, self.best_loss, self.waited = len(module.history) - 1, loss, 0
        if trainer.global_rank == 0:
            save_checkpoint(self.path, module.net, self.settings, self.crop_px)
            self.saved += 1


def fit(module, data: L.LightningDataModule, settings, model_settings, checkpoint: Path, curve_csv: Path,
        mlflow_run_id: str | None) -> dict:
    """Train; returns {"history": [...], "best": index of the epoch whose net was written, "wall_s": ...,
    "stopped_on_nan": bool}."""
    torch.set_num_threads(settings.threads)
    seed_everything(settings.seed)
    logger = False
    if mlflow_run_id:
        from lightning.pytorch.loggers import MLFlowLogger

        from epg.tracking import EXPERIMENT, tracking_uri

        logger = MLFlowLogger(experiment_name=EXPERIMENT, tracking_uri=tracking_uri(), run_id=mlflow_run_id)
    # CriticNet's input is a crop: its checkpoint records the side, for whoever scores with it
    saver = LastGoodCheckpoint(checkpoint, model_settings, settings.crop_px if module.net.kind == "criticnet"
                               else None, settings.patience)
    # the tqdm bar (not rich's) also shows progress when the output goes to a log file
    bar = TQDMProgressBar(refresh_rate=10)
    device = resolve_device(settings.accelerator)
    check_device_supports(settings.precision, device)
    trainer = L.Trainer(max_epochs=settings.epochs, accelerator="gpu" if device.type == "cuda" else "cpu",
                        precision=lightning_precision(settings.precision),
                        devices=settings.devices, num_nodes=settings.num_nodes, strategy=settings.strategy,
                        use_distributed_sampler=False,  # the datamodule shares each epoch out between the ranks
                        logger=logger,
                        callbacks=[saver, bar], enable_checkpointing=False, num_sanity_val_steps=0,
                        log_every_n_steps=10, enable_model_summary=False, default_root_dir=str(checkpoint.parent))
    t0 = time.time()
    trainer.fit(module, datamodule=data)
    wall = time.time() - t0
    if trainer.global_rank != 0:  # a DDP rank Lightning started: rank 0 writes the checkpoint and the reports
        raise SystemExit(0)
    if saver.saved == 0:
        raise RuntimeError(f"training produced no finite validation: no checkpoint written to {checkpoint}")
    curve_csv.parent.mkdir(parents=True, exist_ok=True)
    with curve_csv.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(module.history[0]))
        w.writeheader()
        w.writerows(module.history)
    plot_curves(curve_csv, curve_csv.with_suffix(".png"), f"{type(module.net).__name__} ({checkpoint.name})",
                module.val_loss_key)
    return {"history": module.history, "best": saver.best, "wall_s": wall, "stopped_on_nan": module.nan_stop}
