"""Fleet optimizers side by side: makespan and time of ours against OR-Tools and PyVRP (docs/fleet.md).

    python benchmarks/fleet.py                       # N = 20, 50, 100; K = 2, 3, 4; 5 instances each
    python benchmarks/fleet.py --sizes 100 --uavs 4 --instances 10
    python benchmarks/fleet.py --small               # exact against default on every N <= 10, K <= 3 case

Instances: test-map scenarios (``random_scenario(N, seed)``, users drawn, rates and service times from
the channel model), every UAV at the depot. Gap = makespan / best makespan of all solvers on the
instance - 1. References: OR-Tools and PyVRP with ``--ref-time`` seconds each (default 10).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time

import numpy as np

from uavai.network.fleet import Fleet
from uavai.network.scenario import random_scenario
from uavai.routing import FleetProblem, fleet_solvers, solve_fleet


def _instances(n: int, count: int) -> list[int]:
    return [int(s) for s in np.random.SeedSequence(2024 + n).generate_state(count)]


def run(sizes: list[int], uavs: list[int], count: int, ref_time: float, solvers: list[str]) -> None:
    avail = fleet_solvers()
    solvers = [s for s in solvers if avail[s].available()]
    # compile and load the numba kernels once, outside the timings
    warm = random_scenario(12, 0)
    solve_fleet(FleetProblem.from_scenario(warm, Fleet.shared(warm.depot, 2)), "ils")
    print(f"# {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load {os.getloadavg()[0]:.2f}, "
          f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    print("| N | K | solver | makespan gap median (%) | max (%) | wall time median (s) | CPU (s) "
          "| distance (m) |")
    print("|---:|---:|---|---:|---:|---:|---:|---:|")
    for n in sizes:
        for k in uavs:
            rows: dict[str, list[tuple[float, float, float, float]]] = {s: [] for s in solvers}
            for seed in _instances(n, count):
                scn = random_scenario(n, seed % (2 ** 31))
                fp = FleetProblem.from_scenario(scn, Fleet.shared(scn.depot, k))
                for s in solvers:
                    opts = {"time_limit_s": ref_time} if s in ("ortools", "pyvrp") else {}
                    if s == "exact" and (n > 10 or k > 3):
                        continue
                    cpu = time.process_time()
                    sol = solve_fleet(fp, s, seed=0, **opts)
                    cpu = time.process_time() - cpu
                    rows[s].append((sol.metrics.makespan_s, sol.time_s, sol.metrics.distance_m, cpu))
            best = np.min([[r[0] for r in rows[s]] for s in solvers if rows[s]], axis=0)
            for s in solvers:
                if not rows[s]:
                    continue
                gaps = [100.0 * (r[0] / b - 1.0) for r, b in zip(rows[s], best, strict=True)]
                print(f"| {n} | {k} | {s} | {statistics.median(gaps):.2f} | {max(gaps):.2f} | "
                      f"{statistics.median(r[1] for r in rows[s]):.3f} | "
                      f"{statistics.median(r[3] for r in rows[s]):.3f} | "
                      f"{statistics.median(r[2] for r in rows[s]):.0f} |", flush=True)


def run_small(count: int) -> None:
    """Every N <= 10, K <= 3 case: ``default`` (and ``ils``) against ``exact``."""
    worst = {"default": 0.0, "ils": 0.0}
    cases = 0
    for n in range(1, 11):
        for k in (2, 3):
            for seed in _instances(n, count):
                scn = random_scenario(n, seed % (2 ** 31))
                fp = FleetProblem.from_scenario(scn, Fleet.shared(scn.depot, k))
                ex = solve_fleet(fp, "exact").metrics.makespan_s
                for s in worst:
                    ms = solve_fleet(fp, s).metrics.makespan_s
                    worst[s] = max(worst[s], 100.0 * (ms / ex - 1.0))
                cases += 1
    print(f"{cases} cases (N = 1..10, K = 2, 3): max gap to exact: default {worst['default']:.3f} %, "
          f"ils {worst['ils']:.3f} %")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="20,50,100")
    ap.add_argument("--uavs", default="2,3,4")
    ap.add_argument("--instances", type=int, default=5)
    ap.add_argument("--ref-time", type=float, default=10.0)
    ap.add_argument("--solvers", default="default,ortools,pyvrp")
    ap.add_argument("--small", action="store_true")
    a = ap.parse_args(argv)
    if a.small:
        run_small(a.instances)
        return 0
    run([int(x) for x in a.sizes.split(",")], [int(x) for x in a.uavs.split(",")], a.instances,
        a.ref_time, a.solvers.split(","))
    return 0


if __name__ == "__main__":
    sys.exit(main())
