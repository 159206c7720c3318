"""Modified Q-learning (docs/model.md §5) and planner ``ql``: training time and quality, planning time and
flight-distance ratio.

1. Training on M demonstrations (default 5000, seed 0; solved once, cached in a temporary folder):
   wall time of ``train_qtable`` (first call in the process, which loads or compiles the numba kernel,
   then the median of 5 more), the match share of the last 10 % of episodes, and how many training
   words the greedy policy reproduces (either orientation), for each orientation and 1, 3, 10 epochs.
2. Planning, N in {10, 20, ..., 100}, ``--instances`` test-map instances each (docs/model.md §6 seeds): median
   and p90 of the flight-distance ratio of ``ql`` and ``ain-paper`` to the ``default`` optimizer's route
   (a ratio > 1 is longer), and the ``ql`` plan time (whole plan) and one online insertion time (the
   first hotspot inserted by ``replan`` into the remaining route from the first hotspot).

    python benchmarks/qlearning.py [--examples 5000] [--instances 20] [--no-plan]

Prints Markdown tables. Timings are single-threaded, on whatever machine runs it.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time

import numpy as np

from uavai.learning.demonstrations import make_demonstrations
from uavai.learning.qlearning import QLearningParams, qlearning_generator, train_qtable
from uavai.learning.world_model import learn_world_model
from uavai.network.scenario import random_scenario
from uavai.planners.ain_paper import AInPaperPlanner
from uavai.planners.ql import QLPlanner
from uavai.routing import Problem, route_metrics, solve


def training_table(demos, world) -> None:
    print("| orientation | epochs | first call (ms) | median of 5 (ms) | match share, last 10 % | "
          "greedy reproduces |")
    print("|---|---:|---:|---:|---:|---:|")
    first_call = True
    for orientation in ("both", "canonical"):
        for epochs in (1, 3, 10):
            params = QLearningParams(epochs=epochs, orientation=orientation)
            t0 = time.perf_counter()
            table = train_qtable(demos.words, qlearning_generator(0), params, letters=world.letters)
            first = 1e3 * (time.perf_counter() - t0)
            runs = []
            for _ in range(5):
                t0 = time.perf_counter()
                train_qtable(demos.words, qlearning_generator(0), params, letters=world.letters)
                runs.append(1e3 * (time.perf_counter() - t0))
            tail = table.curve[-max(1, len(table.curve) // 10):, 2].mean()
            greedy = np.mean([table.greedy_word(sorted(w)) in (w, w[::-1]) for w in demos.words])
            note = " (compile/load)" if first_call else ""
            first_call = False
            print(f"| {orientation} | {epochs} | {first:.1f}{note} | {np.median(runs):.1f} | "
                  f"{100 * tail:.1f} % | {100 * greedy:.1f} % |")


def planning_table(world, qtable, instances: int) -> None:
    from uavai.experiments.runner import instance_seeds

    print("| N | ql ratio p50 | ql ratio p90 | ain-paper ratio p50 | ain-paper ratio p90 | ql plan p50 (ms) |"
          " ql plan p90 (ms) | ql insertion p50 (ms) |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    # warm-up (imports, numba, rapidfuzz)
    warm = random_scenario(20, 1)
    QLPlanner(world, qtable).plan(warm)
    for n in range(10, 101, 10):
        ql_r, ain_r, plan_ms, ins_ms = [], [], [], []
        for i in range(instances):
            s_seed, p_seed = instance_seeds(0, n, i)
            scenario = random_scenario(n, s_seed)
            problem = Problem.from_scenario(scenario)
            best = solve(problem, "default", seed=p_seed).metrics.distance_m
            ql = QLPlanner(world, qtable, seed=p_seed)
            t0 = time.perf_counter()
            route = ql.plan(scenario)
            plan_ms.append(1e3 * (time.perf_counter() - t0))
            ql_r.append(route_metrics(problem, route).distance_m / best)
            ain = AInPaperPlanner(world, seed=p_seed).plan(scenario)
            ain_r.append(route_metrics(problem, ain).distance_m / best)
            if len(route) >= 3:
                rest, added = route[2:], route[1:2]
                t0 = time.perf_counter()
                ql.replan(scenario, scenario.centres[route[0]], rest, added)
                ins_ms.append(1e3 * (time.perf_counter() - t0))
        q = np.percentile
        print(f"| {n} | {np.median(ql_r):.3f} | {q(ql_r, 90):.3f} | {np.median(ain_r):.3f} | "
              f"{q(ain_r, 90):.3f} | {np.median(plan_ms):.2f} | {q(plan_ms, 90):.2f} | "
              f"{np.median(ins_ms):.3f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--examples", type=int, default=5000)
    ap.add_argument("--instances", type=int, default=20)
    ap.add_argument("--no-plan", action="store_true", help="only the training table")
    args = ap.parse_args()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
          f"{time.strftime('%Y-%m-%d')}\n")
    with tempfile.TemporaryDirectory() as tmp:
        demos = make_demonstrations(args.examples, 0, cache_dir=tmp, progress=False)
    world = learn_world_model(demos)
    print(f"training on {demos.m} demonstrations (seed 0), {world.n_letters} letters with the depot\n")
    training_table(demos, world)
    if not args.no_plan:
        qtable = train_qtable(demos.words, qlearning_generator(0), letters=world.letters)
        print(f"\nplanning, {args.instances} instances per N, defaults (argmax insertion, T = 1, "
              "n_words = ain-paper's)\n")
        planning_table(world, qtable, args.instances)


if __name__ == "__main__":
    main()
