"""Fixtures of the evaluation tests: untrained tiny nets saved as checkpoints (the tasks' logic does not need good
nets, only deterministic ones, nor nets of the real width)."""

import pytest
import torch

from epg.models.checkpoint import save_checkpoint
from epg.models.configuration import ModelSettings
from epg.models.factory import build_criticnet, build_graspnet, build_pushnet

SIZE = 32
WIDTHS = dict(grasp_widths=(4, 8, 8), critic_widths=(4, 8), push_unet1_widths=(4, 8, 8), push_unet2_widths=(4, 8, 8),
              push_graph_fields=4)
"""Narrow nets (as tests/models/conftest.py's): every worker of every test builds them from the checkpoints, and
building the default-width escnn nets takes about 5x longer."""


@pytest.fixture(scope="session")
def tiny_checkpoints(tmp_path_factory):
    folder = tmp_path_factory.mktemp("nets")
    ms = ModelSettings(image_size=SIZE, **WIDTHS).validate()
    torch.manual_seed(0)
    paths = {}
    for name, build in (("graspnet", build_graspnet), ("criticnet", build_criticnet), ("pushnet", build_pushnet)):
        paths[name] = str(save_checkpoint(folder / f"{name}.pt", build(ms), ms,
                                          crop_px=16 if name == "criticnet" else None))
    return paths
