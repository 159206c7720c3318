"""Benchmark of the TSPWP solvers: median gap and median time on random uniform instances and TSPLIB.

Run: ``python benchmarks/optimizer.py`` (full run, about 15 min on 2 shared cores) or ``--quick``.
Options: ``--sizes 10,100 --seeds 5 --solvers ils,elkai --csv FILE``. Never part of the test suite.

Random instances: the depot at the centre of the 2000 m x 2000 m area, N hotspots uniform in it,
prizes R_j uniform in [10, 90] Mbit/s (with eq. 2's weights every hotspot is worth visiting, so this
is a TSP in practice, but the prize-collecting step runs). Seeds per size: ``--seeds`` (default 20) up
to N = 200, 5 at N = 500 and 3 at N = 1000 to keep the run short (``--seeds-large`` changes both).

Gap of a solver on an instance = its prize-collecting cost / the best cost found by any solver - 1,
with cost = alpha * km flown + beta * (prizes of skipped hotspots) = eq. 2 + beta * sum of all prizes
(>= 0, equal to alpha * km when every hotspot is visited). For N <= 12 the best is the exact optimum.
Time = ``Solution.time_s`` (solver call only); numba code is compiled before timing.

TSPLIB (``--tsplib DIR``, default ../shared/data/tsplib, skipped when absent): node 1 is the depot,
the other nodes hotspots, all coordinates shifted and scaled by one factor into the area; the returned
order is evaluated with TSPLIB's rounding (nint of the Euclidean distance) on the original coordinates
and compared with the known optimum.
"""

from __future__ import annotations

import argparse
import csv
import datetime as dt
import io
import os
import platform
import statistics
from pathlib import Path

import numpy as np

from uavai.fileio import write_with
from uavai.routing import Problem, available_solvers, solve

SIZES = (10, 20, 50, 100, 200, 500, 1000)
#: ``shared/`` lies beside the clone (``../shared`` from the repository root).
TSPLIB_DEFAULT = Path(__file__).resolve().parents[2] / "shared" / "data" / "tsplib"


ILS_OPTIONS: dict = {}       # --ils-kicks-per-n / --ils-accept / --ils-candidates; empty = the defaults


def solver_options(name: str, n: int) -> dict:
    """Budgets of the time- or iteration-limited solvers at size n (documented in docs/optimizer.md)."""
    if name == "ils":
        opts = dict(ILS_OPTIONS)
        if "kicks_per_n" in opts:
            opts["kicks"] = opts.pop("kicks_per_n") * n
        return opts
    if name == "ortools":
        return {"time_limit_s": 1.0 if n <= 100 else 2.0}
    if name == "fast-tsp":
        return {"time_limit_s": 1.0 if n <= 200 else 2.0}
    if name == "pyvrp":
        return {"iterations": 2000 if n <= 200 else 1000}
    return {}


def random_problem(n: int, seed: int) -> Problem:
    rng = np.random.default_rng(np.random.SeedSequence([n, seed]))
    return Problem([1000.0, 1000.0], rng.uniform(0, 2000, (n, 2)), rng.uniform(10, 90, n), np.full(n, 60.0))


def pc_cost(problem: Problem, route: np.ndarray) -> float:
    """alpha * km + beta * skipped prizes (eq. 2 shifted by a constant, never negative)."""
    w = problem.weights
    return w.alpha * problem.length_m(route) / 1000.0 + w.beta * (problem.prize_mbps.sum()
                                                                  - problem.prize_mbps[route].sum())


def warm_up(names: list[str]) -> None:
    """Compile the numba kernels (cached on disk after the first run) before anything is timed."""
    p = random_problem(30, 0)
    for name in names:
        if name in ("ils", "two-opt", "default", "elkai", "fast-tsp"):
            solve(p, name, **solver_options(name, 30))


