"""Where the tasks of an experiment run: in this process, a local process pool, or dask.distributed.

:func:`open_executor` gives a :class:`concurrent.futures.Executor` (or ``None``: run serially here) for
the experiment runner, and closes what it started when the ``with`` block ends:

- ``workers`` = 1: no executor (serial, in this process);
- ``workers`` = K > 1: a pool of K processes that die with this one (:func:`uavai.workers.worker_pool`);
- ``dask_local`` = N: a ``distributed.LocalCluster`` of N single-threaded worker processes listening on
  127.0.0.1 only (no dashboard), and a client of it;
- ``scheduler`` = ADDRESS: a client of a running Dask cluster. Its workers must run the same uavai
  (checked: a digest of the package's sources) and read the model file at the same path (checked).

Dask's executor is made with ``pure=False``: every submitted task runs, even two equal ones. When a
worker dies, the scheduler runs its tasks again on another worker, so nothing is lost.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator
from concurrent.futures import Executor
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from typing import Any

from uavai.errors import UavaiError
from uavai.params import MAX_WORKERS, check_int

#: How long a client waits to reach a scheduler before giving up.
CONNECT_TIMEOUT_S = 20

#: Dask settings of the ``--dask-local`` cluster (its scheduler and workers; docs/sweep.md). While a
#: task holds the GIL, each wake-up of a worker's event loop costs a GIL hand-over: with Dask's
#: defaults (an event-loop health check every 20 ms, a system monitor every 500 ms, a stack sample for
#: the profiler every 10 ms) the event loop took 11-13 % of a busy worker's CPU, with these 2 %. None
#: of them is seen without a dashboard; the health check still warns of a loop blocked for 3 s.
LOCAL_CLUSTER_CONFIG = {
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.profile.enabled": False,
}


@dataclass
class ExecutorInfo:
    """What :func:`open_executor` opened: the executor (None: serial), a description, the dask client."""

    executor: Executor | None
    description: str
    client: Any = None
    workers: int = 1

    def check_workers_read(self, path: str | os.PathLike | None) -> None:
        """On a Dask cluster, check that every worker can read ``path`` (the model file)."""
        if self.client is None or path is None:
            return
        answers = self.client.run(_readable, str(path))
        bad = sorted(w for w, ok in answers.items() if not ok)
        if bad:
            raise UavaiError(f"Dask worker {bad[0]} cannot read the model file {path}: give every worker "
                             "the same path (e.g. --cache on a shared file system)")


    def warm_up(self, contexts: list[Any], methods: list[str]) -> None:
        """On a Dask cluster, warm every worker up at once before the first task
        (:func:`uavai.experiments.runner.warm_worker`: models loaded, numba's kernels loaded): each
        worker's start-up cost is then paid in parallel, not by whichever tasks it happens to get
        first. Elsewhere nothing to do (a process pool's workers warm up on their first task)."""
        if self.client is None or not contexts:
            return
        from uavai.experiments.runner import warm_worker

        self.client.run(warm_worker, contexts, methods)


def _readable(path: str) -> bool:
    return os.access(path, os.R_OK)


def _digest() -> str:
    from uavai.experiments.reproduce import package_digest

    return package_digest()


def _dask():
    try:
        import distributed
    except ImportError:
        raise UavaiError("--scheduler and --dask-local need dask.distributed: "
                         "pip install 'uavai[distributed]'") from None
    return distributed


def _check_versions(client: Any, where: str) -> int:
    """Every worker runs this uavai (same source digest); the number of workers."""
    answers = client.run(_digest)
    if not answers:
        raise UavaiError(f"{where}: the cluster has no workers")
    mine = _digest()
    other = sorted(w for w, d in answers.items() if d != mine)
    if other:
        raise UavaiError(f"{where}: worker {other[0]} runs another version of uavai (source digest "
                         f"{answers[other[0]]}, here {mine}); install the same uavai on every worker")
    return len(answers)


def _close(obj: Any) -> None:
    """Close a Dask client or cluster; a failure while closing (a lost connection: the rows are
    already on disk) is not the user's error."""
    try:
        obj.close()
    except Exception:
        pass


@contextmanager
def _quiet_dask_logs() -> Iterator[None]:
    """Dask's own log lines (e.g. "Couldn't gather 1 keys, rescheduling" after a worker died: the
    scheduler runs those tasks again) stay off the user's terminal, and so do those of the event loop
    under it (tornado's and asyncio's, e.g. a "Stream is closed" error of a connection to a killed
    worker); a failure reaches the user as the sweep's one error line."""
    import distributed  # noqa: F401 - sets up its loggers (each with its own level)

    roots = ("distributed", "tornado", "asyncio")
    children = tuple(r + "." for r in roots)
    names = [*roots, *(n for n in logging.root.manager.loggerDict if n.startswith(children))]
    loggers = [logging.getLogger(n) for n in names]
    before = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for lg, level in zip(loggers, before, strict=True):
            lg.setLevel(level)


@contextmanager
def open_executor(*, workers: int | None = None, scheduler: str | None = None,
                  dask_local: int | None = None) -> Iterator[ExecutorInfo]:
    """The executor chosen by the options (at most one of ``scheduler`` and ``dask_local``)."""
    with ExitStack() as stack:
        yield stack.enter_context(_open(stack, workers, scheduler, dask_local))


@contextmanager
def _open(stack: ExitStack, workers: int | None, scheduler: str | None,
          dask_local: int | None) -> Iterator[ExecutorInfo]:
    if scheduler is not None and dask_local is not None:
        raise UavaiError("--scheduler and --dask-local: give one of them, not both")
    if scheduler is not None:
        if workers is not None:
            raise UavaiError("--workers: not used with --scheduler (the cluster has its own workers)")
        distributed = _dask()
        stack.enter_context(_quiet_dask_logs())
        if not scheduler.strip():
            raise UavaiError("--scheduler: expected an address such as tcp://127.0.0.1:8786, got ''")
        try:
            client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
        except (OSError, TimeoutError, ValueError, TypeError) as exc:
            raise UavaiError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
        try:
            n = _check_versions(client, f"--scheduler {scheduler}")
            yield ExecutorInfo(client.get_executor(pure=False), f"Dask cluster at {scheduler} ({n} workers)",
                               client, n)
        finally:
            _close(client)
        return
    if dask_local is not None:
        check_int("--dask-local:", dask_local, 1, hi=MAX_WORKERS, error=UavaiError)
        if workers is not None:
            raise UavaiError("--workers: not used with --dask-local (it is the number of Dask workers)")
        distributed = _dask()
        stack.enter_context(_quiet_dask_logs())
        import dask

        with dask.config.set(LOCAL_CLUSTER_CONFIG):
            cluster = distributed.LocalCluster(n_workers=dask_local, threads_per_worker=1, processes=True,
                                               host="127.0.0.1", scheduler_port=0, dashboard_address=None,
                                               silence_logs=logging.ERROR)
        try:
            client = distributed.Client(cluster, set_as_default=False)
            try:
                yield ExecutorInfo(client.get_executor(pure=False),
                                   f"local Dask cluster, {dask_local} worker processes", client, dask_local)
            finally:
                _close(client)
        finally:
            _close(cluster)
        return
    workers = workers or os.cpu_count() or 1
    check_int("--workers:", workers, 1, hi=MAX_WORKERS, error=UavaiError)
    if workers == 1:
        yield ExecutorInfo(None, "serial, in this process")
        return
    from uavai.workers import worker_pool

    with worker_pool(workers) as pool:          # its processes die with this one
        yield ExecutorInfo(pool, f"local process pool, {workers} workers", None, workers)
