"""Time to build scenarios with their rates and service times, and to save and load scenario files.

Run: ``python benchmarks/scenario.py [--repeats 200]``. Prints medians (ms); the targets: building
a 100-hotspot x 25-user scenario with its rates and service times < 5 ms, and the whole command
``uavai scenario --hotspots 10000`` (a fresh process: imports, map, users, rates, file) <= 2 s.
Never part of the test suite.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from uavai.network.scenario import draw_scenario, make_maps, random_scenario
from uavai.network.scenario_io import load_scenario, save_scenario
from uavai.params import ScenarioParams


def _median_ms(fn, repeats: int) -> float:
    fn()  # warm up (imports, caches)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times) * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=200)
    args = parser.parse_args()
    params = ScenarioParams()
    _, test = make_maps(params)
    seeds = iter(range(10**9))

    def build_from_map() -> None:
        s = draw_scenario(test, np.arange(100), np.random.default_rng(next(seeds)), params)
        s.sum_rate_mbps, s.service_s  # noqa: B018 - computing the cached rates is the point

    def build_random() -> None:
        s = random_scenario(100, next(seeds))
        s.sum_rate_mbps, s.service_s  # noqa: B018

    rows = [
        ("draw 100 hotspots x ~25 users + rates + service (map given)",
         _median_ms(build_from_map, args.repeats)),
        ("random_scenario(100) incl. building the maps + rates + service",
         _median_ms(build_random, args.repeats)),
    ]
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "s.json"
        scenario = random_scenario(100, 1)
        rows.append(("save_scenario, 100 hotspots, explicit users",
                     _median_ms(lambda: save_scenario(path, scenario), max(10, args.repeats // 10))))
        rows.append(("load_scenario, 100 hotspots, explicit users + rates",
                     _median_ms(lambda: load_scenario(path).sum_rate_mbps, max(10, args.repeats // 10))))
        size_kb = path.stat().st_size / 1024
        big = random_scenario(10_000, 1)
        rows.append(("random_scenario(10000) + rates (in process)",
                     _median_ms(lambda: random_scenario(10_000, 1).sum_rate_mbps, 5)))
        rows.append(("save_scenario, 10000 hotspots (~250,000 users)",
                     _median_ms(lambda: save_scenario(path, big), 3)))
        rows.append(("load_scenario, 10000 hotspots (~250,000 users) + rates",
                     _median_ms(lambda: load_scenario(path).sum_rate_mbps, 3)))
        cli, cli_cpu = _cli_seconds(Path(tmp) / "big.json", 5)
        big_mb = (Path(tmp) / "big.json").stat().st_size / 1e6
    print(f"# {time.strftime('%Y-%m-%d')}, Python {platform.python_version()}, numpy {np.__version__},"
          f" {platform.machine()}; {args.repeats} repeats, median")
    for label, ms in rows:
        print(f"{label:<68} {ms:8.3f} ms")
    print(f"{'file size, 100 hotspots':<68} {size_kb:8.1f} KiB")
    print(f"{'uavai scenario --hotspots 10000 (fresh process), median of 5, wall':<68} {cli:8.3f} s")
    print(f"{'uavai scenario --hotspots 10000 (fresh process), median of 5, CPU':<68} {cli_cpu:8.3f} s")
    print(f"{'file size, 10000 hotspots':<68} {big_mb:8.1f} MB")
    target = rows[0][1]
    print(f"target < 5 ms for the 100 x 25 build: {'met' if target < 5 else 'MISSED'} ({target:.3f} ms)")
    verdict = "met" if cli <= 2 else "MISSED"
    print(f"target <= 2 s for uavai scenario --hotspots 10000: {verdict} ({cli:.2f} s)")
    print(f"load average: {os.getloadavg()[0]:.2f} (2 cores)")


def _cli_seconds(out: Path, repeats: int) -> tuple[float, float]:
    """Median wall and CPU time (s) of ``uavai scenario --hotspots 10000`` in a fresh interpreter."""
    import resource

    cmd = [sys.executable, "-m", "uavai", "scenario", "--hotspots", "10000", "--out", str(out)]
    walls, cpus = [], []
    for _ in range(repeats):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        walls.append(time.perf_counter() - start)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return statistics.median(walls), statistics.median(cpus)


if __name__ == "__main__":
    main()
