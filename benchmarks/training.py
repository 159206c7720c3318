"""Benchmark: M = 5000 demonstrations solved and the world model learned (target <= 10 s on 2 cores).

    python benchmarks/training.py [--examples 5000] [--workers 1 2] [--repeat 3]

Prints, per worker count, the median wall time of solving the demonstrations (no cache), of learning
the world model, of saving and loading the model file, and checks that every worker count gives the
same demonstrations.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import tempfile
import time

import numpy as np

from uavai.learning.demonstrations import make_demonstrations
from uavai.learning.model_io import load_model, save_model
from uavai.learning.world_model import learn_world_model


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--examples", type=int, default=5000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    stamp = datetime.datetime.now().strftime("%Y-%m-%d %H:%M")
    print(f"<!-- {stamp}, {platform.node()} ({os.cpu_count()} cores, shared); M = {args.examples} -->")
    print("| workers | demonstrations s | world model s | save s | load s | total s |")
    print("|---:|---:|---:|---:|---:|---:|")
    first = None
    for workers in args.workers:
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            demos = make_demonstrations(args.examples, args.seed, workers=workers, progress=False)
            t1 = time.perf_counter()
            world = learn_world_model(demos)
            t2 = time.perf_counter()
            with tempfile.TemporaryDirectory() as tmp:
                path = os.path.join(tmp, "model.npz")
                save_model(path, world)
                t3 = time.perf_counter()
                load_model(path)
                t4 = time.perf_counter()
            times.append((t1 - t0, t2 - t1, t3 - t2, t4 - t3, t2 - t0))
            if first is None:
                first = demos
            elif not np.array_equal(first.routes, demos.routes):
                raise SystemExit(f"workers={workers}: demonstrations differ from the first run")
        med = np.median(np.array(times), axis=0)
        print(f"| {workers} | {med[0]:.2f} | {med[1]:.2f} | {med[2]:.3f} | {med[3]:.3f} | {med[4]:.2f} |")


if __name__ == "__main__":
    main()