def run_random(sizes: list[int], seeds: int, seeds_large: tuple[int, int], names: list[str]) -> list[dict]:
    rows = []
    for n in sizes:
        count = seeds if n <= 200 else (seeds_large[0] if n <= 500 else seeds_large[1])
        for seed in range(count):
            p = random_problem(n, seed)
            results = {}
            for name in names:
                if name == "exact" and n > 12:
                    continue
                sol = solve(p, name, seed=seed, **solver_options(name, n))
                results[name] = (pc_cost(p, sol.route), sol.time_s, sol.metrics.served)
            best = results["exact"][0] if "exact" in results else min(c for c, _, _ in results.values())
            for name, (cost, time_s, served) in results.items():
                rows.append({"set": "random", "n": n, "seed": seed, "solver": name, "cost": cost,
                             "gap_pct": 100.0 * (cost / best - 1.0), "time_s": time_s, "served": served})
            print(f"  N={n} seed={seed}: " + ", ".join(f"{k} {100 * (v[0] / best - 1):.2f}%"
                                                     for k, v in results.items()), flush=True)
    return rows


def read_tsplib(path: Path) -> tuple[np.ndarray, int]:
    """Coordinates (in file order) and the optimum of one instance file (README in the folder)."""
    lines = [ln.split() for ln in path.read_text().splitlines() if ln.strip()]
    if lines[0][0] == "#":
        optimum = int(lines[0][-1])
        body = lines[1:]
    else:
        optimum = int(lines[1][0])
        body = lines[2:]
    return np.array([[float(t[1]), float(t[2])] for t in body]), optimum


def tsplib_length(xy: np.ndarray, route: np.ndarray) -> int:
    """Closed tour node 1 -> route -> node 1 with TSPLIB's nint Euclidean distances."""
    order = np.r_[0, route + 1, 0]
    seg = np.diff(xy[order], axis=0)
    return int(np.floor(np.hypot(seg[:, 0], seg[:, 1]) + 0.5).sum())


def run_tsplib(paths: list[Path], names: list[str]) -> list[dict]:
    rows = []
    for path in paths:
        xy, optimum = read_tsplib(path)
        scale = 2000.0 / float(np.ptp(xy, axis=0).max())
        scaled = (xy - xy.min(axis=0)) * scale
        n = len(xy) - 1
        p = Problem(scaled[0], scaled[1:], np.full(n, 1e4), np.zeros(n))   # prizes: visit every node
        for name in names:
            if name == "exact" and n > 12:
                continue
            sol = solve(p, name, seed=0, **solver_options(name, n))
            length = tsplib_length(xy, sol.route) if sol.metrics.served == n else -1
            rows.append({"set": path.stem, "n": n, "seed": 0, "solver": name, "cost": length,
                         "gap_pct": 100.0 * (length / optimum - 1.0), "time_s": sol.time_s,
                         "served": sol.metrics.served, "optimum": optimum})
            print(f"  {path.stem}: {name} {length} vs {optimum}", flush=True)
    return rows


