"""GraspNet (the paper's pi): height map -> dense grasp logits over 18 orientations x H x W.

Output representation (Sec. III-F): each C6 element acts on six orientation sub-channels, a 36-dimensional
representation over 360 degrees at 10 degrees; the gripper's 180-degree symmetry is quotiented out, leaving
``36 / N`` copies of the quotient representation of C_N w.r.t. C_2 (``N / 2`` dimensions each): 6 x 3 = 18 channels
for C6. escnn orders channels copy-major (``e = copy * N/2 + c``) and its generator moves coset c to c + 1 for a
counter-clockwise rotation (as ``np.rot90``). The project's channel ``k`` (grasp angle ``k * 180 / 18`` degrees)
is ``k = c * copies + copy``, so a 60-degree CCW rotation shifts k by +6 (mod 18), as ``ActionSpace.rotate_grasp_map``
expects. The tests check this direction against rotations of the input.
"""

from __future__ import annotations

import torch
from escnn import nn as enn
from torch import nn

from epg.models.configuration import HEIGHT_SCALE_PER_M, ModelSettings
from epg.models.unet import EquivariantUNet, rotation_gspace, trivial_type


def orientation_permutation(n_channels: int, field_size: int) -> torch.Tensor:
    """Index ``perm`` with ``project[:, k] = escnn[:, perm[k]]`` for ``n_channels / field_size`` permutation fields.

    escnn channel ``e = copy * field_size + c``; project channel ``k = c * copies + copy``: a generator step
    (c -> c + 1) then shifts k by ``copies``.
    """
    copies = n_channels // field_size
    k = torch.arange(n_channels)
    c, copy = k // copies, k % copies
    return copy * field_size + c


class GraspNet(nn.Module):
    """C_N-equivariant U-Net: ``(B, 1, H, W)`` height map (metres) -> ``(B, n_grasp, H, W)`` logits.

    Departure from the paper: sizes from ``ModelSettings`` (the paper gives none).
    """

    kind = "graspnet"

    def __init__(self, settings: ModelSettings | None = None):
        super().__init__()
        self.settings = settings = (settings or ModelSettings()).validate()
        gs = rotation_gspace(settings.group_order)
        quotient = gs.quotient_repr(2)  # C_N / C_2: orientations modulo 180 degrees
        copies = settings.n_grasp_orientations // quotient.size
        out_type = enn.FieldType(gs, copies * [quotient])
        self.unet = EquivariantUNet(trivial_type(gs, 1), settings.grasp_widths, out_type, settings.kernel_size,
                                    settings.unet_convs_per_level)
        self.register_buffer("channel_order", orientation_permutation(out_type.size, quotient.size), persistent=False)

    def forward(self, height: torch.Tensor) -> torch.Tensor:
        return self.unet(height * HEIGHT_SCALE_PER_M).index_select(1, self.channel_order)
