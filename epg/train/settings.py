"""Settings of the step-1 training stages: params.yaml sections ``train_grasp`` (GraspTrainSettings) and
``train_critic`` (CriticTrainSettings), two classes on one base so that each section has its own defaults."""

from __future__ import annotations

from dataclasses import dataclass

STRATEGIES = ("auto", "ddp")


@dataclass(frozen=True)
class TrainSettings:
    """What both trainings read; its defaults are GraspNet's (GraspTrainSettings), CriticTrainSettings changes a
    few. Code that takes either section's settings type-hints this class."""

    epochs: int = 10  # the budget cap: early stopping ends it (EPG's validation BCE rose after ~840 steps, 7 epochs)
    """Passes of ``steps_per_epoch`` batches (paper: 30 epochs GraspNet, 15 CriticNet over the full 3.6M labels);
    with ``patience`` > 0 the most it may train."""
    steps_per_epoch: int = 120  # every epoch draws 960 fresh crops (no repeats until all ~64k grasps are used)
    """Batches per epoch; 0 = one pass over the training set."""
    patience: int = 3  # early stopping; 0: every epoch (step-matched)
    """Early stopping: stop after this many epochs in a row without a lower validation loss (BCE for GraspNet,
    MSE for CriticNet) and keep the best epoch's net; ``epochs`` is then the budget cap. 0 = train all ``epochs``
    and keep the last (the step-matched comparison of EPG and its twins)."""
    batch_size: int = 8
    lr: float = 1e-3
    crop_px: int = 64
    """Training crops of this side around labelled grasps (the nets are fully convolutional: inference runs on
    whole images); 0 = whole images."""
    closed_loop_counts: tuple[int, ...] = (5, 10, 15)
    """Object counts of the held-out test-object scenes used for closed-loop top-1 grasp success (GraspNet)."""
    closed_loop_scenes: int = 4
    """Scenes per object count for that check; every object of a scene is a target once. 0 = skip."""
    accelerator: str = "auto"  # auto: a GPU where there is one, else the CPU; or cpu, gpu
    """Where to train: "auto" (a CUDA GPU where there is one, else the CPU), "cpu" or "gpu"."""
    strategy: str = "auto"  # auto: one device; ddp: one per device (README: "Running the paper profile on a cluster")
    """Lightning's strategy: "auto" (one device) or "ddp" (one process per device, gradients averaged; on CPU
    processes too). Each rank trains on its own share of every epoch (epg/train/sampling.py)."""
    devices: int = 1  # per node: GPUs, or CPU processes
    """Devices (GPUs, or CPU processes) per node."""
    num_nodes: int = 1
    """Machines; each is started with the same command and Lightning's or the cluster's rank variables
    (MASTER_ADDR, MASTER_PORT, NODE_RANK; SLURM and torchrun set them)."""
    seed: int = 0
    weight_decay: float = 1e-5
    max_labels_per_crop: int = 256
    """GraspNet: at most this many labelled (pixel, orientation) entries per crop enter the BCE."""
    val_fraction: float = 0.1
    """Share of the store's scenes held out for validation (split by scene, never by grasp)."""
    train_labels: int = 0  # 0: every training label
    """> 0: train on a fixed random subset of this many of the training split's labelled grasps (the
    sample-efficiency study's stages set it); validation is unchanged."""
    augment: bool | None = None  # null: rotation augmentation for the twins only
    """Random rotations (multiples of the channel step) of inputs and labels; None = only for the
    non-equivariant twins (the paper's "non-equi + data aug" ablation)."""
    num_workers: int = 0
    """DataLoader worker processes (each opens the store itself); the nets dominate the cost on CPU."""
    threads: int = 2
    """torch CPU threads."""
    precision: str = "bf16"  # bf16: mixed precision (a C6 training step 1.2-1.9x faster on 2 cores); fp32
    """Arithmetic of training: "bf16" (Lightning's bf16-mixed: convolutions in bfloat16, weights and losses in
    float32; ``epg.precision``) or "fp32". A difference from the paper, which does not say."""

    def validate(self) -> TrainSettings:
        for name in ("epochs", "batch_size", "max_labels_per_crop", "threads"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1 (got {getattr(self, name)})")
        if self.steps_per_epoch < 0 or self.crop_px < 0 or self.num_workers < 0 or self.closed_loop_scenes < 0 \
                or self.patience < 0 or self.train_labels < 0:
            raise ValueError("steps_per_epoch, crop_px, num_workers, closed_loop_scenes, patience and train_labels "
                             "must be >= 0")
        if not 0.0 < self.val_fraction < 1.0:
            raise ValueError(f"val_fraction must be in (0, 1) (got {self.val_fraction})")
        from epg.devices import ACCELERATORS

        if self.accelerator not in ACCELERATORS:
            raise ValueError(f"accelerator must be one of {ACCELERATORS} (got {self.accelerator!r})")
        from epg.precision import check_precision

        check_precision(self.precision, "precision")
        if self.strategy not in STRATEGIES:
            raise ValueError(f"strategy must be one of {STRATEGIES} (got {self.strategy!r})")
        if self.devices < 1 or self.num_nodes < 1:
            raise ValueError(f"devices and num_nodes must be >= 1 (got {self.devices}, {self.num_nodes})")
        if self.strategy == "auto" and self.devices * self.num_nodes > 1:
            raise ValueError(f"devices={self.devices}, num_nodes={self.num_nodes} need strategy: ddp")
        if self.lr <= 0:
            raise ValueError(f"lr must be positive (got {self.lr})")
        return self


@dataclass(frozen=True)
class GraspTrainSettings(TrainSettings):
    """params.yaml ``train_grasp``: GraspNet's training (BCE, eq. 1), with the defaults of TrainSettings."""


@dataclass(frozen=True)
class CriticTrainSettings(TrainSettings):
    """params.yaml ``train_critic``: CriticNet's training (MSE, eq. 2)."""

    epochs: int = 10  # the budget cap (EPG's validation AUC still crept up at 12 epochs, 2,400 steps); ~17 s each
    steps_per_epoch: int = 200  # 3,200 fresh grasps per epoch
    batch_size: int = 16
    crop_px: int = 48
    """Side of the crop around each grasp that CriticNet scores; 0 = whole images. Recorded in the CriticNet
    checkpoint, from which the push stages, the evaluation and ``epg.act`` read it."""
    closed_loop_scenes: int = 0  # CriticNet has no closed-loop check
