"""Settings of the step-1 training stages (params.yaml sections train_grasp and train_critic)."""

from __future__ import annotations

from dataclasses import dataclass

STRATEGIES = ("auto", "ddp")


@dataclass(frozen=True)
class TrainSettings:
    epochs: int = 6
    """Passes of ``steps_per_epoch`` batches (paper: 30 epochs GraspNet, 15 CriticNet over the full 3.6M labels)."""
    steps_per_epoch: int = 100
    """Batches per epoch; 0 = one pass over the training set."""
    batch_size: int = 8
    lr: float = 1e-3
    weight_decay: float = 1e-5
    crop_px: int = 64
    """Training crops of this side around labelled grasps (the nets are fully convolutional: inference runs on
    whole images); 0 = whole images."""
    max_labels_per_crop: int = 256
    """GraspNet: at most this many labelled (pixel, orientation) entries per crop enter the BCE."""
    val_fraction: float = 0.1
    """Share of the store's scenes held out for validation (split by scene, never by grasp)."""
    augment: bool | None = None
    """Random rotations (multiples of the channel step) of inputs and labels; None = only for the
    non-equivariant twins (the paper's "non-equi + data aug" ablation)."""
    closed_loop_counts: tuple[int, ...] = (5, 10, 15)
    """Object counts of the held-out test-object scenes used for closed-loop top-1 grasp success (GraspNet)."""
    closed_loop_scenes: int = 4
    """Scenes per object count for that check; every object of a scene is a target once. 0 = skip."""
    seed: int = 0
    num_workers: int = 0
    """DataLoader worker processes (each opens the store itself); the nets dominate the cost on CPU."""
    threads: int = 2
    """torch CPU threads."""
    accelerator: str = "auto"
    """Where to train: "auto" (a CUDA GPU where there is one, else the CPU), "cpu" or "gpu"."""
    strategy: str = "auto"
    """Lightning's strategy: "auto" (one device) or "ddp" (one process per device, gradients averaged; on CPU
    processes too). Each rank trains on its own share of every epoch (epg/train/sampling.py)."""
    devices: int = 1
    """Devices (GPUs, or CPU processes) per node."""
    num_nodes: int = 1
    """Machines; each is started with the same command and Lightning's or the cluster's rank variables
    (MASTER_ADDR, MASTER_PORT, NODE_RANK; SLURM and torchrun set them)."""

    def validate(self) -> TrainSettings:
        for name in ("epochs", "batch_size", "max_labels_per_crop", "threads"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1 (got {getattr(self, name)})")
        if self.steps_per_epoch < 0 or self.crop_px < 0 or self.num_workers < 0 or self.closed_loop_scenes < 0:
            raise ValueError("steps_per_epoch, crop_px, num_workers and closed_loop_scenes must be >= 0")
        if not 0.0 < self.val_fraction < 1.0:
            raise ValueError(f"val_fraction must be in (0, 1) (got {self.val_fraction})")
        from epg.devices import ACCELERATORS

        if self.accelerator not in ACCELERATORS:
            raise ValueError(f"accelerator must be one of {ACCELERATORS} (got {self.accelerator!r})")
        if self.strategy not in STRATEGIES:
            raise ValueError(f"strategy must be one of {STRATEGIES} (got {self.strategy!r})")
        if self.devices < 1 or self.num_nodes < 1:
            raise ValueError(f"devices and num_nodes must be >= 1 (got {self.devices}, {self.num_nodes})")
        if self.strategy == "auto" and self.devices * self.num_nodes > 1:
            raise ValueError(f"devices={self.devices}, num_nodes={self.num_nodes} need strategy: ddp")
        if self.lr <= 0:
            raise ValueError(f"lr must be positive (got {self.lr})")
        return self
