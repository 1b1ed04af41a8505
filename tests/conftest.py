import os

import pytest
import torch

torch.set_num_threads(1)
os.environ.setdefault("OMP_NUM_THREADS", "1")


@pytest.fixture(scope="module")
def sim():
    from epg.sim.env import PushGraspSim

    s = PushGraspSim()
    yield s
    s.close()
