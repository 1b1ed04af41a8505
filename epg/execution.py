"""Where the simulation-heavy work runs: a local process pool (the default, nothing to start) or Ray tasks.

Work is a list of independent tasks (a scene to collect, an evaluation round), each with its own seed stream, and
``run_ordered`` yields their results in task order. So a store and every metric are the same for the pool and for
Ray, whatever the number of workers (tests/test_execution.py checks both).

Ray, the way Ray users expect it:
- the cluster is ``executor.address``, else ``$RAY_ADDRESS`` (``ray start --head`` prints it); with neither, the
  stage starts a local Ray of ``workers`` CPUs and stops it at the end;
- each task asks for one CPU; a task lost with its worker process or node is rerun by Ray up to
  ``executor.max_retries`` times (an exception raised by the task itself is not retried: it is a bug, and it
  stops the stage with Ray's traceback);
- a killed driver loses nothing already committed: stages resume from their own commit point (collection: the
  store's commit counter), as with the pool.

Each worker process sets itself up once (``init(*initargs)``: a simulator, the nets) before its first task and
keeps that state for the following tasks of the same stage.
"""

from __future__ import annotations

import importlib.util
import multiprocessing as mp
import os
import sys
import uuid
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

KINDS = ("pool", "ray")


@dataclass(frozen=True)
class ExecutorSettings:  # where collect and evaluation run tasks (epg/execution.py); results do not depend on it
    kind: str = "pool"  # pool: local processes; ray: Ray tasks (README: "Running the paper profile on a cluster")
    """"pool": local worker processes (fork); "ray": Ray tasks on a local Ray or a cluster."""
    address: str | None = None  # auto, or the head's host:6379; null: $RAY_ADDRESS, else a local Ray of `workers`
    # CPUs
    """Ray cluster to join, from one of its nodes: "auto" (the cluster that `ray start` runs on this machine) or
    the head's address "host:6379" (`ray start --head` prints it); None: $RAY_ADDRESS, else a local Ray of
    ``workers`` CPUs. Ray Client addresses ("ray://head:10001") are not supported."""
    max_retries: int = 3  # Ray: reruns of a task lost with its worker or node
    """Ray: how many times a task lost with its worker or node is rerun."""

    def validate(self) -> ExecutorSettings:
        if self.kind not in KINDS:
            raise ValueError(f"executor.kind must be one of {KINDS} (got {self.kind!r})")
        if self.max_retries < 0:
            raise ValueError(f"executor.max_retries must be >= 0 (got {self.max_retries})")
        if self.address and self.address.startswith("ray://"):
            raise ValueError(f"executor.address must be \"auto\" or the head's host:port, not {self.address!r} "
                             "(Ray Client addresses, ray://..., are not supported: run the stage on a node of the "
                             "cluster)")
        if self.kind == "ray" and importlib.util.find_spec("ray") is None:  # not imported: see start_ray
            raise ValueError("executor.kind=ray but Ray is not installed: `pip install 'ray[default]'` (the "
                             "project's install.sh installs it)")
        return self

    def ray_address(self) -> str | None:
        address = self.address or os.environ.get("RAY_ADDRESS") or None
        if address and address.startswith("ray://"):
            raise ValueError(f"$RAY_ADDRESS={address!r}: Ray Client addresses (ray://...) are not supported; set "
                             "\"auto\" or the head's host:port, and run the stage on a node of the cluster")
        return address


def resolved_workers(workers: int, settings: ExecutorSettings | None = None) -> int | None:
    """How many workers ``workers`` (0: all) means here: the cores of this machine, except on a Ray cluster
    (None: as many as it has CPUs, not known before it is joined)."""
    settings = settings or ExecutorSettings()
    if workers:
        return workers
    return None if settings.kind == "ray" and settings.ray_address() else (os.cpu_count() or 1)


def run_ordered(fn: Callable[[Any], Any], items: Iterable, workers: int, init: Callable[..., None],
                initargs: tuple = (), settings: ExecutorSettings | None = None,
                teardown: Callable[[], None] | None = None) -> Iterator:
    """Yield ``fn(item)`` for every item, in the order of ``items``, from ``workers`` workers.

    ``fn``, ``init`` and ``teardown`` are module-level functions (a worker imports them by name); ``init(*initargs)``
    runs once per worker before its first item. ``workers`` <= 1 with the pool runs in this process (then
    ``teardown`` runs at the end). ``workers`` = 0: every core (pool, local Ray) or every CPU of the Ray cluster.
    """
    settings = settings or ExecutorSettings()
    items = list(items)
    if settings.kind == "ray":
        yield from _ray_ordered(fn, items, workers, init, initargs, settings, teardown)
        return
    workers = workers or os.cpu_count() or 1
    if workers <= 1 or len(items) <= 1:
        init(*initargs)
        try:
            for item in items:
                yield fn(item)
        finally:
            if teardown is not None:
                teardown()
        return
    ctx = mp.get_context("fork")
    with ctx.Pool(min(workers, len(items)), initializer=init, initargs=initargs) as pool:
        yield from pool.imap(fn, items, chunksize=1)


