"""The executors: the local pool and Ray give the same results in the same order; a Ray task lost with its
worker is rerun; bad settings are named."""

import contextlib
import os
import signal
import sys
import threading
import time
from itertools import combinations
from pathlib import Path

import pytest

from epg.execution import ExecutorSettings, run_ordered
from epg.settings import from_mapping

_STATE: dict = {}
RAY = str(Path(sys.executable).parent / "ray")  # the venv's own `ray` command, also when the venv is not activated


def _init(offset: int) -> None:
    _STATE["offset"] = offset
    _STATE["pid"] = os.getpid()


def _task(i: int) -> tuple[int, int]:
    time.sleep(0.05 * (i % 3))  # uneven task times: results must still come back in task order
    return i, i * i + _STATE["offset"]


def _slow_task(i: int) -> tuple[int, int, float, float]:
    t0 = time.time()
    time.sleep(0.6)
    return i, os.getpid(), t0, time.time()


def _counted_task(item: tuple[int, str]) -> int:
    """Leaves a file per attempt in the folder; task 1 raises."""
    i, folder = item
    Path(folder, f"attempt-{i}-{os.getpid()}-{time.time_ns()}").touch()
    if i == 1:
        raise ValueError("a bug in task 1")
    return i


@pytest.mark.parametrize("kind,workers", [("pool", 1), ("pool", 2), ("ray", 1), ("ray", 2)])
def test_results_come_back_in_task_order_with_the_worker_state(kind, workers, request):
    if kind == "ray":
        request.getfixturevalue("local_ray")
    out = list(run_ordered(_task, range(9), workers, _init, (7,), ExecutorSettings(kind=kind)))
    assert out == [(i, i * i + 7) for i in range(9)]


def test_a_ray_task_that_raises_is_not_retried(tmp_path, local_ray):
    """An exception raised by the task itself is a bug: it stops the run with the task's error, after one attempt
    (retries are for tasks lost with their worker), even with retries allowed."""
    items = [(i, str(tmp_path)) for i in range(3)]
    with pytest.raises(ValueError, match="a bug in task 1"):
        list(run_ordered(_counted_task, items, 1, _init, (0,), ExecutorSettings(kind="ray", max_retries=2)))
    assert len(list(tmp_path.glob("attempt-1-*"))) == 1


def test_a_ray_task_lost_with_its_worker_is_rerun(busy_ray_worker, fresh_ray):
    # a Ray of its own (after the tests that share one): on warm workers the survivor runs every task before the
    # killed worker's replacement is up, so the two-at-a-time check below would see no overlap. Twelve tasks (7 s
    # one by one) leave the replacement time to start on a busy machine: with six, the survivor once ran them all
    # while the replacement started (a CI-like run on 2 cores)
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
    out = list(run_ordered(_slow_task, range(12), 2, _init, (0,), ExecutorSettings(kind="ray", max_retries=2)))
    assert killed, "no Ray worker was seen running a task"
    assert [i for i, *_ in out] == list(range(12))  # every task, once, in order: the lost one was rerun
    # two workers: some two tasks ran at the same time (one worker, even a restarted one, runs them one by one)
    assert any(a[2] < b[3] and b[2] < a[3] for a, b in combinations(out, 2))


def test_bad_executor_settings_are_named():
    with pytest.raises(ValueError, match="executor.kind"):
        from_mapping(ExecutorSettings, {"kind": "dask"}, "params.yaml: executor")
    with pytest.raises(ValueError, match="executor.max_retries"):
        from_mapping(ExecutorSettings, {"max_retries": -1}, "params.yaml: executor")
    with pytest.raises(ValueError, match="unknown key"):
        from_mapping(ExecutorSettings, {"adress": "auto"}, "params.yaml: executor")
    with pytest.raises(ValueError, match="executor.address.*Ray Client"):
        from_mapping(ExecutorSettings, {"address": "ray://head:10001"}, "params.yaml: executor")
    assert from_mapping(ExecutorSettings, {"address": "auto"}, "params.yaml: executor").address == "auto"


def test_a_ray_client_address_in_the_environment_is_refused(monkeypatch):
    monkeypatch.setenv("RAY_ADDRESS", "ray://head:10001")
    with pytest.raises(ValueError, match="RAY_ADDRESS.*not supported"):
        ExecutorSettings(kind="ray").ray_address()
    monkeypatch.setenv("RAY_ADDRESS", "head:6379")
    assert ExecutorSettings(kind="ray").ray_address() == "head:6379"


def test_a_running_cluster_is_joined_by_its_address_and_left_running(tmp_path):
    """`ray start --head` (token authentication on, as Ray 2.60 sets it up), then a driver with RAY_ADDRESS: the
    tasks run on that cluster, and the cluster is still up after the driver has gone."""
    import socket
    import subprocess

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"127.0.0.1:{port}"
    env = {k: v for k, v in os.environ.items() if k not in ("RAY_ADDRESS", "RAY_AUTH_MODE")}
    head = subprocess.Popen([RAY, "start", "--head", "--block", f"--port={port}", "--num-cpus=2",
                             "--include-dashboard=false", "--node-ip-address=127.0.0.1"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        for _ in range(120):  # until the head answers
            if subprocess.run([RAY, "status", f"--address={address}"], capture_output=True,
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
        for _ in range(30):  # still up: its resources are listed again once the driver's session is gone
            status = subprocess.run([RAY, "status", f"--address={address}"], capture_output=True, text=True,
                                    env={**env, "RAY_AUTH_MODE": "token"}, timeout=120)
            if status.returncode == 0 and "/2.0 CPU" in status.stdout:
                break
            time.sleep(1)  # "No cluster status. It may take a few seconds ...": the autoscaler's report lags
        assert status.returncode == 0 and "/2.0 CPU" in status.stdout, status.stdout + status.stderr
    finally:  # this test's cluster only (not `ray stop`, which stops every Ray of the user)
        # SIGTERM, then SIGKILL to what is left of the cluster's own process group: Ray's graceful stop waits
        # ~30 s for its GCS server, and nothing is checked after this point
        os.killpg(head.pid, signal.SIGTERM)
        with contextlib.suppress(subprocess.TimeoutExpired):
            head.wait(timeout=5)
        with contextlib.suppress(ProcessLookupError):
            os.killpg(head.pid, signal.SIGKILL)
        head.wait(timeout=120)
