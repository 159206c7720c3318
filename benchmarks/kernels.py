"""Which numba kernels a command compiles, and the CPU each costs: one row per compiled signature.

Run: ``python benchmarks/kernels.py [--table FILE] -- uavai-arguments...``, e.g.
``NUMBA_CACHE_DIR=$(mktemp -d) python benchmarks/kernels.py -- reproduce --quick --out /tmp/q``.
Runs the ``uavai`` command in this process with a listener on numba's compile events (``numba.core.event``,
``numba:compile``: fired for a signature that is not in numba's cache), in this process and in every
worker forked from it. For each signature: the process, the kernel, its argument types, and the CPU
time spent inside its compilation, the compilations of the kernels it calls subtracted (its own
cost); at the end a table by kernel and the totals per process. Never part of the test suite.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path


def _install(log_path: str) -> None:
    from numba.core import event

    stack: list[list[float]] = []          # per open compile: [start CPU, callees' CPU]

    class Recorder(event.Listener):
        def on_start(self, ev: event.Event) -> None:
            stack.append([time.process_time(), 0.0])

        def on_end(self, ev: event.Event) -> None:
            start, inner = stack.pop()
            total = time.process_time() - start
            if stack:
                stack[-1][1] += total
            data = ev.data or {}
            disp = data.get("dispatcher")
            name = f"{disp.py_func.__module__}.{disp.py_func.__qualname__}" if disp is not None else "?"
            args = data.get("args")
            with open(log_path, "a", encoding="utf-8") as fh:
                fh.write(json.dumps({"pid": os.getpid(), "kernel": name, "args": str(args),
                                     "own_s": total - inner, "total_s": total, "depth": len(stack)}) + "\n")

    event.register("numba:compile", Recorder())


def table(log_path: Path, parent: int) -> str:
    rows = [json.loads(line) for line in log_path.read_text(encoding="utf-8").splitlines() if line]
    by_kernel: dict[str, list[float]] = defaultdict(lambda: [0, 0.0])
    per_pid: dict[int, list[float]] = defaultdict(lambda: [0, 0.0])
    for r in rows:
        by_kernel[r["kernel"]][0] += 1
        by_kernel[r["kernel"]][1] += r["own_s"]
        per_pid[r["pid"]][0] += 1
        per_pid[r["pid"]][1] += r["own_s"]
    lines = ["| kernel | signatures | own CPU (s) |", "|---|---:|---:|"]
    for k, (n, s) in sorted(by_kernel.items(), key=lambda kv: -kv[1][1]):
        lines.append(f"| `{k.removeprefix('uavai.')}` | {n} | {s:.2f} |")
    lines.append(f"| all | {len(rows)} ({len({(r['kernel'], r['args']) for r in rows})} distinct) | "
                 f"{sum(r['own_s'] for r in rows):.2f} |")
    lines.append("")
    for pid, (n, s) in sorted(per_pid.items()):
        lines.append(f"process {pid}{' (the command)' if pid == parent else ' (a worker)'}: {n} signatures, "
                     f"{s:.2f} s CPU compiling")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--table", type=Path, default=None, help="also write the per-signature rows (JSON lines)")
    ap.add_argument("argv", nargs=argparse.REMAINDER, help="-- then the uavai command's arguments")
    args = ap.parse_args()
    argv = args.argv[1:] if args.argv[:1] == ["--"] else args.argv
    log = args.table or Path(tempfile.mkstemp(prefix="uavai-kernels-", suffix=".jsonl")[1])
    log.write_text("", encoding="utf-8")
    _install(str(log))
    from uavai.cli import main as cli

    sys.argv = ["uavai", *argv]                # as the command run from a shell (it may interpret kernels)
    start = time.process_time()
    code = cli()
    cpu = time.process_time() - start
    own = os.times()
    print(table(log, os.getpid()), file=sys.stderr)
    print(f"the command: {cpu:.1f} s CPU in this process, {own.children_user + own.children_system:.1f} s "
          "in its children", file=sys.stderr)
    if args.table is None:
        log.unlink()
    return code


if __name__ == "__main__":
    raise SystemExit(main())
