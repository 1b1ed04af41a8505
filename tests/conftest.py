import json
import os
import select
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import torch

# The longest tests (over 20 s each on 2 cores), run first: pytest-xdist hands tests out in collection order, and a
# long test collected late runs alone at the end while the other worker idles.
LONG_FIRST = (
    "tests/test_pipeline.py::test_pipeline_end_to_end_on_tiny_settings",
    "tests/evaluation/test_push_gain_tasks.py::test_the_check_is_the_same_on_every_executor_and_as_the_sequential_one",
    "tests/data/test_store.py::test_ray_gives_the_pools_store_even_when_a_worker_is_killed_mid_collection",
    "tests/test_execution.py::test_a_running_cluster_is_joined_by_its_address_and_left_running",
    "tests/evaluation/test_tasks.py::test_results_do_not_depend_on_the_number_of_workers_or_the_executor",
    "tests/evaluation/test_shared_rules.py::test_the_push_gain_scenes_give_the_same_records_with_fewer_drops",
    "tests/test_execution.py::test_a_ray_task_lost_with_its_worker_is_rerun",
)


def pytest_collection_modifyitems(config, items):
    rank = {nodeid: i for i, nodeid in enumerate(LONG_FIRST)}
    items.sort(key=lambda item: rank.get(item.nodeid, len(rank)))  # stable: the rest keep their order

ROOT = Path(__file__).resolve().parents[1]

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


@pytest.fixture(scope="session")
def _session_ray():
    """Stops the shared local Ray (``local_ray``) at the end of the session."""
    yield
    if "ray" in sys.modules and sys.modules["ray"].is_initialized():
        sys.modules["ray"].shutdown()


@pytest.fixture
def local_ray(_session_ray):
    """One local Ray of 2 CPUs shared by the in-process Ray tests of the session, instead of one per test (starting
    a local Ray takes seconds on 2 cores). ``run_ordered`` joins a Ray that is already up and leaves it running, so
    the executor code under test is the same; a stage starting and stopping its own local Ray is still tested by
    ``fresh_ray`` tests and by the Ray collection subprocess of tests/data/test_store.py."""
    import ray

    from epg.execution import ExecutorSettings, start_ray

    if not ray.is_initialized():
        with pytest.MonkeyPatch.context() as mp:  # never one of the user's clusters (see _own_ray_only)
            mp.delenv("RAY_ADDRESS", raising=False)
            start_ray(ExecutorSettings(kind="ray"), 2)


@pytest.fixture
def fresh_ray(_session_ray):
    """No Ray is up when the test starts (the shared one is stopped): the code under test starts its own, with
    cold workers, as a stage does."""
    if "ray" in sys.modules and sys.modules["ray"].is_initialized():
        sys.modules["ray"].shutdown()


@pytest.fixture(scope="module")
def sim():
    from epg.sim.env import PushGraspSim

    s = PushGraspSim()
    yield s
    s.close()


@pytest.fixture(scope="session")
def python(tmp_path_factory):
    """``python(*argv, cwd=ROOT, env=None, timeout=None)``: what `python *argv` (``-m MODULE ...``, ``-c CODE ...`` or
    ``SCRIPT ...``) does in ``cwd``, in this process's environment updated with ``env``, as a
    subprocess.CompletedProcess (returncode, stdout, stderr). Each run is a process of its own, forked from one
    server that imported torch, escnn, lightning, ... once for the session (tests/stage_server.py): a fresh
    interpreter spends about 10 s on those imports on 2 cores, and the tests run dozens of stages."""
    logs = tmp_path_factory.mktemp("python")
    with (logs / "server.log").open("w") as log:
        # unbuffered: a line read must not take the next answer along out of select's sight
        server = subprocess.Popen([sys.executable, str(ROOT / "tests" / "stage_server.py")], cwd=ROOT, bufsize=0,
                                  stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=log)
    count = 0

    def run(*argv, cwd: str | Path = ROOT, env: dict | None = None, timeout: float | None = None
            ) -> subprocess.CompletedProcess:
        nonlocal count
        bad = sorted(k for k in env or {} if k.startswith("PYTHON"))
        if bad:  # read when an interpreter starts: a forked child would silently not apply them
            raise ValueError(f"the python fixture cannot set {bad} (use subprocess with a fresh interpreter)")
        count += 1
        out, err = logs / f"{count}.out", logs / f"{count}.err"
        first, *args = (str(a) for a in argv)
        if first in ("-m", "-c"):
            what, *args = args
            command = {"module" if first == "-m" else "code": what}
        else:
            command = {"script": first}
        # the environment of this moment, as a subprocess inherits it (with a test's monkeypatching)
        command.update(args=args, cwd=str(cwd), env={**os.environ, **(env or {})}, stdout=str(out),
                       stderr=str(err))
        server.stdin.write(json.dumps(command).encode() + b"\n")
        pid = answer()
        if not select.select([server.stdout], [], [], timeout)[0]:  # as subprocess.run(timeout=...): kill it
            os.kill(pid, signal.SIGKILL)
            answer()
            raise subprocess.TimeoutExpired(["python", *argv], timeout, out.read_text(), err.read_text())
        return subprocess.CompletedProcess(["python", *argv], answer(), out.read_text(), err.read_text())

    def answer() -> int:
        line = server.stdout.readline()
        assert line, f"the test's Python server died: {(logs / 'server.log').read_text()[-3000:]}"
        return json.loads(line)

    yield run
    server.stdin.close()
    server.wait(timeout=60)
