"""Time `uavai reproduce` end to end (targets in docs/reproduce.md: --quick <= 60 s, full <= 10 min on
2 cores; the full run <= 30 s CPU in total).

Runs into a temporary folder with a fresh model cache (``--model-cache DIR``: that cache, so the model
is trained once and then loaded; and, with --cold, a fresh numba cache, as on a fresh clone), then
prints the wall time, the CPU time of the command and of every process it started (user + system,
``resource.getrusage``), the load average, and the report's wall time per stage.
``--stages`` runs it once more in this process, serially, and prints the CPU time of each stage.

    python benchmarks/reproduce.py                 # --quick
    python benchmarks/reproduce.py --full          # the paper's configuration
    python benchmarks/reproduce.py --full --stages # and the CPU seconds per stage (serial run)
    python benchmarks/reproduce.py --cold          # also recompile every numba function
    python benchmarks/reproduce.py --full --model-cache /tmp/m   # the model trained once, then cached
"""

from __future__ import annotations

import argparse
import datetime
import functools
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _cpu_children() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _load() -> str:
    return "/".join(f"{x:.1f}" for x in os.getloadavg())


def stage_cpu(full: bool, tmp: Path, model_cache: Path | None = None) -> list[tuple[str, float]]:
    """CPU seconds of each stage of a serial run in this process (``--workers 1``)."""
    import uavai.experiments.ablation as ablation
    import uavai.experiments.deadline as deadline
    import uavai.experiments.fleet as fleet
    import uavai.experiments.report as report
    import uavai.experiments.reproduce as rep
    from uavai.experiments.reproduce import ReproduceConfig

    spent: dict[str, float] = {}

    def timed(module, name: str, label: str) -> None:
        fn = getattr(module, name)

        @functools.wraps(fn)
        def wrapper(*args, **kwargs):
            start = time.process_time()
            try:
                return fn(*args, **kwargs)
            finally:
                spent[label] = spent.get(label, 0.0) + time.process_time() - start

        setattr(module, name, wrapper)

    for module, name, label in [
            *([(rep, "load_kernels", "kernels loaded up front")] if hasattr(rep, "load_kernels") else []),
            (rep, "ensure_model", "model (training)"),
            (rep, "run_experiment", "static experiment"), (rep, "write_figures", "static figures"),
            (rep, "dynamic_section", "dynamic experiment"),
            (ablation, "similarity_section", "similarity section"),
            (ablation, "ablation_section", "world-model ablation"),
            (deadline, "deadline_section", "deadline experiment"),
            (fleet, "fleet_section", "fleet experiment"),
            (report, "build_report", "report")]:
        timed(module, name, label)
    config = ReproduceConfig.full() if full else ReproduceConfig.quick()
    start = time.process_time()
    rep.reproduce(tmp / "serial", config, workers=1, cache_dir=model_cache or tmp / "serial-cache",
                  progress=False, log=lambda s: None)
    total = time.process_time() - start
    rows = list(spent.items())
    rows.append(("rest (imports, results files, run.json, ...)", total - sum(spent.values())))
    rows.append(("total", total))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="the paper's configuration instead of --quick")
    ap.add_argument("--cold", action="store_true", help="empty numba cache (a fresh clone)")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--stages", action="store_true", help="also the CPU time per stage (a serial run)")
    ap.add_argument("--stages-only", action="store_true", help="only the serial run with its stages")
    ap.add_argument("--model-cache", type=Path, default=None,
                    help="model cache to use (and keep) instead of a fresh one: a cached model is loaded")
    args = ap.parse_args()
    stamp = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    if args.stages_only:
        with tempfile.TemporaryDirectory() as tmp:
            load_before = _load()
            rows = stage_cpu(args.full, Path(tmp), args.model_cache)
        print(f"<!-- {stamp} -->\nserial run in this process, CPU s per stage (load {load_before} -> "
              f"{_load()}):\n\n| stage | CPU s |\n|---|---:|")
        for label, sec in rows:
            print(f"| {label} | {sec:.1f} |")
        return
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ)
        if args.cold:
            env["NUMBA_CACHE_DIR"] = str(Path(tmp) / "numba")
        cache = args.model_cache or Path(tmp) / "cache"
        cmd = [sys.executable, "-m", "uavai.cli", "reproduce", "--out", str(Path(tmp) / "out"),
               "--cache", str(cache), "--no-progress"]
        if not args.full:
            cmd.append("--quick")
        if args.workers:
            cmd += ["--workers", str(args.workers)]
        load_before = _load()
        cpu0 = _cpu_children()
        start = time.perf_counter()
        subprocess.run(cmd, check=True, env=env)
        wall = time.perf_counter() - start
        cpu = _cpu_children() - cpu0
        head = (Path(tmp) / "out" / "report.md").read_text(encoding="utf-8").splitlines()[2]
        stages = re.search(r"in \d+ s \((.*?)\) with (\d+) worker", head)
        what = (("(full)" if args.full else "--quick") + (" (cold numba cache)" if args.cold else "")
                + (f" (model cache {cache})" if args.model_cache else " (fresh model cache)"))
        print(f"<!-- {stamp}, {os.cpu_count()} cores (shared) -->")
        print(f"uavai reproduce {what}: {wall:.1f} s wall, {cpu:.1f} s CPU (the command and its workers), "
              f"load {load_before} -> {_load()}")
        if stages:
            print(f"  stages (wall): {stages.group(1)}; {stages.group(2)} worker(s)")
        if args.stages:
            if args.cold:
                os.environ["NUMBA_CACHE_DIR"] = env["NUMBA_CACHE_DIR"]   # warm from the run above
            load_before = _load()
            rows = stage_cpu(args.full, Path(tmp), args.model_cache)
            print(f"\nserial run in this process, CPU s per stage (load {load_before} -> {_load()}):\n")
            print("| stage | CPU s |\n|---|---:|")
            for label, sec in rows:
                print(f"| {label} | {sec:.1f} |")


if __name__ == "__main__":
    main()
