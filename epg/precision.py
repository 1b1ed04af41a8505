"""Arithmetic precision of the nets' heavy passes: ``fp32``, or ``bf16`` (bfloat16 mixed precision: convolutions
in bfloat16 under ``torch.autocast``, weights, optimiser state, losses and the final Q or score layers in float32).

Where it applies (each stage's own setting; the default is ``bf16``, a difference from the paper, which does not
say): step 1's training (``train_grasp.precision``, ``train_critic.precision``: Lightning's ``bf16-mixed``),
PushNet's bandit updates (``push.precision``) and the baselines' Q-networks in training and evaluation
(``baselines.precision``, kept in their checkpoint). Greedy choices from EPG's maps (GraspNet's, PushNet's) stay in
float32 everywhere: a bfloat16 map has 8 significant bits, so its argmax would fall on ties.

Measured on a 2-core AVX-512-BF16 CPU (``python -m epg.bench.precision``): a PushNet update (batch 2) 1.7x and a
baseline's 18-orientation Q maps 3x faster than in float32; GraspNet's training step 1.65x. A CPU without bfloat16
instructions (no ``avx512_bf16`` or ``amx_bf16`` in ``/proc/cpuinfo``) may be slower in ``bf16``: set ``fp32``.
"""

from __future__ import annotations

import contextlib

import torch

PRECISIONS = ("fp32", "bf16")


def check_precision(value: str, where: str) -> str:
    """``value`` if it is a precision, else a ValueError naming the setting (``where``)."""
    if value not in PRECISIONS:
        raise ValueError(f"{where} must be one of {PRECISIONS} (got {value!r})")
    return value


def autocast(precision: str, device: torch.device | str = "cpu") -> contextlib.AbstractContextManager:
    """The context a heavy pass runs in: bfloat16 autocast for ``bf16``, nothing for ``fp32``."""
    check_precision(precision, "precision")
    if precision == "fp32":
        return contextlib.nullcontext()
    return torch.autocast(torch.device(device).type, dtype=torch.bfloat16)


def full_precision(device: torch.device | str = "cpu") -> contextlib.AbstractContextManager:
    """Float32 inside an autocast region (the layers whose outputs are ranked or regressed)."""
    return torch.autocast(torch.device(device).type, enabled=False)


def lightning_precision(precision: str) -> str:
    """Lightning's ``precision`` argument for ours."""
    return {"fp32": "32-true", "bf16": "bf16-mixed"}[check_precision(precision, "precision")]
