"""Pi conditioned on the time left (paper §2, Pr(C(e+1) | C(e), tau); docs/world_model.md): the paper's
AIn with the global Pi against the same planner drawing its probable words from Pi split into time-left
bins, on the static test instances (the paper's world), paired by instance.

    python benchmarks/pi_time.py [--bins 4] [--instances 20] [--examples 5000]

Prints, per N, the mean completion time of each variant over the optimizer's, the paired difference
with its Wilcoxon p-value, and how often the two plan the same tour (up to reversal).
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np
from scipy.stats import wilcoxon

from uavai.experiments.ablation import same_tour
from uavai.experiments.runner import ExperimentConfig, instance_scenario, instance_seeds
from uavai.learning.model_io import load_model
from uavai.learning.training import train_model
from uavai.planners import make_planner
from uavai.routing import Problem, route_metrics, solve


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bins", type=int, default=4)
    ap.add_argument("--instances", type=int, default=20)
    ap.add_argument("--examples", type=int, default=5000)
    ap.add_argument("--hotspots", default="20,50,100")
    args = ap.parse_args()
    ns = tuple(int(x) for x in args.hotspots.split(","))
    out = tempfile.mkdtemp(prefix="uavai-pi-time-")
    train_model(f"{out}/m.npz", args.examples, 0, workers=1, progress=False, cache_dir=out, ql=False)
    bundle = load_model(f"{out}/m.npz")
    config = ExperimentConfig(hotspots=ns, instances=args.instances)
    c0 = time.process_time()
    print(f"| N | global Pi: time / optimizer's | Pi in {args.bins} time-left bins | paired difference (%) "
          "| Wilcoxon p | same tour |")
    print("|---:|---:|---:|---:|---:|---:|")
    for n in ns:
        a, b, same = [], [], 0
        for i in range(args.instances):
            scen = instance_scenario(config, n, i)
            _, seed = instance_seeds(config.seed, n, i)
            problem = Problem.from_scenario(scen)
            opt = solve(problem, "default", seed=seed).metrics.completion_time_s
            r1 = make_planner("ain-paper", bundle, seed=seed).plan(scen)
            r2 = make_planner("ain-paper", bundle, seed=seed, pi_bins=args.bins).plan(scen)
            a.append(route_metrics(problem, r1).completion_time_s / opt)
            b.append(route_metrics(problem, r2).completion_time_s / opt)
            same += same_tour(r1, r2)
        d = 100 * (np.array(b) - np.array(a))
        nz = d[np.abs(d) > 1e-12]
        p = wilcoxon(nz).pvalue if len(nz) >= 2 else float("nan")
        print(f"| {n} | {np.mean(a):.4f} | {np.mean(b):.4f} | {d.mean():+.2f} | {p:.2g} | "
              f"{same}/{args.instances} |")
    print(f"\n{time.process_time() - c0:.1f} s CPU (plans and reference solves)")


if __name__ == "__main__":
    main()
