"""Worker processes die with their parent: after ``kill -9`` of a uavai command no worker is left
within a few seconds (docs/limits.md)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from uavai.errors import UavaiError
from uavai.workers import worker_pool

SRC = str(Path(__file__).parents[1] / "src")
pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc (Linux)")


def children(pid: int) -> set[int]:
    """Live (not zombie) processes whose parent is ``pid``."""
    out = set()
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            text = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        fields = text[text.rindex(")") + 2:].split()
        if int(fields[1]) == pid and fields[0] != "Z":
            out.add(int(entry))
    return out


def alive(pids: set[int]) -> set[int]:
    left = set()
    for pid in pids:
        try:
            text = Path(f"/proc/{pid}/stat").read_text()
        except OSError:
            continue
        if text[text.rindex(")") + 2:].split()[0] != "Z":
            left.add(pid)
    return left


def kill_and_wait(proc: subprocess.Popen, workers: set[int], limit_s: float = 5.0) -> set[int]:
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + limit_s
    while alive(workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    return alive(workers)


def wait_for_children(proc: subprocess.Popen, k: int, limit_s: float = 60.0) -> set[int]:
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        kids = children(proc.pid)
        if len(kids) >= k:
            return kids
        if proc.poll() is not None:
            pytest.fail(f"the command ended (exit {proc.returncode}) before starting {k} workers")
        time.sleep(0.05)
    pytest.fail(f"no {k} workers after {limit_s} s")


def test_pool_workers_die_with_a_killed_parent(tmp_path):
    script = textwrap.dedent("""
        import time
        from uavai.workers import worker_pool
        with worker_pool(2) as pool:
            futures = [pool.submit(time.sleep, 60) for _ in range(4)]
            time.sleep(60)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], env={**os.environ, "PYTHONPATH": SRC})
    try:
        workers = wait_for_children(proc, 2)
        assert kill_and_wait(proc, workers) == set()
    finally:
        proc.kill()


def test_train_workers_die_with_a_killed_uavai_train(tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "uavai", "train", "--examples", "20000", "--workers", "2",
                             "--no-progress", "--no-ql", "--out", str(tmp_path / "m.npz")],
                            env={**os.environ, "PYTHONPATH": SRC}, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        workers = wait_for_children(proc, 2)
        time.sleep(0.5)
        workers |= children(proc.pid)
        assert kill_and_wait(proc, workers) == set()
    finally:
        proc.kill()
    assert not (tmp_path / "m.npz").exists()


def test_worker_count_is_bounded():
    with pytest.raises(UavaiError, match=r"workers: expected an integer in \[1, 64\]"), worker_pool(1000):
        pass


def test_a_failing_fork_is_one_error_and_no_hang(monkeypatch):
    import concurrent.futures.process as cfp

    def refuse(self):
        raise BlockingIOError(11, "Resource temporarily unavailable")

    monkeypatch.setattr(cfp.ProcessPoolExecutor, "_adjust_process_count", refuse)
    monkeypatch.setattr(cfp.ProcessPoolExecutor, "_launch_processes", refuse, raising=False)
    start = time.monotonic()
    with pytest.raises(UavaiError, match="cannot start 2 worker processes"), worker_pool(2) as pool:
        pool.submit(time.sleep, 0).result()
    assert time.monotonic() - start < 10
