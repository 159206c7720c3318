"""Where a uavai command's CPU goes among numba's kernels, by ``perf``: the CPU seconds of each kernel
module and kernel, and those of numba's reference counts (``NRT_incref`` / ``NRT_decref``, the atomic
increments and decrements that :func:`uavai.jit.borrow` removes; docs/optimizer.md, "Reference counts").

numba's compiled code is anonymous memory: ``perf`` shows it as bare addresses. Run through this script,
the command writes, as it exits, ``/tmp/perf-<pid>.map`` (the map ``perf report`` reads for code made at
run time) naming every function of every numba library loaded in the process, NRT_incref and NRT_decref
included; then ``perf report`` is read and summed per kernel module. Serial commands only (``--workers 1``:
forked workers exit without writing a map). Uses numba internals (``JITCodeLibrary`` and its execution
engine) that only this benchmark depends on. Never part of the test suite.

    python benchmarks/kernel_perf.py -- reproduce --quick --workers 1 --out /tmp/x   # a uavai command
    python benchmarks/kernel_perf.py --script hot_path.py -- its-arguments           # a Python script

Profile warm: run the command once before (numba's cache loaded, not compiled). The shares are of the
samples of the whole process (imports and loading included). A kernel's NRT samples overstate what
borrowing saves (the atomics' latency is partly hidden by the work around them): measure a change by
CPU time, paired (docs/lab/2026-12-25-kernels-4.md).
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
from collections import defaultdict


def write_perf_map() -> None:
    """Write ``/tmp/perf-<pid>.map``: start, size and name of every function of the numba libraries
    alive in this process (a function's size: up to the next one's start)."""
    import gc

    try:
        from numba.core.codegen import JITCodeLibrary
        from numba.core.runtime import rtsys
    except ImportError:
        return
    names: dict[int, str] = {}
    for lib in [o for o in gc.get_objects() if isinstance(o, JITCodeLibrary)]:
        engine = getattr(getattr(lib, "_codegen", None), "_engine", None)
        if engine is None:
            continue
        for attr in ("_final_module", "_shared_module"):
            module = getattr(lib, attr, None)
            for fn in getattr(module, "functions", ()):
                if fn.is_declaration or not engine.is_symbol_defined(fn.name):
                    continue
                address = engine.get_function_address(fn.name)
                if address:
                    names[address] = fn.name
    for name in ("NRT_incref", "NRT_decref"):
        try:
            address = rtsys.library.get_pointer_to_function(name)
        except Exception:                   # the runtime never initialised: no kernels ran
            continue
        if address:
            names[address] = name
    starts = sorted(names)
    with open(f"/tmp/perf-{os.getpid()}.map", "w", encoding="ascii", errors="replace") as fh:
        for i, start in enumerate(starts):
            size = min((starts[i + 1] if i + 1 < len(starts) else start + 4096) - start, 1 << 20)
            fh.write(f"{start:x} {size:x} {names[start]}\n")


def kernel_name(symbol: str) -> tuple[str, str] | None:
    """(module, function) of a numba symbol (``_ZN5uavai8learning13word_distance...``: Itanium nested
    names, numba's ABI tags after them), None for another symbol."""
    m = re.match(r"_ZN(?:7cpython)?(\d.*)", symbol)
    if not m:
        return None
    rest, parts = m.group(1), []
    while rest and rest[0].isdigit():
        digits = re.match(r"\d+", rest).group(0)
        n = int(digits)
        parts.append(rest[len(digits):len(digits) + n])
        rest = rest[len(digits) + n:]
    if len(parts) < 2:
        return None
    return ".".join(parts[:-1]), parts[-1]


def summarise(data: str, top: int) -> str:
    """The table of ``perf report`` of ``data``: CPU seconds per kernel module and NRT, the top kernels."""
    cmd = ["perf", "report", "-i", data, "--no-children", "--sort", "dso,sym", "-g", "none",
           "--percent-limit", "0", "--stdio"]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    event = re.search(r"Event count \(approx.\): (\d+)", out)
    total_s = int(event.group(1)) / 1e9 if event else float("nan")     # cpu-clock counts nanoseconds
    modules: dict[str, float] = defaultdict(float)
    kernels: dict[str, float] = defaultdict(float)
    nrt = jit = 0.0
    for line in out.splitlines():
        m = re.match(r"\s+([\d.]+)%\s+(.*?)\s+\[[.k]\]\s+(\S+)", line)
        if not m or "[JIT]" not in m.group(2):
            continue
        pct, symbol = float(m.group(1)), m.group(3)
        jit += pct
        if symbol in ("NRT_incref", "NRT_decref"):
            nrt += pct
            continue
        name = kernel_name(symbol)
        module, fn = name if name else ("(unnamed)", symbol)
        modules[module] += pct
        kernels[f"{module}.{fn}"] += pct
    rows = [f"process: {total_s:.2f} s CPU sampled; numba's code {jit * total_s / 100:.2f} s ({jit:.1f} %), "
            f"of which NRT_incref + NRT_decref {nrt * total_s / 100:.2f} s ({nrt:.1f} % of the process, "
            f"{100 * nrt / jit if jit else 0:.1f} % of numba's code)", "",
            "| kernels of module | CPU s | % of process |", "|---|---:|---:|"]
    rows += [f"| {k} | {v * total_s / 100:.3f} | {v:.2f} |"
             for k, v in sorted(modules.items(), key=lambda kv: -kv[1]) if v > 0]
    rows.append(f"| NRT_incref + NRT_decref | {nrt * total_s / 100:.3f} | {nrt:.2f} |")
    rows += ["", f"| top {top} kernels | CPU s | % of process |", "|---|---:|---:|"]
    rows += [f"| {k} | {v * total_s / 100:.3f} | {v:.2f} |"
             for k, v in sorted(kernels.items(), key=lambda kv: -kv[1])[:top]]
    return "\n".join(rows)


def _inner(script: str | None, args: list[str], pid_file: str | None) -> int:
    atexit.register(write_perf_map)
    if pid_file:
        with open(pid_file, "w", encoding="ascii") as fh:
            fh.write(str(os.getpid()))
    if script:
        import runpy

        sys.argv = [script, *args]
        runpy.run_path(script, run_name="__main__")
        return 0
    from uavai.cli import main

    return int(main(args) or 0)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--script", help="a Python script to profile instead of a uavai command")
    ap.add_argument("--freq", type=int, default=2000, help="samples per second (perf record -F)")
    ap.add_argument("--data", help="perf's data file (kept); default: a temporary one")
    ap.add_argument("--top", type=int, default=15, help="kernels listed")
    ap.add_argument("--inner", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--pid-file", help=argparse.SUPPRESS)
    ap.add_argument("args", nargs=argparse.REMAINDER,
                    help="after --: the uavai command's or the script's arguments")
    opts = ap.parse_args()
    args = opts.args[1:] if opts.args[:1] == ["--"] else opts.args
    if opts.inner:
        return _inner(opts.script, args, opts.pid_file)
    if shutil.which("perf") is None:
        print("error: perf not found (linux-perf / linux-tools)", file=sys.stderr)
        return 2
    if opts.script and not os.path.isfile(opts.script):
        print(f"error: no such script: {opts.script}", file=sys.stderr)
        return 2
    if not opts.script and not args:
        print("error: nothing to profile: give a uavai command after --, or --script", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        data = opts.data or os.path.join(tmp, "perf.data")
        pid_file = os.path.join(tmp, "pid")
        cmd = ["perf", "record", "-q", "-F", str(opts.freq), "-o", data, sys.executable,
               os.path.abspath(__file__), "--inner", "--pid-file", pid_file,
               *(["--script", opts.script] if opts.script else []), "--", *args]
        load = "/".join(f"{x:.1f}" for x in os.getloadavg())
        rc = subprocess.run(cmd).returncode
        print(f"\nperf of {' '.join(args) if not opts.script else opts.script} (load {load} -> "
              + "/".join(f"{x:.1f}" for x in os.getloadavg()) + f", exit {rc}):\n")
        print(summarise(data, opts.top))
        if os.path.exists(pid_file) and not opts.data:           # the map goes with perf's data
            with open(pid_file, encoding="ascii") as fh:
                with contextlib.suppress(OSError):
                    os.remove(f"/tmp/perf-{fh.read().strip()}.map")
    return rc


if __name__ == "__main__":
    sys.exit(main())
