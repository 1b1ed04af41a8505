"""PushNet's feature fusion block (Fig. 5): object nodes from masked feature pooling, a target-centred graph, an
(equivariant) graph attention layer, and the broadcast of node features back onto the object masks.

Equivariance: a node feature is the average of a regular-field feature map over the object's mask; rotating the
scene rotates the map, permutes its channels and rotates the mask, so the node vector transforms by the regular
representation (exactly for rotations that map the pixel grid onto itself). Centroid distances are rotation
invariant, so is the graph. Attention logits are scaled dot products of equivariant query and key vectors,
which are invariant because the regular representation is a permutation (orthogonal) matrix; messages use a C_N
equivariant linear map (a 1x1 R2Conv on regular fields). The same code runs the plain twin with ``nn.Linear``.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from epg.models.unet import apply_module


def object_masks(labels: torch.Tensor, n_objects: int | None = None) -> torch.Tensor:
    """``(B, H, W)`` integer label image (0 = background, 1..M = objects) -> ``(B, M, H, W)`` float one-hot masks."""
    labels = labels.long()
    m = int(labels.max().item()) if n_objects is None else n_objects
    m = max(m, 1)
    ids = torch.arange(1, m + 1, device=labels.device).view(1, m, 1, 1)
    return (labels.unsqueeze(1) == ids).float()


def target_index(masks: torch.Tensor, target_mask: torch.Tensor) -> torch.Tensor:
    """Node index (object id - 1) overlapping the ``(B, 1, H, W)`` target mask most; -1 where it overlaps none."""
    overlap = torch.einsum("bmhw,bhw->bm", masks, target_mask.reshape(masks.shape[0], *masks.shape[-2:]).float())
    best = overlap.argmax(dim=1)
    return torch.where(overlap.amax(dim=1) > 0, best, torch.full_like(best, -1))


def pool_nodes(features: torch.Tensor, masks: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Masked average pooling of ``(B, C, H, W)`` features over ``(B, M, H, W)`` masks.

    Returns ``(B, M, C)`` node features and ``(B, M)`` mask areas in pixels (empty masks give zero nodes).
    """
    area = masks.sum(dim=(-2, -1))
    nodes = torch.einsum("bchw,bmhw->bmc", features, masks) / area.clamp(min=1.0).unsqueeze(-1)
    return nodes, area


def target_graph(masks: torch.Tensor, area: torch.Tensor, target: torch.Tensor, threshold_px: float) -> torch.Tensor:
    """``(B, M, M)`` adjacency: self loops on present objects; target <-> object edges within ``threshold_px``.

    Distances are between mask centroids in pixels (the paper's "spatial distance between the target and
    surrounding objects"; its exact distance and threshold are not given).
    """
    b, m, h, w = masks.shape
    rows = torch.arange(h, dtype=masks.dtype, device=masks.device).view(1, 1, h, 1)
    cols = torch.arange(w, dtype=masks.dtype, device=masks.device).view(1, 1, 1, w)
    denom = area.clamp(min=1.0)
    centroid = torch.stack([(masks * rows).sum(dim=(-2, -1)) / denom, (masks * cols).sum(dim=(-2, -1)) / denom], -1)
    present = area > 0
    has_target = target >= 0
    t = target.clamp(min=0)
    t_centroid = centroid[torch.arange(b), t]  # (B, 2)
    near = (centroid - t_centroid[:, None]).norm(dim=-1) <= threshold_px
    edge = near & present & has_target[:, None]  # (B, M): target -- object j
    is_target = torch.zeros(b, m, dtype=torch.bool, device=masks.device)
    is_target[torch.arange(b), t] = has_target
    adjacency = torch.diag_embed(present)
    adjacency = adjacency | (is_target[:, :, None] & edge[:, None, :]) | (edge[:, :, None] & is_target[:, None, :])
    return adjacency


def broadcast_nodes(nodes: torch.Tensor, masks: torch.Tensor) -> torch.Tensor:
    """``(B, M, C)`` node features painted onto their ``(B, M, H, W)`` masks -> ``(B, C, H, W)`` (0 on background)."""
    return torch.einsum("bmc,bmhw->bchw", nodes, masks)


class NodeLinear(nn.Module):
    """Apply a 1x1 conv (escnn R2Conv or its export) or an ``nn.Linear`` to ``(..., C)`` node vectors."""

    def __init__(self, module: nn.Module):
        super().__init__()
        self.module = module

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if isinstance(self.module, nn.Linear):
            return self.module(x)
        lead = x.shape[:-1]
        y = apply_module(self.module, x.reshape(-1, x.shape[-1], 1, 1))
        return y.reshape(*lead, y.shape[1])


class GraphAttention(nn.Module):
    """One single-head graph attention layer over a masked adjacency.

    ``h_i' = relu(sum_j alpha_ij V h_j)``, ``alpha_i = softmax_{j in N(i)} <Q h_i, K h_j> / sqrt(d)``. With Q, K, V
    equivariant linear maps between regular fields the logits are invariant and the layer equivariant.

    Departure from the paper: its "Equivariant Graph Attention Layer" is not specified further; this is the
    dot-product (transformer-style) form with one head, chosen because its logits are invariant for free.
    """

    def __init__(self, query: nn.Module, key: nn.Module, value: nn.Module, key_dim: int):
        super().__init__()
        self.query, self.key, self.value = NodeLinear(query), NodeLinear(key), NodeLinear(value)
        self.scale = 1.0 / math.sqrt(key_dim)

    def forward(self, nodes: torch.Tensor, adjacency: torch.Tensor) -> torch.Tensor:
        """``(B, M, C)`` nodes, ``(B, M, M)`` bool adjacency -> ``(B, M, C_out)``; nodes without edges give 0."""
        logits = torch.einsum("bic,bjc->bij", self.query(nodes), self.key(nodes)) * self.scale
        logits = logits.masked_fill(~adjacency, float("-inf"))
        alpha = torch.softmax(logits, dim=-1).nan_to_num(0.0)  # rows without any edge are all -inf
        return torch.relu(torch.einsum("bij,bjc->bic", alpha, self.value(nodes)))
