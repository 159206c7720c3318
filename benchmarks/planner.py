"""Benchmark the active-inference planners against the best-known route (docs/planner.md).

For N in {10, 20, ..., 100} and 50 test-map instances each (users drawn anew): the flight-distance
and completion-time ratios of ``ain-paper`` and ``ain`` to the best-known route (the ``default``
optimizer: exact for N <= 12), the whole-plan time and the time of one online insertion (replan with
one hotspot added, from where the UAV is a quarter of the way through its route). With
``--ablation``, the median distance ratio of ``ain`` variants: improvements added one at a time from
the literal method, and each switched off in turn.

    python benchmarks/planner.py                       # the full table (about 5 minutes on 2 cores)
    python benchmarks/planner.py --sizes 20 50 --instances 10 --ablation
    python benchmarks/planner.py --sizes 1000 2000 --instances 5 --methods ain    # at scale
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from uavai.learning.demonstrations import make_demonstrations
from uavai.learning.world_model import learn_world_model
from uavai.network.scenario import random_scenario
from uavai.planners import make_planner
from uavai.routing import Problem, route_metrics, solve

#: The literal method expressed with ain's switches (gives the same routes as ``ain-paper``).
LITERAL = {"reference": "levenshtein", "n_words": 50, "mode": "generalized", "insertion": "ordered",
           "refine": False}
#: Cumulative ablation: from the literal method, one improvement added per row.
CUMULATIVE = {
    "literal (= ain-paper)": LITERAL,
    "+ pooled increments": {**LITERAL, "mode": "pooled"},
    "+ reference by expected free energy (n = 16)": {**LITERAL, "mode": "pooled", "reference": "efe",
                                                     "n_words": 16},
    "+ global least-surprise insertion": {**LITERAL, "mode": "pooled", "reference": "efe", "n_words": 16,
                                          "insertion": "global"},
    "+ 2-opt/Or-opt refinement, no kicks": {"max_kicks": 0},
    "+ kicks (5 per node) = ain": {},
}
#: Knock-out ablation: ain with one improvement switched off.
KNOCKOUT = {
    "ain, Levenshtein reference": {"reference": "levenshtein"},
    "ain, no reference word (insert all)": {"reference": "none"},
    "ain, generalized-letter increments": {"mode": "generalized"},
    "ain, ordered insertion": {"insertion": "ordered"},
}


def instance_seeds(sizes: list[int], instances: int, root: int) -> dict[tuple[int, int], int]:
    seqs = np.random.SeedSequence(root).spawn(len(sizes) * instances)
    keys = [(n, i) for n in sizes for i in range(instances)]
    return {k: int(s.generate_state(1)[0]) for k, s in zip(keys, seqs, strict=True)}


def best_known(args: tuple[int, int]) -> tuple[float, float]:
    n, seed = args
    problem = Problem.from_scenario(random_scenario(n, seed))
    m = solve(problem, "default", seed=0).metrics
    return m.distance_m, m.completion_time_s


def run(planner, sc, problem, rng) -> tuple[float, float, float, float, float, float]:
    """Distance, completion time, plan ms, insertion ms, and the CPU ms (process time) of both."""
    start, cpu = time.perf_counter(), time.process_time()
    route = planner.plan(sc)
    plan_s, plan_cpu = time.perf_counter() - start, time.process_time() - cpu
    m = route_metrics(problem, route)
    replan_s = replan_cpu = float("nan")
    if len(route) >= 4:
        k = len(route) // 4
        later = route[k + 1:]
        h = int(later[rng.integers(len(later))])
        rest = later[later != h]
        start, cpu = time.perf_counter(), time.process_time()
        planner.replan(sc, sc.centres[route[k]], rest, np.array([h]))
        replan_s, replan_cpu = time.perf_counter() - start, time.process_time() - cpu
    return (m.distance_m, m.completion_time_s, plan_s * 1e3, replan_s * 1e3, plan_cpu * 1e3,
            replan_cpu * 1e3)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=list(range(10, 101, 10)))
    ap.add_argument("--instances", type=int, default=50)
    ap.add_argument("--examples", type=int, default=5000, help="demonstrations M")
    ap.add_argument("--seed", type=int, default=0, help="training seed")
    ap.add_argument("--root", type=int, default=2024, help="root seed of the test instances")
    ap.add_argument("--workers", type=int, default=2, help="processes for the best-known routes")
    ap.add_argument("--ablation", action="store_true", help="also the ain ablation table")
    ap.add_argument("--methods", nargs="+", default=["ain-paper", "ain"], choices=["ain-paper", "ain"],
                    help="planners of the main table (e.g. only ain at N = 1000 and beyond)")
    ap.add_argument("--cache", default=os.path.join(os.path.expanduser("~"), ".cache", "uavai"))
    args = ap.parse_args()

    world = learn_world_model(make_demonstrations(args.examples, args.seed, cache_dir=args.cache,
                                                  progress=False))
    seeds = instance_seeds(args.sizes, args.instances, args.root)
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        ref = dict(zip(seeds, pool.map(best_known, [(n, s) for (n, _), s in seeds.items()]), strict=True))
    ref_s = time.perf_counter() - t0
    methods = {name: (name, {}) for name in args.methods}
    if args.ablation:
        methods.update({k: ("ain", v) for k, v in {**CUMULATIVE, **KNOCKOUT}.items()})
    planners = {label: make_planner(name, world, seed=0, **opts) for label, (name, opts) in methods.items()}
    warm = random_scenario(30, 1)
    for p in planners.values():  # numba: load the compiled code before timing
        p.plan(warm)
        p.replan(warm, warm.centres[0], np.arange(1, 10), np.array([12]))
    rows: dict[tuple[str, int], list[tuple[float, ...]]] = {}
    load0 = os.getloadavg()[0]
    for (n, i), s in seeds.items():
        sc = random_scenario(n, s)
        problem = Problem.from_scenario(sc)
        for label, planner in planners.items():
            d, t, pl, rp, pl_cpu, rp_cpu = run(planner, sc, problem, np.random.default_rng(s))
            bd, bt = ref[(n, i)]
            rows.setdefault((label, n), []).append((d / bd, t / bt, pl, rp, pl_cpu, rp_cpu))

    stamp = datetime.datetime.now().strftime("%Y-%m-%d %H:%M")
    print(f"<!-- {stamp}, {platform.node()} ({os.cpu_count()} cores, shared); M = {args.examples}, "
          f"{args.instances} instances per N; best-known routes in {ref_s:.0f} s; load average "
          f"{load0:.2f} at the start, {os.getloadavg()[0]:.2f} at the end -->")
    print("| method | N | dist. ratio median | p90 | compl.-time ratio median | p90 "
          "| plan ms p50 | p90 | insertion ms p50 | p90 | plan CPU ms p50 | insertion CPU ms p50 |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for label in ("ain-paper", "ain"):
        for n in args.sizes:
            if (label, n) not in rows:
                continue
            a = np.array(rows[(label, n)])

            def q(col: int, p: float, a: np.ndarray = a) -> float:
                return float(np.nanpercentile(a[:, col], p))

            print(f"| {label} | {n} | {q(0, 50):.3f} | {q(0, 90):.3f} | {q(1, 50):.4f} | {q(1, 90):.4f} "
                  f"| {q(2, 50):.2f} | {q(2, 90):.2f} | {q(3, 50):.3f} | {q(3, 90):.3f} "
                  f"| {q(4, 50):.2f} | {q(5, 50):.3f} |")
    if args.ablation:
        print()
        print("| ain variant | " + " | ".join(f"N={n}" for n in args.sizes) + " | plan ms p50 at N="
              f"{args.sizes[-1]} |")
        print("|---|" + "---:|" * (len(args.sizes) + 1))
        for label in [*CUMULATIVE, *KNOCKOUT]:
            med = [np.median(np.array(rows[(label, n)])[:, 0]) for n in args.sizes]
            ms = np.median(np.array(rows[(label, args.sizes[-1])])[:, 2])
            print(f"| {label} | " + " | ".join(f"{x:.3f}" for x in med) + f" | {ms:.1f} |")


if __name__ == "__main__":
    main()
