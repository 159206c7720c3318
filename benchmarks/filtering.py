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

Without ``--model`` a world model is trained first (5000 demonstrations, seed 0) into a temporary folder.
"""

from __future__ import annotations

import argparse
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
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = args.model
        if path is None:
            from uavai.learning.training import train_model

            path = os.path.join(tmp, "model.npz")
            train_model(path, 5000, 0, progress=False)
        bundle = load_model(path)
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


if __name__ == "__main__":
    main()