# --------------------------------------------------------------------------------------------------------- Ray
_WORKER_SETUP: dict = {}  # in each Ray worker process: the key of the set-up it holds, and its teardown


def _ray_task(key: str, setup: tuple, fn: Callable, item):
    if _WORKER_SETUP.get("key") != key:
        if _WORKER_SETUP.get("teardown") is not None:  # an earlier stage's set-up in this process
            _WORKER_SETUP["teardown"]()
        init, initargs, teardown = setup
        init(*initargs)
        _WORKER_SETUP.update(key=key, teardown=teardown)
    return fn(item)


def start_ray(settings: ExecutorSettings, workers: int) -> bool:
    """Connect to the cluster (``settings.address`` or $RAY_ADDRESS), or start a local Ray of ``workers`` CPUs
    (0: every core). Returns whether this call started Ray (and so should stop it)."""
    address = settings.ray_address()
    if address:
        # Ray 2.60: with RAY_AUTH_MODE unset, `ray start` enables token authentication when a token exists
        # ($RAY_AUTH_TOKEN, or the file $RAY_AUTH_TOKEN_PATH or ~/.ray/auth_token, e.g. from `ray get-auth-token
        # --generate`); it creates none. A driver joining an explicit address sends the token only with
        # RAY_AUTH_MODE=token, read when Ray is imported. Where a token is at hand, use it.
        token = os.environ.get("RAY_AUTH_TOKEN") or os.path.exists(
            os.environ.get("RAY_AUTH_TOKEN_PATH", os.path.expanduser("~/.ray/auth_token")))
        if token and "RAY_AUTH_MODE" not in os.environ and "ray" not in sys.modules:
            os.environ["RAY_AUTH_MODE"] = "token"
    import ray

    if ray.is_initialized():
        return False
    # workers import the task functions by name: give them the driver's import path (on a cluster, the checkout
    # on the shared filesystem at the same path, or the project installed on every node); one thread per task,
    # as the pool's workers
    path = os.pathsep.join(dict.fromkeys(os.path.abspath(p or ".") for p in sys.path if os.path.isdir(p or ".")))
    env = {"env_vars": {"OMP_NUM_THREADS": "1", "PYTHONPATH": path}}
    if address:
        ray.init(address=address, runtime_env=env, log_to_driver=True)
    else:  # "local": a new Ray of our own, even where a `ray start` cluster runs on this machine
        ray.init(address="local", num_cpus=workers or os.cpu_count() or 1, runtime_env=env,
                 include_dashboard=False, log_to_driver=True)
    return True


def _ray_ordered(fn, items: list, workers: int, init, initargs: tuple, settings: ExecutorSettings,
                 teardown: Callable[[], None] | None) -> Iterator:
    """``workers`` tasks in flight (0: as many as the cluster has CPUs), results yielded in task order as soon as
    the next one is done (a reorder buffer holds those that finish early)."""
    if not items:
        return
    started = start_ray(settings, workers)  # before Ray is imported: see start_ray
    import ray

    pending: dict = {}
    try:
        width = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
        task = ray.remote(num_cpus=1, max_retries=settings.max_retries, retry_exceptions=False)(_ray_task)
        setup = ray.put((init, initargs, teardown))  # shipped once, not with every task
        key = uuid.uuid4().hex
        done: dict = {}  # finished ahead of their turn (at most ``width`` of them: memory stays bounded)
        submitted = 0
        for nxt in range(len(items)):
            while nxt not in done:
                while submitted < len(items) and len(pending) < width and len(pending) + len(done) < 2 * width:
                    pending[task.remote(key, setup, fn, items[submitted])] = submitted
                    submitted += 1
                ready, _ = ray.wait(list(pending), num_returns=1)
                done[pending.pop(ready[0])] = ready[0]
            yield ray.get(done.pop(nxt))  # raises the task's error, with Ray's traceback
    finally:
        for ref in pending:  # an early stop (or an error): the tasks still running are not needed
            ray.cancel(ref, force=False)
        if started:
            ray.shutdown()
