"""TSP at scale: ils from coordinates beside LKH-3 (elkai) and fast-tsp, CPU time and peak memory.

Run: ``python benchmarks/large.py --sizes 1000,10000 --seeds 1`` (each measurement in a fresh Python
process, so the peak resident memory is that of one solve). Never part of the test suite.

Instances as in benchmarks/optimizer.py: depot at the centre of the 2000 m square, N hotspots uniform,
prizes large enough that every hotspot is visited (a TSP). Reported per solver: tour length gap to
the best tour of the run, CPU seconds of the solve (``time.process_time``, the setup of the inputs
included: a reference's distance matrix counts) and the process's peak resident memory (MB).

- ``ils``: ``uavai.routing.solvers.registry.solve(problem, "ils", seed=s)`` with its defaults (the kernels
  loaded and, above ``kernels.local_search.KD_TREE_FROM`` points, ``scipy.spatial`` imported before the
  clock, as the references' packages are); above the
  routing limit (``uavai.params.MAX_ROUTED_HOTSPOTS``, docs/limits.md) a ``Problem`` cannot be built,
  and the figure is that of ils' tour stage, ``tsp.tour.first_tour`` with the options ``ils`` passes
  (greedy-edge start, ``default_kicks``, ``default_stall``, ``ACCEPT``, the LK step and its kicks):
  with prizes this large the prize step after it keeps every hotspot;
- ``ils-alpha`` / ``ils-nearest``: ``ils`` with ``candidates="alpha"`` / ``"nearest"`` (the
  alpha-nearness lists of :mod:`uavai.routing.kernels.candidates`, or the k-d tree's nearest points);
- ``ils-array`` / ``ils-two-level`` / ``ils-two-level-walk``: ils' tour stage (as beyond the routing
  limit, below) with ils' options at that size but on the array tour (``tour_list="array"``), on the
  two-level list (:mod:`uavai.routing.kernels.two_level`, ``tour_list="two-level"``), or on the list
  with random-walk kicks: from ``tsp.tour.TWO_LEVEL_FROM`` nodes ``ils-array`` with ``kick="walk"``
  is the array tour's walk kick, so the array row of today's ``ils`` before the switch is
  ``--before`` with an older tree (or ``ils-array`` below that size);
- ``NAME@K`` (e.g. ``ils-alpha@12``): that row with K kicks per node on the two-level list (from
  ``tsp.tour.TWO_LEVEL_FROM`` nodes, in place of ``tsp.tour.two_level_kicks_per_node``);
- ``before``: the same call on another source tree (``--before DIR``, e.g. a checkout of the previous
  version's ``src``), for before/after figures;
- ``elkai``: LKH-3 through elkai's core on the coordinates in millimetres (TSPLIB's EUC_2D rounds
  distances to integers: in metres that is up to 0.5 m per edge, which at N = 10,000, mean edge
  about 14 m, is not a reference), one run, the default one trial per node; from ``--lkh-popmusic``
  nodes on (default 5000) POPMUSIC candidate sets instead of LKH's alpha-nearness (its O(N^2)
  subgradient ascent did not finish in an hour at N = 10,000 on the shared machine) and a
  ``--lkh-time-limit`` (default 400 s) on its trials;
- ``fast-tsp``: 16-bit integer distances (scaled), ``time_limit_s`` = the CPU time of ``ils`` on the
  same instance (``--fast-tsp-s`` to fix it).

With ``elkai`` among the solvers the gaps are to its (LKH-3) tour, else to the best tour of the run.
``--lkh-cache FILE`` takes the LKH-3 rows from a JSON file of earlier runs (``{"N,seed": {"length",
"cpu_s", "peak_mb"}}``, as this script's elkai rows print them; a pair it lacks is run and written
back to the file, atomically): LKH-3 takes 6-25 s per instance at N = 1000 and 7-9 minutes at
10,000, and its tours are deterministic (up to its time limit). ``benchmarks/large_lkh.json``: the
rows of N = 10,000, seeds 0-8 (2026-12-25).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
from pathlib import Path

CHILD = r'''
import json, resource, sys, time
import numpy as np
n, seed, solver, extra = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], float(sys.argv[4])
rng = np.random.default_rng(np.random.SeedSequence([n, seed]))
depot = np.array([1000.0, 1000.0])
xy = rng.uniform(0, 2000, (n, 2))
pts = np.vstack([depot, xy])
def length(order):
    p = pts[np.r_[order, order[:1]]]
    return float(np.hypot(*np.diff(p, axis=0).T).sum())
STAGE = {"ils-array": {"tour_list": "array"}, "ils-two-level": {"tour_list": "two-level"},
         "ils-two-level-walk": {"tour_list": "two-level", "kick": "walk"}}
solver, _, kpn = solver.partition("@")       # "NAME@K": K kicks per node on the two-level list
if solver in ("ils", "before", "ils-alpha", "ils-nearest") or solver in STAGE:
    opts = {"candidates": solver[4:]} if solver in ("ils-alpha", "ils-nearest") else {}
    if kpn:
        from uavai.routing.tsp import tour as rules
        rules.two_level_kicks_per_node = lambda n: float(kpn)
    from uavai.params import MAX_ROUTED_HOTSPOTS
    from uavai.routing import solve
    from uavai.routing import Problem
    warm = Problem(depot, xy[:30], np.full(30, 1e4), np.zeros(30))
    solve(warm, "ils", **opts)
    from uavai.routing import optimise_points
    from uavai.routing.tsp import tour as rules
    if getattr(rules, "TWO_LEVEL_FROM", None) and len(pts) >= rules.TWO_LEVEL_FROM:    # the list's kernels
        optimise_points(pts[:rules.TWO_LEVEL_FROM], None, max_kicks=5, lk_depth=5, kick="walk",
                        tour_list="two-level")
    from uavai.routing.kernels.local_search import KD_TREE_FROM
    if len(pts) > KD_TREE_FROM:     # SciPy's k-d tree: its import (0.3-0.4 s CPU once per process) is
        import scipy.spatial        # outside the clock, as the kernels' loading and the references' imports
    if n <= MAX_ROUTED_HOTSPOTS and solver not in STAGE:
        t = time.process_time()
        sol = solve(Problem(depot, xy, np.full(n, 1e4), np.zeros(n)), "ils", seed=seed, **opts)
        cpu = time.process_time() - t
        order = np.r_[0, sol.route + 1]
    else:                                   # beyond the routing limit: ils' tour stage on the points
        from uavai.routing.solvers.heuristics import ACCEPT
        from uavai.routing.tsp.tour import default_kicks, default_stall, first_tour
        t = time.process_time()
        order = first_tour(pts, kicks=default_kicks(n, True), stall=default_stall(n, True), seed=seed,
                           accept=ACCEPT, lk=True, **opts, **STAGE.get(solver, {}))
        cpu = time.process_time() - t
elif solver == "elkai":
    from elkai import _elkai
    popmusic_from, time_limit = (int(v) for v in sys.argv[5].split(","))
    t = time.process_time()
    params = "RUNS = 1\nPROBLEM_FILE = :stdin:\n"
    if len(pts) >= popmusic_from:
        params += f"CANDIDATE_SET_TYPE = POPMUSIC\nTIME_LIMIT = {time_limit}\n"
    nodes = "".join(f"{i + 1} {x:.0f} {y:.0f}\n" for i, (x, y) in enumerate(pts * 1000.0))
    problem = f"TYPE : TSP\nDIMENSION : {len(pts)}\nEDGE_WEIGHT_TYPE : EUC_2D\nNODE_COORD_SECTION\n{nodes}"
    order = np.array(_elkai.solve_problem(params, problem)) - 1
    cpu = time.process_time() - t
else:
    import fast_tsp
    t = time.process_time()
    d = np.sqrt(((pts[:, None, :] - pts[None, :, :]) ** 2).sum(-1))
    m = np.floor(d * (65535.0 / d.max())).astype(np.int64)
    del d
    order = np.array(fast_tsp.find_tour(m, extra))
    cpu = time.process_time() - t
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
print(json.dumps({"length": length(order), "cpu_s": cpu, "peak_mb": peak}))
'''


def run(n: int, seed: int, solver: str, src: Path, extra: float = 0.0, lkh: str = "5000,400") -> dict:
    env = dict(os.environ, PYTHONPATH=str(src))
    out = subprocess.run([sys.executable, "-c", CHILD, str(n), str(seed), solver, str(extra), lkh], env=env,
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="1000,10000")
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--first-seed", type=int, default=0, help="the first seed")
    parser.add_argument("--solvers", default="ils,elkai,fast-tsp")
    parser.add_argument("--before", type=Path, default=None, help="source tree of the previous version")
    parser.add_argument("--fast-tsp-s", type=float, default=None)
    parser.add_argument("--lkh-popmusic", type=int, default=5000, help="POPMUSIC candidates from this N")
    parser.add_argument("--lkh-time-limit", type=int, default=400, help="LKH-3 TIME_LIMIT (s), with POPMUSIC")
    parser.add_argument("--lkh-cache", type=Path, default=None, help="JSON of earlier elkai rows by 'N,seed'")
    args = parser.parse_args()
    cache = json.loads(args.lkh_cache.read_text()) if args.lkh_cache and args.lkh_cache.exists() else {}
    lkh = f"{args.lkh_popmusic},{args.lkh_time_limit}"
    src = Path(__file__).resolve().parents[1] / "src"
    names = args.solvers.split(",") + (["before"] if args.before else [])
    print(f"# large TSP benchmark, {platform.machine()}, {os.cpu_count()} cores (shared), "
          f"python {platform.python_version()}, load {os.getloadavg()[0]:.2f}", flush=True)
    rows = []
    for n in (int(s) for s in args.sizes.split(",")):
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            res = {}
            for name in names:
                extra = 0.0
                if name == "fast-tsp":
                    ils = next((res[k] for k in ("ils", "ils-alpha", "ils-nearest") if k in res), None)
                    extra = args.fast_tsp_s or (ils["cpu_s"] if ils else 2.0)
                if name == "elkai" and f"{n},{seed}" in cache:
                    res[name] = {k: cache[f"{n},{seed}"][k] for k in ("length", "cpu_s", "peak_mb")}
                    print(f"  N={n} seed={seed} {name} (cached): {res[name]}", flush=True)
                    continue
                res[name] = run(n, seed, name, args.before if name == "before" else src, extra, lkh)
                print(f"  N={n} seed={seed} {name}: {res[name]}", flush=True)
                if name == "elkai" and args.lkh_cache is not None:
                    cache[f"{n},{seed}"] = res[name]
                    tmp = args.lkh_cache.with_suffix(".tmp")
                    tmp.write_text(json.dumps(cache, indent=1, sort_keys=True))
                    tmp.replace(args.lkh_cache)
            best = res["elkai"]["length"] if "elkai" in res else min(r["length"] for r in res.values())
            for name, r in res.items():
                rows.append({"n": n, "seed": seed, "solver": name, **r,
                             "gap_pct": 100.0 * (r["length"] / best - 1.0)})
    print(f"\n(load at the end {os.getloadavg()[0]:.2f})\n")
    to = "LKH-3" if "elkai" in names else "the best"
    print(f"| N | solver | median gap to {to} (%) | max gap (%) | mean gap (%) | median CPU (s) (min-max) "
          "| peak memory (MB) |")
    print("|---|---|---|---|---|---|---|")
    for n in sorted({r["n"] for r in rows}):
        for name in names:
            sel = [r for r in rows if r["n"] == n and r["solver"] == name]
            gap = statistics.median(r["gap_pct"] for r in sel)
            cpu = statistics.median(r["cpu_s"] for r in sel)
            worst = max(r["gap_pct"] for r in sel)
            mean = statistics.mean(r["gap_pct"] for r in sel)
            lo, hi = min(r["cpu_s"] for r in sel), max(r["cpu_s"] for r in sel)
            peak = max(r["peak_mb"] for r in sel)
            print(f"| {n} | {name} | {gap:.3f} | {worst:.3f} | {mean:.3f} | {cpu:.4f} ({lo:.4f}-{hi:.4f}) "
                  f"| {peak:.0f} |")


if __name__ == "__main__":
    main()
