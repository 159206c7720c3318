"""Worker processes that die with their parent (docs/limits.md).

Every process pool of the tool is made by :func:`worker_pool`. Its workers end when the process that
made them ends, however it ends (``kill -9`` included), so that nothing of a stopped command is left
running:

- on Linux each worker asks the kernel for SIGKILL when its parent dies (``prctl(PR_SET_PDEATHSIG)``);
- everywhere, each worker has a thread that polls the parent's pid and exits when it changed.

Workers ignore SIGINT: a Ctrl-C (sent by the terminal to the whole process group) is the parent's to
handle; it kills the pool.

The number of workers is bounded by :data:`uavai.params.MAX_WORKERS`; a fork refused by the system
(a process limit) is one :class:`~uavai.errors.UavaiError` line, and the workers already started are
killed, not waited for.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from typing import Any

from uavai.errors import UavaiError
from uavai.params import MAX_WORKERS, check_int

#: Seconds between two checks of the parent's pid by a worker.
POLL_S = 0.25
_PR_SET_PDEATHSIG = 1


def die_with_parent(parent_pid: int, kernel_signal: bool) -> None:
    """In a worker: end this process when the process ``parent_pid`` ends."""
    if kernel_signal and sys.platform.startswith("linux"):
        try:
            import ctypes
            import signal

            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):   # no libc prctl: the polling thread below still applies
            pass
    if os.getppid() != parent_pid:          # the parent died before the signal was armed
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(POLL_S)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="uavai-parent-watch", daemon=True).start()


def _initializer(parent_pid: int, kernel_signal: bool, initializer: Callable[..., Any] | None,
                 initargs: tuple) -> None:
    import signal

    # a Ctrl-C at the terminal reaches every process of the group: the parent stops the pool (and
    # prints one line), a worker does not print a KeyboardInterrupt traceback of its own
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent(parent_pid, kernel_signal)
    if initializer is not None:
        initializer(*initargs)


def _kill(pool: ProcessPoolExecutor) -> None:
    """Stop ``pool`` at once: cancel what is queued, kill its processes, reap them."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        try:
            p.kill()
        except (OSError, AttributeError, ValueError):
            pass
    for p in procs:
        try:
            p.join(timeout=5)
        except (OSError, AssertionError, ValueError):
            pass
    # the pool's manager thread closes its wake-up pipe as it ends; Python 3.11's exit hook writes to
    # that pipe unlocked and, racing the close, printed "OSError: [Errno 9] Bad file descriptor" after
    # a Ctrl-C: let the thread end (the pipe closed and marked so) before this process exits
    thread = getattr(pool, "_executor_manager_thread", None)
    if thread is not None and thread is not threading.current_thread():
        thread.join(timeout=5)


@contextmanager
def worker_pool(workers: int, initializer: Callable[..., Any] | None = None,
                initargs: tuple = ()) -> Iterator[ProcessPoolExecutor]:
    """A :class:`~concurrent.futures.ProcessPoolExecutor` of ``workers`` processes (1..MAX_WORKERS)
    whose processes die with this one; on an exception in the block they are killed."""
    check_int("workers:", workers, 1, hi=MAX_WORKERS)
    # PR_SET_PDEATHSIG fires when the creating *thread* ends: arm it only for pools of the main thread
    kernel_signal = threading.current_thread() is threading.main_thread()
    pool = ProcessPoolExecutor(max_workers=workers, initializer=_initializer,
                               initargs=(os.getpid(), kernel_signal, initializer, initargs))
    try:
        yield pool
    except BlockingIOError as exc:
        _kill(pool)
        raise UavaiError(f"cannot start {workers} worker processes ({exc.strerror or exc}); "
                         "use fewer --workers") from None
    except BaseException:
        _kill(pool)
        raise
    pool.shutdown(wait=True)


__all__ = ["POLL_S", "die_with_parent", "worker_pool"]
