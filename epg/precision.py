"""Arithmetic precision of the nets' heavy passes: ``fp32``, or ``bf16`` (bfloat16 mixed precision: convolutions
in bfloat16 under ``torch.autocast``, weights, optimiser state, losses and the final Q or score layers in float32).

Where it applies (each stage's own setting; the default is ``bf16``, a difference from the paper, which does not
say): step 1's training (``train_grasp.precision``, ``train_critic.precision``: Lightning's ``bf16-mixed``; the
validation in float32), PushNet's bandit updates (``push.precision``) and the baselines' Q-networks in training and
evaluation (``baselines.precision``, kept in their checkpoint). In training the nets' last layers run in bfloat16
too and their outputs are cast to float32 for the loss; the baselines' 1x1 head runs in float32. Every map that a
greedy choice ranks stays float32: EPG's nets act in float32 everywhere (a bfloat16 map has 8 significant bits, so
its argmax would fall on ties), and a baseline's Q comes out of its float32 head.

Measured on a 2-core AVX-512-BF16 CPU (``python -m epg.bench.precision``, 2026-12-25): a C6 PushNet update
(batch 2) 1.5-1.6x, the twin's (batch 8) 1.4x, a C6 GraspNet training step 1.6-1.9x, CriticNet's 1.2x and a
baseline's 18-orientation Q maps 1.6x faster than in float32. A CPU without bfloat16 instructions (no
``avx512_bf16`` or ``amx_bf16`` in ``/proc/cpuinfo``) may be slower in ``bf16``: set ``fp32``.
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
    check_device_supports(precision, device)
    return torch.autocast(torch.device(device).type, dtype=torch.bfloat16)


def check_device_supports(precision: str, device: torch.device | str) -> None:
    """A clear error where ``bf16`` cannot run: a CUDA GPU without bfloat16 (before Ampere: V100, T4)."""
    device = torch.device(device)
    if precision == "bf16" and device.type == "cuda" and not torch.cuda.is_bf16_supported():
        raise ValueError(f"precision bf16: the GPU {torch.cuda.get_device_name(device)} has no bfloat16; set "
                         "train_grasp.precision, train_critic.precision, push.precision and baselines.precision to "
                         "fp32")


def full_precision(device: torch.device | str = "cpu") -> contextlib.AbstractContextManager:
    """Float32 inside an autocast region (the layers whose outputs are ranked or regressed)."""
    return torch.autocast(torch.device(device).type, enabled=False)


def lightning_precision(precision: str) -> str:
    """Lightning's ``precision`` argument for ours."""
    return {"fp32": "32-true", "bf16": "bf16-mixed"}[check_precision(precision, "precision")]
