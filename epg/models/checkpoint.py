"""Checkpoints that load whatever mode (train/eval) the nets were in, and export to plain torch for inference.

escnn's convolutions register ``filter`` and ``expanded_bias`` buffers when switched to eval mode (the expanded
kernels) and delete them in train mode, so a state dict saved in one mode fails strict loading in the other; worse,
loading non-strictly into an eval-mode net would leave its cached filters stale. Here those buffers are never
saved, and weights are always loaded in train mode, after which the requested mode rebuilds the filters.
"""

from __future__ import annotations

import copy
from pathlib import Path

import torch
from escnn import nn as enn
from torch import nn

from epg.models.configuration import ModelSettings
from epg.models.factory import build_model
from epg.models.unet import weights_loaded_after

ESCNN_EVAL_BUFFERS = ("filter", "expanded_bias")
CHECKPOINT_FORMAT = "epg.models/1"


def strip_escnn_buffers(state_dict: dict) -> dict:
    """Copy of a state dict without escnn's eval-mode ``filter`` / ``expanded_bias`` buffers."""
    return {k: v for k, v in state_dict.items() if k.rsplit(".", 1)[-1] not in ESCNN_EVAL_BUFFERS}


def load_weights(model: nn.Module, state_dict: dict) -> nn.Module:
    """Load a state dict saved in either mode, strictly except for escnn's eval-mode buffers; keeps the mode."""
    was_training = model.training
    model.train()
    model.load_state_dict(strip_escnn_buffers(state_dict), strict=True)
    return model.train(was_training)


def save_checkpoint(path: str | Path, model: nn.Module, settings: ModelSettings | None = None,
                    crop_px: int | None = None) -> Path:
    """Write ``{kind, class, settings, crop_px, state_dict}`` (without escnn eval buffers) with ``torch.save``.

    ``crop_px``: the side of the crops a CriticNet was trained on (0: whole images; required for CriticNet, whose
    input is such a crop: whoever scores with the net reads it back with ``critic_crop_px``, not from params).
    """
    if getattr(model, "exported", False):
        raise ValueError("save the escnn model, not its export (export_for_inference rebuilds it)")
    if model.kind == "criticnet" and crop_px is None:
        raise ValueError(f"{path}: a CriticNet checkpoint must record the crop it was trained on (crop_px, "
                         f"train_critic.crop_px; 0: whole images)")
    settings = settings if settings is not None else model.settings
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {"format": CHECKPOINT_FORMAT, "kind": model.kind, "class": type(model).__name__,
               "settings": settings.to_dict(), "state_dict": strip_escnn_buffers(model.state_dict())}
    if crop_px is not None:
        payload["crop_px"] = int(crop_px)
    torch.save(payload, path)
    return path


def critic_crop_px(path: str | Path) -> int:
    """The crop side (pixels) a CriticNet checkpoint was trained on."""
    payload = torch.load(Path(path), map_location="cpu", weights_only=True)
    if payload.get("format") != CHECKPOINT_FORMAT or payload.get("kind") != "criticnet":
        raise ValueError(f"{path} is not a CriticNet checkpoint ({CHECKPOINT_FORMAT}, kind criticnet)")
    if "crop_px" not in payload:
        raise ValueError(f"{path}: this CriticNet checkpoint does not record its crop (written before checkpoints "
                         f"recorded it); retrain it with `dvc repro train_critic train_push` (train_push writes the "
                         f"fine-tuned CriticNet the evaluation loads)")
    return int(payload["crop_px"])


def load_checkpoint(path: str | Path, train: bool = False, map_location: str | torch.device = "cpu"
                    ) -> tuple[nn.Module, ModelSettings]:
    """Rebuild the net from its settings, load the weights and set train or eval mode."""
    payload = torch.load(Path(path), map_location=map_location, weights_only=True)
    if payload.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"{path} is not an {CHECKPOINT_FORMAT} checkpoint")
    settings = ModelSettings.from_dict(payload["settings"])
    with weights_loaded_after():  # no initial weights drawn: the strict load below overwrites every one
        model = build_model(payload["kind"], settings)
    if type(model).__name__ != payload["class"]:
        raise ValueError(f"{path} holds a {payload['class']}, its settings build a {type(model).__name__}")
    try:
        load_weights(model, payload["state_dict"])
    except RuntimeError as e:  # e.g. a twin PushNet written before its head shared one bias over the directions
        raise ValueError(f"{path}: its weights do not fit today's {type(model).__name__} (written by an older "
                         f"version of the net; rerun the stage that trains it, `dvc repro`): {e}") from e
    return model.train(train), settings


def _replace_escnn_modules(module: nn.Module) -> None:
    for name, child in module.named_children():
        if isinstance(child, enn.EquivariantModule):
            setattr(module, name, child.export())
        else:
            _replace_escnn_modules(child)


@torch.no_grad()
def export_for_inference(model: nn.Module) -> nn.Module:
    """A copy of the net in eval mode with every escnn block replaced by its plain-torch export.

    The wiring (skips, pooling, graph, channel permutation) already runs on plain tensors, so the copy computes
    the same outputs without escnn at run time. Plain twins are returned as an eval-mode copy.
    """
    was_training = model.training
    model.train()  # drops escnn's cached eval filters, which are non-leaf tensors that deepcopy refuses
    exported = copy.deepcopy(model).eval()
    model.train(was_training)
    _replace_escnn_modules(exported)
    exported.exported = True
    return exported.requires_grad_(False).eval()


def load_for_inference(path: str | Path) -> nn.Module:
    """The net of a checkpoint, exported for inference (the methods registry's loader of EPG's nets)."""
    return export_for_inference(load_checkpoint(path)[0])
