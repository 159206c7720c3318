"""The dynamic-mission experiment (:mod:`uavai.experiments.dynamic`) from the command line: prints the
Markdown table and optionally writes the figure and the rows (CSV).

    python benchmarks/dynamic.py --model MODEL [--n 20 50 100] [--instances 10] [--workers 2]
        [--figure docs/figures/dynamic_missions.png] [--csv rows.csv]

Until ``uavai reproduce`` runs it, this is how the table of docs/mission.md is made.
"""

from __future__ import annotations

import argparse
import csv
import io
import time
from concurrent.futures import ProcessPoolExecutor

from uavai.experiments.dynamic import COLUMNS, DynamicConfig, dynamic_table, run_dynamic, save_dynamic_figure
from uavai.fileio import atomic_write


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", required=True)
    ap.add_argument("--n", type=int, nargs="+", default=[20, 50, 100])
    ap.add_argument("--instances", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--methods", nargs="+", default=["optimizer", "ain", "ain-paper", "ql"])
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--figure", default=None)
    ap.add_argument("--csv", default=None)
    args = ap.parse_args()
    config = DynamicConfig(hotspots=tuple(args.n), instances=args.instances, seed=args.seed,
                           methods=tuple(args.methods))
    t0 = time.perf_counter()
    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as pool:
            rows = run_dynamic(config, args.model, executor=pool)
    else:
        rows = run_dynamic(config, args.model)
    print(f"# dynamic missions: {config.to_dict()} ({time.perf_counter() - t0:.1f} s, "
          f"{args.workers} worker(s), {time.strftime('%Y-%m-%d')})\n")
    print(dynamic_table(rows))
    if args.figure:
        save_dynamic_figure(rows, args.figure)
    if args.csv:
        buf = io.StringIO()
        out = csv.DictWriter(buf, fieldnames=COLUMNS)
        out.writeheader()
        out.writerows(rows)
        with atomic_write(args.csv, "w", encoding="utf-8", newline="") as fh:
            fh.write(buf.getvalue())


if __name__ == "__main__":
    main()
