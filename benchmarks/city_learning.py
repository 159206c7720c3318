"""Learning in the city: do the learned edge times help the planners that use them? (docs/world_model.md,
"Learning in the city"; :mod:`uavai.experiments.city_learning` says what each method is.)

Run: ``python benchmarks/city_learning.py [--zones 40] [--examples 2000] [--sizes 10,20] [--instances 20]
[--seed 0]``. Never part of the test suite. Prints the mean completion time of each method over the
oracle's, how the learned edges differ from straight lines, and the paired comparisons (Wilcoxon).
"""

from __future__ import annotations

import argparse
import os
import time

from uavai.experiments.city_learning import (
    CityLearningConfig,
    edge_figures,
    report,
    run_city_learning,
    train_city_models,
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--zones", type=int, default=40)
    ap.add_argument("--examples", type=int, default=2000)
    ap.add_argument("--sizes", default="10,20")
    ap.add_argument("--instances", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    sizes = tuple(int(x) for x in a.sizes.split(","))
    cfg = CityLearningConfig(a.zones, a.examples, sizes, a.instances, a.seed)
    print(f"load {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; {cfg}")
    t = time.process_time()
    models = train_city_models(cfg)
    print(f"models trained in {time.process_time() - t:.0f} s CPU")
    t = time.process_time()
    rows = run_city_learning(cfg, models)
    print(f"{len(rows)} missions flown in {time.process_time() - t:.0f} s CPU\n")
    print(report(rows, edge_figures(models["city"], cfg)))


if __name__ == "__main__":
    main()
