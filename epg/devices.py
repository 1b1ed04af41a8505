"""Where the nets run: ``accelerator`` settings ("auto", "cpu", "gpu") to torch devices."""

from __future__ import annotations

import torch

ACCELERATORS = ("auto", "cpu", "gpu")


def resolve_device(accelerator: str = "auto") -> torch.device:
    """"auto": the first CUDA GPU where there is one, else the CPU; "gpu" without a GPU is an error."""
    if accelerator not in ACCELERATORS:
        raise ValueError(f"accelerator must be one of {ACCELERATORS} (got {accelerator!r})")
    if accelerator == "gpu" and not torch.cuda.is_available():
        raise ValueError("accelerator: gpu, but torch sees no CUDA GPU on this machine (use auto or cpu)")
    if accelerator == "cpu" or not torch.cuda.is_available():
        return torch.device("cpu")
    return torch.device("cuda")


def device_of(net: torch.nn.Module) -> torch.device:
    """The device a net's parameters live on (CPU for a net without parameters)."""
    for p in net.parameters():
        return p.device
    return torch.device("cpu")
