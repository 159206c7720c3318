"""Filtering in flight at N = 100: the time it adds per observed hotspot (target <= 0.05 ms) and the
abnormality detection on 2x / 0.5x demand perturbations (target: recall >= 0.9 at precision >= 0.9).

Time: every instance's mission (the deadline experiment's instance: static scenario, 20 % of the
hotspots with 2x or 0.5x demand) is flown with ``ain`` without the in-flight belief and with it
(Kalman filtering, demand known, no replanning: the same route), ``--repeat`` times each, alternating;
the added time per hotspot is (fastest with - fastest without) / hotspots observed (the fastest run is
the least disturbed by other processes). The kernel alone (``InFlightFilter.observe``, best of 5 x 5000
calls) is timed too. Detection: the filtered missions with hidden demand and
replanning on abnormality, flags pooled over the instances, against the perturbed hotspots.

    python benchmarks/filtering.py [--model MODEL] [--instances 10] [--n 100] [--repeat 5]
    python benchmarks/filtering.py --fleet 3 --n 50 [--model MODEL] [--instances 5] [--factor 0.8]

``--fleet K``: fleet missions in flight instead (docs/fleet.md): the same instances flown by K UAVs at
the depot, deadline T = ``--factor`` x the fleet optimizer's makespan on the true instance (0: none); full
knowledge (the fleet optimizer on the truth, each UAV's route cut to T on its belief, demand known, no
replanning) against hidden demand filtered (re-allocation on surprise; for ``fleet-ain`` also with the
observing UAV replanning alone) and open loop, for ``fleet-ain`` and ``fleet-optimizer``: data
delivered before T, deadlines met, makespan; then the time the fleet's
in-flight belief adds per observed hotspot (``fleet-ain``'s plan made once, demand known, no
replanning, fastest of 4 x ``--repeat`` missions with and without).

Without ``--model`` a world model is trained first (5000 demonstrations, seed 0) into a temporary folder.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time

import numpy as np

from uavai.experiments.deadline import DeadlineConfig, deadline_instance
from uavai.learning.filtering import InFlightFilter, model_obs_noise, model_threshold
from uavai.learning.model_io import load_model
from uavai.mission.belief import InFlight
from uavai.mission.simulator import simulate_mission
from uavai.planners import make_planner


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=None)
    ap.add_argument("--instances", type=int, default=10)
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--fleet", type=int, default=None, metavar="K")
    ap.add_argument("--factor", type=float, default=0.8)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = args.model
        if path is None:
            from uavai.learning.training import train_model

            path = os.path.join(tmp, "model.npz")
            train_model(path, 5000, 0, progress=False)
        bundle = load_model(path)
        if args.fleet is not None:
            fleet_main(args, bundle)
            return
        th, noise = model_threshold(bundle), model_obs_noise(bundle)
        cfg = DeadlineConfig(hotspots=(args.n,), instances=args.instances)
        added, tp, flagged, perturbed = [], 0, 0, 0
        for i in range(args.instances):
            sc, factor, _, seed = deadline_instance(cfg, args.n, i)
            planner = make_planner("ain", bundle, seed=seed)
            simulate_mission(sc, planner)                          # warm-up
            plain, filt = [], []
            obs = 0
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                simulate_mission(sc, planner)
                plain.append(time.perf_counter() - t0)
                inf = InFlight(bundle.world, threshold=th, obs_noise=noise, replan="never")
                t0 = time.perf_counter()
                res = simulate_mission(sc, planner, inflight=inf)
                filt.append(time.perf_counter() - t0)
                obs = len(res.observations)
            added.append((min(filt) - min(plain)) * 1e3 / max(obs, 1))
            inf = InFlight(bundle.world, threshold=th, obs_noise=noise, hidden_demand=True)
            res = simulate_mission(sc, make_planner("ain", bundle, seed=seed), inflight=inf)
            truth = {h for h, f in zip(sc.ids, factor, strict=True) if f != 1.0}
            seen = {o.hotspot for o in res.observations}
            flags = set(res.abnormalities)
            tp += len(flags & truth)
            flagged += len(flags)
            perturbed += len(truth & seen)
        f = InFlightFilter(bundle.world, threshold=th, obs_noise=noise)
        m, c = bundle.world.letter_mean[1], bundle.world.letter_cov[1]
        for _ in range(100):
            f.observe("h", m, c, 30.0, 50.0, 200.0)
        k, best = 5000, []
        for _ in range(5):
            t0 = time.perf_counter()
            for _ in range(k):
                f.observe("h", m, c, 30.0, 50.0, 200.0)
            best.append((time.perf_counter() - t0) * 1e3 / k)
        kernel_ms = min(best)
    load = os.getloadavg()[0]
    print(f"N = {args.n}, {args.instances} instances, {args.repeat} repeats, load average {load:.1f}")
    print("| measure | value | target |")
    print("|---|---:|---|")
    print(f"| added per observed hotspot, mission (ms), median over instances | {np.median(added):.4f} "
          "| <= 0.05 |")
    print(f"| same, worst instance (ms) | {max(added):.4f} | |")
    print(f"| filter event alone, InFlightFilter.observe (ms) | {kernel_ms:.4f} | |")
    print(f"| abnormality precision | {tp / max(flagged, 1):.3f} ({tp}/{flagged}) | >= 0.9 |")
    print(f"| abnormality recall | {tp / max(perturbed, 1):.3f} ({tp}/{perturbed}) | >= 0.9 |")


class _FixedPlan:
    """A fleet planner whose ``plan_fleet`` returns the plan it made once: the cost measure times the
    mission, not the planning (about 100 ms at N = 50, far more than the filter's part)."""

    def __init__(self, planner, scenario, depots) -> None:
        self.planner, self.routes = planner, planner.plan_fleet(scenario, depots)
        self.name = planner.name

    def plan_fleet(self, scenario, depots):
        return self.routes

    def assign(self, *args, **kwargs):
        return self.planner.assign(*args, **kwargs)

    def replan(self, *args):
        return self.planner.replan(*args)


def fleet_main(args: argparse.Namespace, bundle) -> None:
    """``--fleet K``: the fleet in flight (module docstring)."""
    from uavai.mission.belief import data_before_s
    from uavai.mission.fleet import simulate_fleet
    from uavai.mission.simulator import MissionParams
    from uavai.network.fleet import Fleet
    from uavai.planners.fleet import make_fleet_planner
    from uavai.routing import FleetProblem, solve_fleet

    k, n = args.fleet, args.n
    cfg = DeadlineConfig(hotspots=(n,), instances=args.instances)
    runs = [("full knowledge: fleet optimizer", "optimizer", dict(hidden_demand=False, replan="never")),
            ("fleet-optimizer, hidden demand, filtered (re-allocation at every hotspot)", "optimizer",
             dict(hidden_demand=True, replan="every")),
            ("fleet-optimizer, hidden demand, open loop", "optimizer",
             dict(hidden_demand=True, filtering=False)),
            ("fleet-ain, hidden demand, filtered (re-allocation on abnormality)", "ain",
             dict(hidden_demand=True, replan="abnormal")),
            ("fleet-ain, hidden demand, filtered, the observing UAV replans alone (no re-allocation)", "ain",
             dict(hidden_demand=True, replan="abnormal", reallocate=False)),
            ("fleet-ain, hidden demand, open loop", "ain", dict(hidden_demand=True, filtering=False))]
    rows: dict[str, list[dict]] = {name: [] for name, _, _ in runs}
    added, tp, flagged, perturbed = [], 0, 0, 0
    for i in range(args.instances):
        sc, factor, _, seed = deadline_instance(cfg, n, i)
        fleet = Fleet.shared(sc.depot, k)
        best = solve_fleet(FleetProblem.from_scenario(sc, fleet), "default").metrics.makespan_s
        deadline = args.factor * best if args.factor > 0 else None        # --factor 0: no deadline
        params = MissionParams(deadline_s=deadline)
        truth = {h for h, f in zip(sc.ids, factor, strict=True) if f != 1.0}
        full = None
        for name, method, kw in runs:
            kw = dict(kw)
            alone = not kw.pop("reallocate", True)
            inf = InFlight.from_model(bundle, **kw)
            t0 = time.perf_counter()
            r = simulate_fleet(sc, fleet, make_fleet_planner(method, bundle, seed=seed), params=params,
                               inflight=inf, reallocate=not alone)
            wall = time.perf_counter() - t0
            data = sum(data_before_s(u, math.inf if deadline is None else deadline) for u in r.uavs)
            full = data if full is None else full
            late = 0.0 if deadline is None else max(0.0, r.makespan_s - deadline)
            rows[name].append({"data": data, "share": data / full, "met": r.deadline_met is not False,
                               "late": late, "makespan": r.makespan_s, "served": len(r.served), "wall": wall,
                               "realloc": r.reallocations})
            if kw.get("filtering", True) and kw["hidden_demand"] and not alone:
                seen = {o.hotspot for u in r.uavs for o in u.observations}
                flags = set(r.abnormalities)
                tp += len(flags & truth)
                flagged += len(flags)
                perturbed += len(truth & seen)
        planner = _FixedPlan(make_fleet_planner("ain", bundle, seed=seed), sc, fleet.depots)
        simulate_fleet(sc, fleet, planner)                            # warm-up
        plain, filt, obs = [], [], 1
        for _ in range(4 * args.repeat):
            t0 = time.perf_counter()
            simulate_fleet(sc, fleet, planner)
            plain.append(time.perf_counter() - t0)
            inf = InFlight.from_model(bundle, replan="never")
            t0 = time.perf_counter()
            r = simulate_fleet(sc, fleet, planner, inflight=inf)
            filt.append(time.perf_counter() - t0)
            obs = max(1, len(r.observations))
        added.append((min(filt) - min(plain)) * 1e3 / obs)
    load = os.getloadavg()
    print(f"N = {n}, K = {k}, {args.instances} instances, T = {args.factor:g} x the fleet optimizer's "
          f"makespan on the true instance, load average {load[0]:.1f} {load[1]:.1f} {load[2]:.1f}")
    print("| fleet | data before T (Mbit), mean | % of full knowledge, mean (min) | deadline met | "
          "latest return after T (s) | makespan (s), mean | served | re-allocations | wall (s), median |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name, _, _ in runs:
        rs = rows[name]
        share = [x["share"] for x in rs]
        print(f"| {name} | {np.mean([x['data'] for x in rs]):,.0f} | {100 * np.mean(share):.1f} % "
              f"({100 * min(share):.1f} %) | {sum(x['met'] for x in rs)}/{len(rs)} | "
              f"{max(x['late'] for x in rs):.0f} | {np.mean([x['makespan'] for x in rs]):,.0f} | "
              f"{np.mean([x['served'] for x in rs]):.1f} | {np.mean([x['realloc'] for x in rs]):.1f} | "
              f"{np.median([x['wall'] for x in rs]):.2f} |")
    print(f"abnormality precision {tp / max(flagged, 1):.3f} ({tp}/{flagged}), recall "
          f"{tp / max(perturbed, 1):.3f} ({tp}/{perturbed}) (filtered hidden-demand fleets, pooled)")
    print(f"time the in-flight belief adds per observed hotspot (fleet-ain, demand known, no replanning): "
          f"median {np.median(added):.4f} ms, worst instance {max(added):.4f} ms")


if __name__ == "__main__":
    main()
