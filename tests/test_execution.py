"""The executors: the local pool and Ray give the same results in the same order; a Ray task lost with its
worker is rerun; bad settings are named."""

import os
import signal
import threading
import time
from pathlib import Path

import pytest

from epg.execution import ExecutorSettings, run_ordered
from epg.settings import from_mapping

_STATE: dict = {}


def _init(offset: int) -> None:
    _STATE["offset"] = offset
    _STATE["pid"] = os.getpid()


def _task(i: int) -> tuple[int, int]:
    time.sleep(0.05 * (i % 3))  # uneven task times: results must still come back in task order
    return i, i * i + _STATE["offset"]


def _slow_task(i: int) -> tuple[int, int]:
    time.sleep(0.6)
    return i, os.getpid()


@pytest.mark.parametrize("kind,workers", [("pool", 1), ("pool", 2), ("ray", 1), ("ray", 2)])
def test_results_come_back_in_task_order_with_the_worker_state(kind, workers):
    out = list(run_ordered(_task, range(9), workers, _init, (7,), ExecutorSettings(kind=kind)))
    assert out == [(i, i * i + 7) for i in range(9)]


def test_a_ray_task_lost_with_its_worker_is_rerun(busy_ray_worker):
    killed = []

    def kill_a_busy_worker():
        deadline = time.time() + 60
        while time.time() < deadline and not killed:
            for p in filter(None, [busy_ray_worker(os.getpid())]):
                    os.kill(p.pid, signal.SIGKILL)
                    killed.append(p.pid)
                    break
            time.sleep(0.05)

    threading.Thread(target=kill_a_busy_worker, daemon=True).start()
    out = list(run_ordered(_slow_task, range(6), 2, _init, (0,), ExecutorSettings(kind="ray", max_retries=2)))
    assert killed, "no Ray worker was seen running a task"
    assert [i for i, _ in out] == list(range(6))  # every task, once, in order: the lost one was rerun
    assert len({pid for _, pid in out}) >= 2


def test_bad_executor_settings_are_named():
    with pytest.raises(ValueError, match="executor.kind"):
        from_mapping(ExecutorSettings, {"kind": "dask"}, "params.yaml: executor")
    with pytest.raises(ValueError, match="executor.max_retries"):
        from_mapping(ExecutorSettings, {"max_retries": -1}, "params.yaml: executor")
    with pytest.raises(ValueError, match="unknown key"):
        from_mapping(ExecutorSettings, {"adress": "auto"}, "params.yaml: executor")


def test_a_running_cluster_is_joined_by_its_address_and_left_running(tmp_path):
    """`ray start --head` (token authentication on, as Ray 2.60 sets it up), then a driver with RAY_ADDRESS: the
    tasks run on that cluster, and the cluster is still up after the driver has gone."""
    import socket
    import subprocess
    import sys

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"127.0.0.1:{port}"
    env = {k: v for k, v in os.environ.items() if k not in ("RAY_ADDRESS", "RAY_AUTH_MODE")}
    head = subprocess.Popen(["ray", "start", "--head", "--block", f"--port={port}", "--num-cpus=2",
                             "--include-dashboard=false", "--node-ip-address=127.0.0.1"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        for _ in range(120):  # until the head answers
            if subprocess.run(["ray", "status", f"--address={address}"], capture_output=True,
                              env={**env, "RAY_AUTH_MODE": "token"}, timeout=60).returncode == 0:
                break
            time.sleep(1)
        driver = ("from tests.test_execution import _init, _task\n"
                  "from epg.execution import ExecutorSettings, run_ordered\n"
                  "print(list(run_ordered(_task, range(5), 0, _init, (3,), ExecutorSettings(kind='ray'))))\n")
        run = subprocess.run([sys.executable, "-c", driver], capture_output=True, text=True, timeout=300,
                             env={**env, "RAY_ADDRESS": address}, cwd=Path(__file__).resolve().parents[1])
        assert run.returncode == 0, run.stderr[-3000:]
        assert "[(0, 3), (1, 4), (2, 7), (3, 12), (4, 19)]" in run.stdout
        assert f":{port}" in run.stderr and "Connected to Ray cluster" in run.stderr  # joined, did not start one
        status = subprocess.run(["ray", "status", f"--address={address}"], capture_output=True, text=True,
                                env={**env, "RAY_AUTH_MODE": "token"}, timeout=120)
        assert status.returncode == 0 and "/2.0 CPU" in status.stdout, status.stdout + status.stderr
    finally:  # this test's cluster only (not `ray stop`, which stops every Ray of the user)
        os.killpg(head.pid, signal.SIGTERM)
        head.wait(timeout=120)
