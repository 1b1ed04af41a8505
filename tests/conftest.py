import os

import pytest
import torch

torch.set_num_threads(1)
os.environ.setdefault("OMP_NUM_THREADS", "1")


@pytest.fixture(autouse=True)
def _own_ray_only(monkeypatch):
    """Ray tests start their own local Ray: never one of the user's clusters named by RAY_ADDRESS."""
    monkeypatch.delenv("RAY_ADDRESS", raising=False)


def _busy_ray_worker(root_pid: int):
    import psutil

    for p in psutil.Process(root_pid).children(recursive=True):
        try:
            if " ".join(p.cmdline()).startswith("ray::_ray_task"):
                return p
        except psutil.NoSuchProcess:
            continue
    return None


@pytest.fixture
def busy_ray_worker():
    """``find(root_pid)``: a Ray worker process inside a task among the descendants of ``root_pid`` (a test's own
    Ray: its workers descend from the process that started it), or None."""
    return _busy_ray_worker


@pytest.fixture(scope="module")
def sim():
    from epg.sim.env import PushGraspSim

    s = PushGraspSim()
    yield s
    s.close()
