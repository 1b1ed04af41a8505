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

import multiprocessing as mp
import os
import sys
import uuid
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

KINDS = ("pool", "ray")


@dataclass(frozen=True)
class ExecutorSettings:
    kind: str = "pool"
    """"pool": local worker processes (fork); "ray": Ray tasks on a local Ray or a cluster."""
    address: str | None = None
    """Ray cluster to join (e.g. "ray://head:10001" or "auto"); None: $RAY_ADDRESS, else a local Ray."""
    max_retries: int = 3
    """Ray: how many times a task lost with its worker or node is rerun."""

    def validate(self) -> ExecutorSettings:
        if self.kind not in KINDS:
            raise ValueError(f"executor.kind must be one of {KINDS} (got {self.kind!r})")
        if self.max_retries < 0:
            raise ValueError(f"executor.max_retries must be >= 0 (got {self.max_retries})")
        if self.kind == "ray":
            try:
                import ray  # noqa: F401
            except ImportError as e:
                raise ValueError("executor.kind=ray but Ray is not installed: `pip install ray` (the project's "
                                 "install.sh installs it)") from e
        return self

    def ray_address(self) -> str | None:
        return self.address or os.environ.get("RAY_ADDRESS") or None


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
        yield from _ray_ordered(fn, items, workers, init, initargs, settings)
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
_READY: dict = {}  # in each Ray worker process: the key of the set-up it holds


def _ray_task(key: str, setup: tuple, fn: Callable, item):
    if _READY.get("key") != key:
        init, initargs = setup
        init(*initargs)
        _READY["key"] = key
    return fn(item)


def start_ray(settings: ExecutorSettings, workers: int) -> bool:
    """Connect to the cluster (``settings.address`` or $RAY_ADDRESS), or start a local Ray of ``workers`` CPUs
    (0: every core). Returns whether this call started Ray (and so should stop it)."""
    address = settings.ray_address()
    if address:
        # `ray start` (Ray 2.60) enables token authentication and writes the token to ~/.ray/auth_token; a driver
        # sends it only with RAY_AUTH_MODE=token, read when Ray is imported. Where a token is at hand, use it.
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
    else:
        ray.init(num_cpus=workers or os.cpu_count() or 1, runtime_env=env, include_dashboard=False,
                 log_to_driver=True)
    return True


def _ray_ordered(fn, items: list, workers: int, init, initargs: tuple, settings: ExecutorSettings) -> Iterator:
    if not items:
        return
    started = start_ray(settings, workers)  # before Ray is imported: see start_ray
    import ray

    try:
        cpus = int(ray.cluster_resources().get("CPU", 1))
        width = max(1, min(workers or cpus, cpus))
        task = ray.remote(num_cpus=1, max_retries=settings.max_retries, retry_exceptions=False)(_ray_task)
        setup = ray.put((init, initargs))  # shipped once, not with every task
        key = uuid.uuid4().hex
        todo = iter(items)
        pending: deque = deque(task.remote(key, setup, fn, item) for _, item in zip(range(2 * width), todo,
                                                                                     strict=False))
        while pending:
            out = ray.get(pending.popleft())  # in task order; the others keep running meanwhile
            nxt = next(todo, _END)
            if nxt is not _END:
                pending.append(task.remote(key, setup, fn, nxt))
            yield out
    finally:
        if started:
            ray.shutdown()


_END = object()
