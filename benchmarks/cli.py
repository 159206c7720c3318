"""Fixed costs of a CLI call: `uavai solve` of 20 hotspots warm (<= 0.3 s wall) and on a fresh install,
i.e. with an empty numba cache (<= 3 s wall); also other sizes and commands, and the compiled kernels
forced (``UAVAI_KERNELS=compile``) where the command would interpret them, for comparison.

    python benchmarks/cli.py [--repeat 5] [--hotspots 20]

Every command runs as its own process (``python -m uavai ...``). "cold" points NUMBA_CACHE_DIR at an
empty folder of its own (every kernel the command uses is compiled); the warm runs that follow reuse
that folder. The package's bytecode is compiled first (``compileall``), as ``pip install`` does: an
editable install writes it on the first run, unless ``PYTHONDONTWRITEBYTECODE`` is set, and then every
process compiles the sources again (70 ms of a `solve`). The bare interpreter's start-up (``python -c
pass``, with whatever ``.pth`` files its site-packages run) is printed for comparison.
Wall time and CPU time (user + system of the child, from ``resource.getrusage``) are printed with the
load average before and after, because the machine is shared. The last lines split a warm `solve` into
its imports and kernel loading (``-X importtime`` and numba's own target initialisation).
"""

from __future__ import annotations

import argparse
import datetime
import importlib.util
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def run(cmd: list[str], env: dict[str, str]) -> tuple[float, float]:
    """(wall s, CPU s) of one child process running ``cmd``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def load() -> str:
    return "/".join(f"{x:.1f}" for x in os.getloadavg())


def import_split(env: dict[str, str], scenario: str) -> str:
    """Cumulative import times (ms) of the big packages in one warm `uavai solve`."""
    proc = subprocess.run([sys.executable, "-X", "importtime", "-m", "uavai", "solve", scenario, "--quiet"],
                          env=env, capture_output=True, text=True, check=True)
    cum: dict[str, int] = {}
    for line in proc.stderr.splitlines():
        if not line.startswith("import time:") or "|" not in line or "self [us]" in line:
            continue
        parts = line.split("|")
        cum[parts[2].strip()] = int(parts[1])
    names = ["site", "click", "numpy", "jsonschema", "fastjsonschema", "numba", "scipy.spatial",
             "uavai.routing.solvers.registry", "uavai.network.scenario_io"]
    return ", ".join(f"{n} {cum[n] / 1e3:.0f} ms" for n in names if n in cum)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="warm runs per command (median)")
    ap.add_argument("--hotspots", type=int, default=20)
    args = ap.parse_args()
    stamp = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "NUMBA_CACHE_DIR": str(Path(tmp) / "numba")}
        uavai = [sys.executable, "-m", "uavai"]
        s20 = str(Path(tmp) / "s.json")
        files = {n: str(Path(tmp) / f"s{n}.json") for n in (10, 50, 100)}
        files[args.hotspots] = s20
        for n, path in files.items():
            subprocess.run([*uavai, "scenario", "--hotspots", str(n), "--seed", "1", "--out", path],
                           check=True, env=env, stdout=subprocess.DEVNULL)
        compiled = {"UAVAI_KERNELS": "compile"}
        n20 = f"solve, {args.hotspots} hotspots (ils)"
        commands = [
            (n20, [*uavai, "solve", s20, "--quiet"], {}),
            (f"{n20}, UAVAI_KERNELS=compile", [*uavai, "solve", s20, "--quiet"], compiled),
            (f"{n20}, --budget 3000", [*uavai, "solve", s20, "--quiet", "--budget", "3000"], {}),
            ("solve, 50 hotspots (ils)", [*uavai, "solve", files[50], "--quiet"], {}),
            ("solve, 100 hotspots (ils)", [*uavai, "solve", files[100], "--quiet"], {}),
            ("solve, 10 hotspots (exact)", [*uavai, "solve", files[10], "--quiet"], {}),
            ("solve, 10 hotspots (exact), UAVAI_KERNELS=compile", [*uavai, "solve", files[10], "--quiet"],
             compiled),
            ("scenario, 20 hotspots", [*uavai, "scenario", "--hotspots", "20", "--out",
                                       str(Path(tmp) / "t.json")], {}),
            ("--help", [*uavai, "--help"], {}),
        ]
        # the package's bytecode, as a pip install compiles it: without it every process compiles the
        # sources (70 ms; an environment with PYTHONDONTWRITEBYTECODE never writes it)
        package = Path(importlib.util.find_spec("uavai").origin).parent
        subprocess.run([sys.executable, "-m", "compileall", "-q", str(package)], check=True, env=env)
        bare = statistics.median(run([sys.executable, "-c", "pass"], env)[0] for _ in range(5))
        print(f"<!-- {stamp}, {platform.node()} ({os.cpu_count()} cores, shared), Python "
              f"{platform.python_version()}; the bare interpreter (python -c pass, its site-packages' .pth"
              f" files included) starts in {bare:.3f} s wall; bytecode of {package} compiled first -->")
        print("| command | cold numba cache: wall / CPU s | warm: wall / CPU s (median) "
              "| load before -> after |")
        print("|---|---:|---:|---|")
        for k, (name, cmd, extra) in enumerate(commands):
            before = load()
            own = {**env, **extra, "NUMBA_CACHE_DIR": str(Path(tmp) / f"numba-{k}")}   # empty: fresh install
            cold = run(cmd, own)                 # the first run in the empty cache compiles
            warm = [run(cmd, own) for _ in range(args.repeat)]
            wall = statistics.median(w for w, _ in warm)
            cpu = statistics.median(c for _, c in warm)
            print(f"| `{name}` | {cold[0]:.2f} / {cold[1]:.2f} | {wall:.2f} / {cpu:.2f} | "
                  f"{before} -> {load()} |", flush=True)
        print(f"\nwarm `solve` imports (cumulative, one run): {import_split(env, s20)}")
        code = ("import time; import numba; from numba.core.registry import cpu_target as t; "
                "c = time.process_time(); t.target_context.refresh(); print(time.process_time() - c)")
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                             check=True)
        print(f"numba's target initialisation before the first cached kernel loads: "
              f"{1e3 * float(out.stdout):.0f} ms CPU (load {load()})")


if __name__ == "__main__":
    main()
