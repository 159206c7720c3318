"""The tail of the TSP: median, 95th percentile and max gap of ``ils`` and the references at equal CPU.

Run: ``python benchmarks/tails.py`` (N = 100 with 50 seeds x 3 runs, N = 1000 with 5 x 1, N = 10,000
with 1 x 1, and the public TSPLIB instances; about 10 min on 2 shared cores; LKH-3 up to
``--lkh-max`` = 2000 nodes), or e.g. ``--sizes 100:50:3,1000:5:1 --no-lkh`` (size:seeds:runs, the
instance seeds 0 .. seeds - 1), or ``100:50:3:50`` (size:seeds:runs:first seed: the seeds 50-99, e.g. seeds
that no setting was tuned on; each seed range is a row set of its own, "N = 100, seeds 50-99").
Never part of the test suite. Prints one table (docs/optimizer.md quotes it).

Instances: as benchmarks/large.py (depot at the centre of the 2000 m square, N hotspots uniform from
``SeedSequence([N, seed])``, prizes large enough that every hotspot is visited: a TSP), and the TSPLIB
files of ``--tsplib`` (default ../shared/data/tsplib, skipped when absent: node 1 the depot, the
coordinates scaled into the area; gaps to the proven optimum with TSPLIB's rounded distances). ``ils``
optimises the Euclidean length, which on small instances is not the rounded one (on eil51 its tours
are shorter in Euclidean length and longer rounded than the optimum's); the row "ils on the rounded
distances" runs its first-tour search on TSPLIB's own metric (the table of rounded distances).

Solvers, each run timed in CPU seconds (``time.process_time``) in this process, kernels loaded and
packages imported before the clock:

- ``ils``: ``solve(problem, "ils", seed=run)`` with its defaults (beyond the routing limit its tour
  stage, ``tsp.tour.first_tour`` with the options ``ils`` passes, as in benchmarks/large.py);
- ``fast-tsp``: fast-tsp 0.2 on 16-bit integer distances (random instances: scaled; TSPLIB: its own
  rounded distances), given the CPU seconds of the ``ils`` run of the same instance and run number as
  its wall-clock budget (equal CPU; not deterministic);
- ``lkh-3``: LKH-3 through elkai, one run (random instances: millimetre coordinates; TSPLIB: the
  file's coordinates), its own CPU (no budget: it is the reference, not an equal-CPU peer).

Gap of a run: its length / the best length known - 1, the best being the shortest tour of any solver
on the instance in this run (random instances) or the proven optimum (TSPLIB).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from optimizer import TSPLIB_DEFAULT, read_tsplib, tsplib_length
from uavai.params import MAX_ROUTED_HOTSPOTS
from uavai.routing import Problem, available_solvers, solve

DEPOT = np.array([1000.0, 1000.0])


def instance(n: int, seed: int) -> np.ndarray:
    """(n + 1, 2) points: the depot, then n uniform hotspots (benchmarks/large.py's instances)."""
    rng = np.random.default_rng(np.random.SeedSequence([n, seed]))
    return np.vstack([DEPOT, rng.uniform(0, 2000, (n, 2))])


def closed_length(pts: np.ndarray, order: np.ndarray) -> float:
    p = pts[np.r_[order, order[:1]]]
    return float(np.hypot(*np.diff(p, axis=0).T).sum())


def run_ils(pts: np.ndarray, seed: int) -> tuple[np.ndarray, float]:
    """Order over every node (node 0 first) and CPU seconds of ``ils``."""
    n = len(pts) - 1
    if n <= MAX_ROUTED_HOTSPOTS:
        problem = Problem(pts[0], pts[1:], np.full(n, 1e4), np.zeros(n))
        t = time.process_time()
        sol = solve(problem, "ils", seed=seed)
        return np.r_[0, sol.route + 1], time.process_time() - t
    from uavai.routing.solvers.heuristics import ACCEPT
    from uavai.routing.tsp.tour import default_kicks, default_stall, first_tour
    t = time.process_time()
    order = first_tour(pts, kicks=default_kicks(n, True), stall=default_stall(n, True), seed=seed,
                       accept=ACCEPT, lk=True)
    cpu = time.process_time() - t
    return np.roll(order, -int(np.flatnonzero(order == 0)[0])), cpu


def run_ils_table(dist: np.ndarray, seed: int) -> tuple[np.ndarray, float]:
    """``ils``'s first-tour search (the options ``solve(problem, "ils")`` passes for a tour over every
    hotspot: greedy-edge start, the LK step, double-bridge kicks, its kick cap and stall rule) run on
    the distance table ``dist`` instead of the Euclidean distances of the points: on TSPLIB's rounded
    distances, the metric its optima are in. Order (node 0 first) and CPU seconds."""
    from uavai.routing.kernels import local_search as ls
    from uavai.routing.solvers.heuristics import ACCEPT
    from uavai.routing.tsp.tour import OR3OPT_FROM, _lk_options, default_kicks, default_stall
    t = time.process_time()
    m = len(dist)
    cost = np.ascontiguousarray(dist, dtype=np.float64)
    neigh = ls.neighbour_lists(cost, 10)
    tour = ls._greedy(cost, ls._NO_POINTS, neigh, -1, -1)
    opts = _lk_options(True, m)
    window = ls.LK_WINDOW if opts.get("lk_window") is None else opts["lk_window"]   # None: the default
    order = ls._search(cost, ls._NO_POINTS, neigh, tour, -1, -1, or_opt=True, or3=m >= OR3OPT_FROM,
                       max_kicks=default_kicks(m - 1, True), stall_kicks=default_stall(m - 1, True),
                       seed=seed, accept=ACCEPT,
                       lko=np.array([opts["lk_depth"], ls.LK_BREADTH, window], dtype=np.int64),
                       kick=ls.KICKS.index(opts["kick"]), block=opts["kick_block"],
                       greedy_tail=opts["greedy_tail"])
    cpu = time.process_time() - t
    return np.roll(order, -int(np.flatnonzero(order == 0)[0])), cpu


def run_fast_tsp(dist: np.ndarray, budget_s: float) -> tuple[np.ndarray, float]:
    import fast_tsp
    t = time.process_time()
    order = np.array(fast_tsp.find_tour(dist, max(budget_s, 1e-3)))
    return order, time.process_time() - t


def scaled_int(pts: np.ndarray) -> np.ndarray:
    d = np.sqrt(((pts[:, None, :] - pts[None, :, :]) ** 2).sum(-1))
    return np.floor(d * (65535.0 / d.max())).astype(np.int64)


def run_lkh(coords: np.ndarray) -> tuple[np.ndarray, float]:
    from elkai import _elkai
    t = time.process_time()
    params = "RUNS = 1\nPROBLEM_FILE = :stdin:\n"
    if len(coords) >= 5000:          # LKH's alpha-nearness ascent is O(N^2): POPMUSIC, as large.py
        params += "CANDIDATE_SET_TYPE = POPMUSIC\nTIME_LIMIT = 400\n"      # (with --lkh-max above 5000)
    nodes = "".join(f"{i + 1} {x:.0f} {y:.0f}\n" for i, (x, y) in enumerate(coords))
    problem = f"TYPE : TSP\nDIMENSION : {len(coords)}\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n{nodes}"
    order = np.array(_elkai.solve_problem(params, problem)) - 1
    return order, time.process_time() - t


def warm_up(refs: list[str], largest: int = 30) -> None:
    """Compile or load every kernel the runs call, outside the clock: ``ils`` at 30 hotspots, and at
    1000 when a size from 500 is asked for (the LK step and the crossover of 1000-1100 nodes)."""
    pts = instance(30, 0)
    run_ils(pts, 0)
    if largest >= 500:
        run_ils(instance(1000, 10**6), 0)
    import scipy.spatial  # noqa: F401  (the k-d tree beyond 400 points: its import outside the clock)
    if "fast-tsp" in refs:
        run_fast_tsp(scaled_int(pts), 0.01)
    if "lkh-3" in refs:
        run_lkh(pts * 1000.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="100:50:3,1000:5:1,10000:1:1", help="N:seeds:runs[:first seed],...")
    ap.add_argument("--tsplib", type=Path, default=TSPLIB_DEFAULT)
    ap.add_argument("--no-tsplib", action="store_true")
    ap.add_argument("--no-lkh", action="store_true", help="leave LKH-3 out (it dominates the run time)")
    ap.add_argument("--no-fast-tsp", action="store_true")
    ap.add_argument("--lkh-max", type=int, default=2000,
                    help="LKH-3 only up to this N (7-8 CPU min at N = 10,000; above: the best of the run)")
    args = ap.parse_args()
    have = available_solvers()
    refs = [r for r, key, off in (("fast-tsp", "fast-tsp", args.no_fast_tsp), ("lkh-3", "elkai", args.no_lkh))
            if key in have and not off]
    warm_up(refs, max(int(spec.split(":")[0]) for spec in args.sizes.split(",")))
    print(f"# TSP tails, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {platform.machine()}, "
          f"{os.cpu_count()} cores (shared), python {platform.python_version()}, "
          f"load {os.getloadavg()[0]:.2f}", flush=True)
    rows: list[tuple[str, str, float, float]] = []          # (set, solver, gap %, CPU s)
    for spec in args.sizes.split(","):
        n, seeds, runs, *first = (int(v) for v in spec.split(":"))
        lo = first[0] if first else 0
        label = f"N = {n}, seeds {lo}-{lo + seeds - 1}"
        for seed in range(lo, lo + seeds):
            pts = instance(n, seed)
            found: list[tuple[str, float, float]] = []
            dist = scaled_int(pts) if "fast-tsp" in refs else None
            for r in range(runs):
                order, cpu = run_ils(pts, r)
                found.append(("ils", closed_length(pts, order), cpu))
                if dist is not None:
                    order, fcpu = run_fast_tsp(dist, cpu)
                    found.append(("fast-tsp", closed_length(pts, order), fcpu))
            if "lkh-3" in refs and n <= args.lkh_max:
                order, cpu = run_lkh(pts * 1000.0)
                found.append(("lkh-3", closed_length(pts, order), cpu))
            best = min(f[1] for f in found)
            rows += [(label, name, 100.0 * (length / best - 1.0), cpu) for name, length, cpu in found]
            print(f"  N={n} seed={seed}: " + ", ".join(f"{name} {100 * (ln / best - 1):.3f} % {cpu:.3f} s"
                                                        for name, ln, cpu in found), flush=True)
    if not args.no_tsplib and args.tsplib.is_dir():
        for path in sorted(args.tsplib.glob("*.txt"), key=lambda q: len(q.read_text().splitlines())):
            xy, optimum = read_tsplib(path)
            pts = (xy - xy.min(axis=0)) * (2000.0 / float(np.ptp(xy, axis=0).max()))
            runs = 3
            diff = xy[:, None, :] - xy[None, :, :]
            d = np.floor(np.hypot(diff[..., 0], diff[..., 1]) + 0.5).astype(np.int64)
            found = []
            for r in range(runs):
                order, cpu = run_ils(pts, r)
                found.append(("ils", tsplib_length(xy, order[1:] - 1), cpu))
                order, tcpu = run_ils_table(d, r)
                found.append(("ils on the rounded distances", tsplib_length(xy, order[1:] - 1), tcpu))
                if "fast-tsp" in refs:
                    o, fcpu = run_fast_tsp(d, cpu)
                    o = np.roll(o, -int(np.flatnonzero(o == 0)[0]))
                    found.append(("fast-tsp", tsplib_length(xy, o[1:] - 1), fcpu))
            if "lkh-3" in refs:
                o, cpu = run_lkh(xy)
                o = np.roll(o, -int(np.flatnonzero(o == 0)[0]))
                found.append(("lkh-3", tsplib_length(xy, o[1:] - 1), cpu))
            rows += [(path.stem, name, 100.0 * (length / optimum - 1.0), cpu) for name, length, cpu in found]
            print(f"  {path.stem} (optimum {optimum}): "
                  + ", ".join(f"{name} {ln} {cpu:.3f} s" for name, ln, cpu in found), flush=True)
    elif not args.no_tsplib:
        print(f"(TSPLIB folder {args.tsplib} absent: skipped)")
    print(f"\n(load at the end {os.getloadavg()[0]:.2f})\n")
    print("| instances | solver | runs | median gap (%) | p95 gap (%) | max gap (%) | within 0.1 % "
          "| median CPU (s) |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for name_set in dict.fromkeys(r[0] for r in rows):
        for solver in dict.fromkeys(r[1] for r in rows if r[0] == name_set):
            g = np.array([r[2] for r in rows if r[0] == name_set and r[1] == solver])
            c = np.array([r[3] for r in rows if r[0] == name_set and r[1] == solver])
            print(f"| {name_set} | {solver} | {len(g)} | {np.median(g):.3f} | {np.percentile(g, 95):.3f} | "
                  f"{g.max():.3f} | {(g <= 0.1 + 1e-12).sum()} | {np.median(c):.4f} |")


if __name__ == "__main__":
    main()
