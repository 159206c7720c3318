"""Fleet planners side by side: makespan against the fleet optimizer, plan time, replanning per event.

    python benchmarks/fleet_planners.py --model MODEL          # N = 100, K = 4, 5 instances
    python benchmarks/fleet_planners.py --sizes 20,50,100 --uavs 2,3,4 --instances 5
    python benchmarks/fleet_planners.py --model MODEL --fleet-model FLEET_MODEL --raw   # the ablation

Static: ratio of each fleet planner's makespan to the fleet optimizer's (``fleet-optimizer``, the
``default`` fleet solver) on test-map scenarios, and on how many plans (instances x planner seeds) a
planner's makespan is below the optimizer's. Dynamic: the same scenarios with 10 % of N appearing,
10 % disappearing and 5 % changing users (``generate_events_for``, times uniform in [0, sum tau_n / K],
the fleet's mission), flown by ``simulate_fleet``; the time
per event that made the fleet replan (assign + the owner's replan) and of the assignments alone.
Without ``--model`` a model is trained first (5000 demonstrations, seed 0).

``--fleet-model``: a model of ``uavai train --uavs K`` (fleet-optimizer demonstrations, docs/fleet.md);
``fleet-ain`` and ``fleet-ql`` then run on it too, as rows "(fleet model)", on the same instances: the
ablation of the world model. ``--seeds S`` plans every instance with planner seeds 0 .. S - 1 too (the
learned planners' search is randomised: a difference between two models smaller than the spread over
seeds is noise). ``--raw`` adds ``fleet-ain`` without its refinements (no fleet local
search, ``fleet_refine`` off, and no refinement of each word, ``ain``'s ``refine`` off), on each model:
the allocation and the words as the world model alone makes them.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time

import numpy as np

from uavai.learning.model_io import load_model
from uavai.mission.fleet import simulate_fleet
from uavai.network.events import generate_events_for
from uavai.network.fleet import Fleet
from uavai.network.scenario import random_scenario
from uavai.planners.fleet import make_fleet_planner
from uavai.routing import FleetProblem, fleet_metrics

METHODS = ("fleet-optimizer", "fleet-ain", "fleet-ql")


def _model(path: str | None):
    if path is not None:
        return load_model(path)
    from uavai.cli import main

    out = os.path.join(tempfile.mkdtemp(), "model.npz")
    main(["train", "--out", out])
    return load_model(out)


def _seeds(n: int, count: int) -> list[int]:
    return [int(s) % (2 ** 31) for s in np.random.SeedSequence(2024 + n).generate_state(count)]


RAW = {"fleet_refine": False, "refine": False}


def planners_of(bundle, fleet_bundle, raw: bool, seed: int = 0) -> dict[str, object]:
    """Label -> fleet planner: the three methods on ``bundle``, then the learned ones on ``fleet_bundle``."""
    out = {m: make_fleet_planner(m, bundle, seed=seed) for m in METHODS}
    if raw:
        out["fleet-ain raw"] = make_fleet_planner("fleet-ain", bundle, seed=seed, **RAW)
    if fleet_bundle is not None:
        out["fleet-ain (fleet model)"] = make_fleet_planner("fleet-ain", fleet_bundle, seed=seed)
        out["fleet-ql (fleet model)"] = make_fleet_planner("fleet-ql", fleet_bundle, seed=seed)
        if raw:
            out["fleet-ain raw (fleet model)"] = make_fleet_planner("fleet-ain", fleet_bundle, seed=seed,
                                                                    **RAW)
    return out


def run(bundle, sizes: list[int], uavs: list[int], count: int, dynamic: bool, fleet_bundle=None,
        raw: bool = False, seeds: int = 1) -> None:
    """``seeds`` > 1: every planner also plans with seeds 1 .. seeds - 1 (its search's randomness; the
    static makespan columns pool instances x seeds, the plan time and the dynamic part are seed 0's)."""
    by_seed = [planners_of(bundle, fleet_bundle, raw, seed) for seed in range(seeds)]
    planners = by_seed[0]
    labels = list(planners)
    warm = random_scenario(12, 0)
    for p in planners.values():
        p.plan_fleet(warm, Fleet.shared(warm.depot, 2).depots)
    print(f"# {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load {os.getloadavg()[0]:.2f}, "
          f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
          f"{count} instances x {seeds} planner seeds")
    print("| N | K | method | makespan / optimizer median | mean | min | max | plans below the optimizer "
          "| plan ms median | replan ms p50 | p90 | assign ms p50 | events |")
    print("|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for n in sizes:
        for k in uavs:
            ratios: dict[str, list[float]] = {m: [] for m in labels}
            plan_ms: dict[str, list[float]] = {m: [] for m in labels}
            event_ms: dict[str, list[float]] = {m: [] for m in labels}
            assign_ms: dict[str, list[float]] = {m: [] for m in labels}
            for seed in _seeds(n, count):
                s = random_scenario(n, seed)
                fleet = Fleet.shared(s.depot, k)
                fp = FleetProblem.from_scenario(s, fleet)
                spans: dict[str, list[float]] = {m: [] for m in labels}
                for j, group in enumerate(by_seed):
                    for m, p in group.items():
                        if j > 0 and m == "fleet-optimizer":
                            continue                     # the reference: seed 0's plan
                        t0 = time.perf_counter()
                        routes = p.plan_fleet(s, fleet.depots)
                        if j == 0:
                            plan_ms[m].append((time.perf_counter() - t0) * 1e3)
                        spans[m].append(fleet_metrics(fp, routes).makespan_s)
                if dynamic:
                    sched = generate_events_for(s, seed, n_appear=round(0.1 * n), n_disappear=round(0.1 * n),
                                                n_users=round(0.05 * n),
                                                window_s=(0.0, float(s.service_s.sum()) / k))
                    for m, p in planners.items():
                        r = simulate_fleet(s, fleet, p, sched)
                        event_ms[m].extend(r.event_ms)
                        assign_ms[m].extend(a.assign_ms for a in r.assignments)
                for m in labels:
                    ratios[m].extend(x / spans["fleet-optimizer"][0] for x in spans[m])
            for m in labels:
                ev = np.array(event_ms[m]) if event_ms[m] else np.array([np.nan])
                asg = np.array(assign_ms[m]) if assign_ms[m] else np.array([np.nan])
                r = ratios[m]
                below = sum(x < 1.0 - 1e-9 for x in r)
                print(f"| {n} | {k} | {m} | {statistics.median(r):.4f} | {statistics.mean(r):.4f} "
                      f"| {min(r):.4f} | {max(r):.4f} | {below} of {len(r)} | "
                      f"{statistics.median(plan_ms[m]):.1f} | {np.median(ev):.3f} | "
                      f"{np.percentile(ev, 90):.3f} | {np.median(asg):.3f} | {len(event_ms[m])} |",
                      flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", default=None)
    ap.add_argument("--sizes", default="100")
    ap.add_argument("--uavs", default="4")
    ap.add_argument("--instances", type=int, default=5)
    ap.add_argument("--no-dynamic", action="store_true")
    ap.add_argument("--fleet-model", default=None, help="a model of `uavai train --uavs K` (the ablation)")
    ap.add_argument("--raw", action="store_true", help="also fleet-ain without its refinements")
    ap.add_argument("--seeds", type=int, default=1, help="planner seeds per instance (static makespans)")
    a = ap.parse_args(argv)
    fleet_bundle = load_model(a.fleet_model) if a.fleet_model else None
    run(_model(a.model), [int(x) for x in a.sizes.split(",")], [int(x) for x in a.uavs.split(",")],
        a.instances, not a.no_dynamic, fleet_bundle, a.raw, a.seeds)
    return 0


if __name__ == "__main__":
    sys.exit(main())