def markdown(rows: list[dict], names: list[str], sizes: list[int]) -> str:
    out = io.StringIO()
    rand = [r for r in rows if r["set"] == "random"]
    if rand:
        seeds = {n: len({r["seed"] for r in rand if r["n"] == n}) for n in sizes}
        head = "| solver | " + " | ".join(f"N={n} ({seeds[n]})" for n in sizes) + " |"
        rule = "|---|" + "---|" * len(sizes)
        for title, key, fmt in (("median gap to the best found (%), (seeds)", "gap_pct", "{:.2f}"),
                                ("median time (s)", "time_s", "{:.3f}")):
            out.write(f"\n{title}\n\n{head}\n{rule}\n")
            for name in names:
                cells = []
                for n in sizes:
                    vals = [r[key] for r in rand if r["n"] == n and r["solver"] == name]
                    cells.append(fmt.format(statistics.median(vals)) if vals else "-")
                out.write(f"| {name} | " + " | ".join(cells) + " |\n")
        out.write("\nmax gap (%)\n\n" + head + "\n" + rule + "\n")
        for name in names:
            cells = []
            for n in sizes:
                vals = [r["gap_pct"] for r in rand if r["n"] == n and r["solver"] == name]
                cells.append(f"{max(vals):.2f}" if vals else "-")
            out.write(f"| {name} | " + " | ".join(cells) + " |\n")
    tsp = [r for r in rows if r["set"] != "random"]
    if tsp:
        sets = sorted({r["set"] for r in tsp}, key=lambda s: min(r["n"] for r in tsp if r["set"] == s))
        out.write("\nTSPLIB: tour length with TSPLIB rounding, gap to the optimum (%), time (s)\n\n")
        out.write("| solver | " + " | ".join(f"{s} (opt {next(r['optimum'] for r in tsp if r['set'] == s)})"
                                            for s in sets) + " |\n")
        out.write("|---|" + "---|" * len(sets) + "\n")
        for name in names:
            cells = []
            for s in sets:
                r = next((r for r in tsp if r["set"] == s and r["solver"] == name), None)
                cells.append("-" if r is None else f"{r['cost']} ({r['gap_pct']:.2f} %, {r['time_s']:.2f} s)")
            out.write(f"| {name} | " + " | ".join(cells) + " |\n")
    return out.getvalue()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default=",".join(map(str, SIZES)))
    parser.add_argument("--seeds", type=int, default=20, help="seeds per size up to N = 200")
    parser.add_argument("--seeds-large", default="5,3", help="seeds at N = 500 and at N = 1000")
    parser.add_argument("--solvers", default=None, help="comma list (default: every available solver)")
    parser.add_argument("--quick", action="store_true", help="sizes 10,50,100, 3 seeds, TSPLIB eil51 only")
    parser.add_argument("--tsplib", type=Path, default=TSPLIB_DEFAULT)
    parser.add_argument("--no-tsplib", action="store_true")
    parser.add_argument("--csv", type=Path, default=None, help="also write every measurement here")
    parser.add_argument("--ils-kicks-per-n", type=int, default=None, help="tuning: ils kicks = this * N")
    parser.add_argument("--ils-accept", type=float, default=None, help="tuning: ils acceptance threshold")
    parser.add_argument("--ils-candidates", choices=("nearest", "alpha"), default=None,
                        help="ils candidate lists (default: the solver's choice by size)")
    args = parser.parse_args()
    if args.ils_kicks_per_n is not None:
        ILS_OPTIONS["kicks_per_n"] = args.ils_kicks_per_n
    if args.ils_accept is not None:
        ILS_OPTIONS["accept"] = args.ils_accept
    if args.ils_candidates is not None:
        ILS_OPTIONS["candidates"] = args.ils_candidates
    sizes = [int(s) for s in args.sizes.split(",")]
    seeds = args.seeds
    large = tuple(int(s) for s in args.seeds_large.split(","))
    if args.quick:
        sizes, seeds, large = [10, 50, 100], 3, (1, 1)
    names = available_solvers() if args.solvers is None else args.solvers.split(",")
    unknown = sorted(set(names) - set(available_solvers()))
    if unknown:
        parser.error(f"solver(s) not available here: {', '.join(unknown)}")
    print(f"# optimizer benchmark, {dt.datetime.now(dt.UTC):%Y-%m-%d %H:%M} UTC, "
          f"{platform.machine()}, {os.cpu_count()} cores (shared), python {platform.python_version()}",
          flush=True)
    warm_up(names)
    rows = run_random(sizes, seeds, large, names)
    if not args.no_tsplib and args.tsplib.is_dir():
        paths = sorted(args.tsplib.glob("*.txt"), key=lambda q: len(q.read_text().splitlines()))
        rows += run_tsplib(paths[:1] if args.quick else paths, names)
    elif not args.no_tsplib:
        print(f"(TSPLIB folder {args.tsplib} absent: skipped)")
    print(markdown(rows, names, sizes))
    if args.csv is not None:
        def writer(fh) -> None:
            w = csv.DictWriter(fh, fieldnames=["set", "n", "seed", "solver", "cost", "gap_pct", "time_s",
                                               "served", "optimum"], lineterminator="\n")
            w.writeheader()
            w.writerows(rows)
        write_with(args.csv, writer, mode="w")


if __name__ == "__main__":
    main()
