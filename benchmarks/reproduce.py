"""Time `uavai reproduce` end to end (targets in docs/reproduce.md: --quick <= 60 s, full <= 10 min on
2 cores).

Runs into a temporary folder with a fresh model cache (and, with --cold, a fresh numba cache, as on a
fresh clone), then prints the wall time and the report's time per stage.

    python benchmarks/reproduce.py            # --quick
    python benchmarks/reproduce.py --full     # the paper's configuration
    python benchmarks/reproduce.py --cold     # also recompile every numba function
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="the paper's configuration instead of --quick")
    ap.add_argument("--cold", action="store_true", help="empty numba cache (a fresh clone)")
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ)
        if args.cold:
            env["NUMBA_CACHE_DIR"] = str(Path(tmp) / "numba")
        cmd = [sys.executable, "-m", "uavai.cli", "reproduce", "--out", str(Path(tmp) / "out"),
               "--cache", str(Path(tmp) / "cache"), "--no-progress"]
        if not args.full:
            cmd.append("--quick")
        if args.workers:
            cmd += ["--workers", str(args.workers)]
        start = time.perf_counter()
        subprocess.run(cmd, check=True, env=env)
        wall = time.perf_counter() - start
        head = (Path(tmp) / "out" / "report.md").read_text(encoding="utf-8").splitlines()[2]
    stages = re.search(r"in \d+ s \((.*?)\) with (\d+) worker", head)
    what = ("(full)" if args.full else "--quick") + (" (cold numba cache)" if args.cold else "")
    print(f"uavai reproduce {what}: {wall:.1f} s wall, {os.cpu_count()} cpus")
    if stages:
        print(f"  stages: {stages.group(1)}; {stages.group(2)} worker(s)")


if __name__ == "__main__":
    main()
