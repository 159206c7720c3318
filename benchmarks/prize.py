"""Prize collecting under a completion-time budget: ils (and the other solvers) against PyVRP's best.

Run: ``python benchmarks/prize.py [--sizes 20,50,100] [--seeds 5] [--budgets 0.5,0.8]``. Never part of the
test suite. At scale: ``python benchmarks/prize.py --sizes 200,500,1000 --seeds 2
--solvers ils,pyvrp-cpu,pyvrp,pyvrp-best --best-iterations 200:20000 --cache prize-large.json``.

Instances as in benchmarks/optimizer.py (depot at the centre of the 2000 m square, N hotspots uniform,
prizes uniform in [10, 90] Mbit/s, 60 s of service each), with a budget of 50 % and 80 % of the
completion time of the ``default`` tour over every hotspot, so that a good share must be skipped.
Cost = alpha km + beta (prizes skipped), eq. 2 shifted by a constant; gap = cost / the best cost of
the run on that instance - 1. ``pyvrp`` is PyVRP at its default (2000 + 20 N iterations);
``pyvrp-best`` PyVRP with ``--best-iterations`` (default 20 000 at every N; ``N:iterations,...`` per
size, sizes not listed skipped); ``pyvrp-cpu`` PyVRP with as many iterations as fit the CPU seconds
``ils`` took on that instance (from the CPU per iteration of the ``pyvrp`` run on it, model building
included; run last, whatever the order given). Time = the CPU seconds of the solver call
(``time.process_time``: on a loaded machine the wall time is mostly waiting for a core; OR-Tools
stops at a wall-clock limit). ``--memory``: each call in a forked child,
peak memory = its VmHWM - its VmRSS at the fork (MB).

``--battery``: the budget is a battery instead (docs/energy.md): the energy of the ``default`` tour over
every hotspot (flight P(v) d / v at 10 m/s, hover P0 + Pi, the Zeng et al. Table I airframe) times the
fraction; every solver, PyVRP included, then plans the problem in joules (``Problem.energy_view``: the
energy is PyVRP's duration limit), cost and gaps as above.

``--cache FILE`` (JSON): results of every solver but ``ils`` are kept there and reused (PyVRP with an
iteration stop is repeatable for a seed), so that a new ``ils`` is measured against the same
references without running them again; their CPU seconds are then those of the run that made them.
``--save-ils-as NAME`` also keeps this run's ``ils`` results there under NAME, and ``--cached NAME,...``
shows such kept results beside the others (e.g. the ``ils`` of an earlier version: run this file with
that version's package first).
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import platform
import statistics
import time

import numpy as np

from uavai.params import TSPWPParams, UAVParams
from uavai.routing import EnergyModel, Problem, available_solvers, solve

#: Set by ``--battery``: the budget is the energy (J) instead of the completion time.
BATTERY = False


def instance(n: int, seed: int, fraction: float) -> Problem:
    rng = np.random.default_rng(np.random.SeedSequence([n, seed]))
    args = ([1000.0, 1000.0], rng.uniform(0, 2000, (n, 2)), rng.uniform(10, 90, n), np.full(n, 60.0))
    if BATTERY:
        model = EnergyModel.of(UAVParams())
        full_j = solve(Problem(*args, energy=model), "default", seed=seed).metrics.energy_j
        return Problem(*args, energy=EnergyModel(model.j_per_m, model.hover_w, fraction * full_j))
    full = solve(Problem(*args), "default", seed=seed).metrics.completion_time_s
    return Problem(*args, weights=TSPWPParams(budget_s=fraction * full))


def cost(problem: Problem, route: np.ndarray) -> float:
    w = problem.weights
    return w.alpha * problem.length_m(route) / 1000.0 + w.beta * (problem.prize_mbps.sum()
                                                                  - problem.prize_mbps[route].sum())


def _status_kb(key: str) -> int:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(key + ":"):
                return int(line.split()[1])
    return 0


def _call(problem: Problem, name: str, seed: int, options: dict, memory: bool) -> tuple[float, float, float]:
    """(cost, CPU s, peak MB or nan) of one solver call; with ``memory`` in a forked child."""
    def run() -> tuple[float, float, float]:
        rss = _status_kb("VmRSS")
        cpu = time.process_time()
        sol = solve(problem, name, seed=seed, **options)
        t = time.process_time() - cpu
        peak = (_status_kb("VmHWM") - rss) / 1024.0 if memory else float("nan")
        return cost(problem, sol.route), t, peak

    if not memory or not hasattr(os, "fork"):
        return run()
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:                                                        # the child
        os.close(r)
        try:
            data = pickle.dumps(run())
        except BaseException as exc:                                    # reported by the parent
            data = pickle.dumps(exc)
        with os.fdopen(w, "wb") as fh:
            fh.write(data)
        os._exit(0)
    os.close(w)
    with os.fdopen(r, "rb") as fh:
        out = pickle.loads(fh.read())
    os.waitpid(pid, 0)
    if isinstance(out, BaseException):
        raise out
    return out


def _best_iterations(spec: str) -> dict[int, int] | int:
    if ":" not in spec:
        return int(spec)
    return {int(a): int(b) for a, b in (part.split(":") for part in spec.split(","))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="20,50,100")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--budgets", default="0.5,0.8")
    parser.add_argument("--solvers", default="ils,ortools,elkai,pyvrp,pyvrp-best")
    parser.add_argument("--best-iterations", default="20000")
    parser.add_argument("--memory", action="store_true")
    parser.add_argument("--cache", default=None)
    parser.add_argument("--save-ils-as", default=None)
    parser.add_argument("--cached", default="")
    parser.add_argument("--battery", action="store_true")
    args = parser.parse_args()
    global BATTERY
    BATTERY = args.battery
    kept = [s for s in args.cached.split(",") if s]
    names = [s for s in args.solvers.split(",")
             if s.split("-best")[0].split("-cpu")[0] in available_solvers()]
    if "pyvrp-cpu" in names:                                # needs the ils and pyvrp runs first
        names = [s for s in names if s != "pyvrp-cpu"] + ["pyvrp-cpu"]
        if "pyvrp" not in names or "ils" not in names:
            raise SystemExit("error: pyvrp-cpu needs ils and pyvrp in --solvers")
    names += kept
    best_iters = _best_iterations(args.best_iterations)
    cache = {}
    if args.cache and os.path.exists(args.cache):
        with open(args.cache) as fh:
            cache = json.load(fh)
    kind = " (battery)" if BATTERY else ""
    print(f"# prize benchmark{kind}, {platform.machine()}, {os.cpu_count()} cores (shared), "
          f"python {platform.python_version()}, load {os.getloadavg()[0]:.2f}, "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}", flush=True)
    rows = []
    solve(instance(20, 0, 0.5), "ils")                                      # numba loaded
    if max(int(s) for s in args.sizes.split(",")) >= 200:
        solve(instance(200, 0, 0.5), "ils")            # and the prize search of 200+ hotspots
    if any(s.startswith("pyvrp") for s in names):
        solve(instance(20, 0, 0.5), "pyvrp", iterations=10)                  # pyvrp imported
    for n in (int(s) for s in args.sizes.split(",")):
        for fraction in (float(b) for b in args.budgets.split(",")):
            for seed in range(args.seeds):
                p = instance(n, seed, fraction)
                res: dict[str, tuple[float, float, float]] = {}
                for name in names:
                    if name in kept:
                        key = f"{name}|{n}|{fraction}|{seed}|{{}}"
                        if key in cache:
                            res[name] = tuple(cache[key])
                        continue
                    if name == "pyvrp-best":
                        iters = best_iters if isinstance(best_iters, int) else best_iters.get(n, 0)
                        if iters <= 0:
                            continue
                        solver, options = "pyvrp", {"iterations": iters}
                    elif name == "pyvrp-cpu":
                        per_iter = res["pyvrp"][1] / (2000 + 20 * n)
                        solver, options = "pyvrp", {"iterations": max(1, int(res["ils"][1] / per_iter))}
                    else:
                        solver, options = name, {}
                    key = f"{name}|{n}|{fraction}|{seed}|{json.dumps(options, sort_keys=True)}"
                    if name != "ils" and key in cache and name != "pyvrp-cpu":
                        res[name] = tuple(cache[key])
                    else:
                        res[name] = _call(p, solver, seed, options, args.memory)
                        if name != "ils":
                            cache[key] = list(res[name])
                        elif args.save_ils_as:
                            cache[f"{args.save_ils_as}|{n}|{fraction}|{seed}|{{}}"] = list(res[name])
                best = min(c for c, _, _ in res.values())
                for name, (c, t, mb) in res.items():
                    rows.append({"n": n, "budget": fraction, "solver": name, "gap": 100 * (c / best - 1),
                                 "time_s": t, "mb": mb})
                print(f"  N={n} budget={fraction} seed={seed} best {best:.2f}: "
                      + ", ".join(f"{k} {100 * (v[0] / best - 1):.2f}% {v[1]:.2f}s {v[2]:.0f}MB"
                                  for k, v in res.items()), flush=True)
                if args.cache:
                    with open(args.cache, "w") as fh:
                        json.dump(cache, fh, indent=0)
    print(f"\n(load at the end {os.getloadavg()[0]:.2f}, "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())})\n")
    mem = " / MB" if args.memory else ""
    print("| N | budget | " + " | ".join(f"{s} gap % / CPU s{mem}" for s in names) + " |")
    print("|---|---|" + "---|" * len(names))
    for n in sorted({r["n"] for r in rows}):
        for fraction in sorted({r["budget"] for r in rows}):
            cells = []
            for name in names:
                sel = [r for r in rows if r["n"] == n and r["budget"] == fraction and r["solver"] == name]
                if not sel:
                    cells.append("-")
                    continue
                cell = (f"{statistics.median(r['gap'] for r in sel):.2f} / "
                        f"{statistics.median(r['time_s'] for r in sel):.2f}")
                if args.memory:
                    cell += f" / {statistics.median(r['mb'] for r in sel):.0f}"
                cells.append(cell)
            print(f"| {n} | {fraction:.0%} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
