"""PushNet (the paper's phi, Fig. 5): U-Net1 -> object graph + graph attention -> U-Net2 -> push Q-maps.

Inputs: height map ``(B, 1, H, W)`` (metres), target mask ``(B, 1, H, W)`` and the object label image ``(B, H, W)``
(0 = background, 1..M = object ids, the target among them). As in Fig. 5, U-Net1 sees depth and the target mask;
the object masks enter through the graph. Output: ``(B, n_push, H, W)`` Q-values, channel k pushing in direction
``k * 360 / n_push`` degrees (CCW from +x).

Output representation: ``n_push / N`` copies of the regular representation of C_N (3 x 6 for C6), escnn order
``e = copy * N + r``; project channel ``k = r * copies + copy``, so a 60-degree CCW scene rotation shifts k by +3.
"""

from __future__ import annotations

import torch
from torch import nn

from epg.models.configuration import HEIGHT_SCALE_PER_M, ModelSettings
from epg.models.graph_attention import (
    GraphAttention,
    broadcast_nodes,
    object_masks,
    pool_nodes,
    target_graph,
    target_index,
)
from epg.models.graspnet import orientation_permutation
from epg.models.unet import EquivariantUNet, r2conv, regular_type, rotation_gspace, trivial_type

PUSH_UNET1_INPUTS = ("height", "target_mask")
"""Channel order of U-Net1's input, built inside ``forward``."""


class _PushWiring(nn.Module):
    """Shared forward of ``PushNet`` and its plain twin; submodules are built by the subclasses."""

    unet1: nn.Module
    attention: GraphAttention
    unet2: nn.Module
    channel_order: torch.Tensor

    def __init__(self, settings: ModelSettings | None):
        super().__init__()
        self.settings = settings = (settings or ModelSettings()).validate()
        self.threshold_px = float(settings.graph_edge_threshold_px)

    def forward(self, height: torch.Tensor, target_mask: torch.Tensor, labels: torch.Tensor,
                target_id: torch.Tensor | None = None) -> torch.Tensor:
        """Push Q-maps ``(B, n_push, H, W)``.

        Args:
            target_id: optional ``(B,)`` object ids of the targets (<= 0: no target); by default the id overlapping
                ``target_mask`` most. Samples of a batch may hold different numbers of objects: ids absent from a
                sample give empty masks, which get no node, no edge and no broadcast.
        """
        target_mask = target_mask.to(height.dtype)
        feats = self.unet1(torch.cat([height * HEIGHT_SCALE_PER_M, target_mask], dim=1))
        # float32 masks whatever the features' precision: the graph's areas and centroids (and so its edges) are
        # the same under bfloat16 autocast (PushNet's bandit updates, epg.precision) as when it acts in float32
        masks = object_masks(labels).float()
        if target_id is None:
            target = target_index(masks, target_mask)
        else:
            target = target_id.to(device=feats.device, dtype=torch.long).reshape(-1) - 1
            if (target >= masks.shape[1]).any():
                raise ValueError(f"target_id {target_id.tolist()} exceeds the largest label {masks.shape[1]}")
            target = target.clamp(min=-1)
        nodes, area = pool_nodes(feats, masks)
        nodes = self.attention(nodes, target_graph(masks, area, target, self.threshold_px))
        fused = torch.cat([feats, broadcast_nodes(nodes, masks)], dim=1)
        return self.unet2(fused).index_select(1, self.channel_order)


class PushNet(_PushWiring):
    """C_N-equivariant PushNet.

    Departures from the paper: sizes from ``ModelSettings`` (the paper gives none); node features are masked
    averages of U-Net1's last feature map (the paper's "feature maps ... segmented by object masks"); a single
    dot-product attention layer on a star graph around the target (see ``graph_attention``); graph features are
    concatenated (not added) with U-Net1's features before U-Net2.
    """

    kind = "pushnet"

    def __init__(self, settings: ModelSettings | None = None):
        super().__init__(settings)
        settings = self.settings
        gs, k = rotation_gspace(settings.group_order), settings.kernel_size
        w1, g = settings.push_unet1_widths[0], settings.push_graph_fields
        n = settings.unet_convs_per_level
        self.unet1 = EquivariantUNet(trivial_type(gs, len(PUSH_UNET1_INPUTS)), settings.push_unet1_widths,
                                     None, k, n)
        node_t, graph_t = regular_type(gs, w1), regular_type(gs, g)
        self.attention = GraphAttention(r2conv(node_t, graph_t, 1), r2conv(node_t, graph_t, 1),
                                        r2conv(node_t, graph_t, 1), graph_t.size)
        copies = settings.n_push_orientations // settings.group_order
        self.unet2 = EquivariantUNet(regular_type(gs, w1 + g), settings.push_unet2_widths,
                                     regular_type(gs, copies), k, n)
        self.register_buffer("channel_order",
                             orientation_permutation(settings.n_push_orientations, settings.group_order),
                             persistent=False)
