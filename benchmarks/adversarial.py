"""Adversarial run (docs/limits.md): thousands of hostile inputs, counted by what went wrong.

Not part of CI (it takes minutes). Three parts:

1. in-process cases from the fuzz suite's generators (tests/fuzz/strategies.py), many more of them and
   freshly randomised (``--seed``): hostile scenario documents through solve/plan/mission, damaged
   model files through plan/mission, hostile command lines;
2. a sample of the same kinds of case as real subprocesses (``python -m uavai ...``), so that
   warnings or tracebacks of worker processes and of the interpreter itself are seen too;
3. ``kill -9`` of ``uavai reproduce`` at random moments of a run, half of them while its workers
   compute: processes of the killed command left after 5 s, and temporary files left in the folder
   after the next (completed) run.

Targets: 0 tracebacks, 0 hangs, 0 stray warnings, 0 silent wrong, 0 non-finite; 0 processes left,
0 temporary files.

    PYTHONPATH=src python benchmarks/adversarial.py --cases 1500 --subprocess 60 --kills 8
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "fuzz"))
SRC = str(ROOT / "src")

from fuzz_harness import Outcome, apply, base_document, dumps, plain, problems, run_case  # noqa: E402
from hypothesis import HealthCheck, Phase, given, seed, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from strategies import (  # noqa: E402
    CLI_COMMANDS,
    MODEL_COMMANDS,
    MODEL_DAMAGE,
    MUTATIONS,
    SCENARIO_COMMAND,
    cli_argv,
    damage_model,
)

COUNTS: collections.Counter = collections.Counter()
EXAMPLES: dict[str, list] = collections.defaultdict(list)


def record(kind: str, found: list[str], detail) -> None:
    COUNTS[f"{kind}: inputs"] += 1
    COUNTS["inputs"] += 1
    for f in set(found):
        COUNTS[f] += 1
        if len(EXAMPLES[f]) < 5:
            EXAMPLES[f].append(detail)


def make_model(folder: Path) -> Path:
    import numpy as np

    from uavai.learning.demonstrations import make_demonstrations
    from uavai.learning.model_io import save_model
    from uavai.learning.qlearning import train_qtable
    from uavai.learning.world_model import learn_world_model

    demos = make_demonstrations(200, 5, workers=1, progress=False)
    world = learn_world_model(demos)
    qtable = train_qtable(demos.words, np.random.default_rng(0), letters=world.letters)
    path = folder / "model.npz"
    save_model(path, world, extra={"qtable": qtable.to_arrays()})
    return path


def in_process(folder: Path, model: Path, cases: int, root_seed: int) -> None:
    base = base_document()
    opts = settings(max_examples=cases, deadline=None, database=None, derandomize=False,
                    phases=[Phase.generate], suppress_health_check=list(HealthCheck))
    doc_file, bad = folder / "case.json", folder / "bad.npz"
    plain_file = folder / "plain.json"
    plain_file.write_text(dumps(base), encoding="utf-8")
    (folder / "adir").mkdir(exist_ok=True)

    @seed(root_seed)
    @opts
    @given(mutations=MUTATIONS, command=SCENARIO_COMMAND)
    def scenarios(mutations, command):
        doc = plain(base)
        for m in mutations:
            apply(doc, m)
        doc_file.write_text(dumps(doc), encoding="utf-8", errors="surrogatepass")
        argv = [a.replace("{s}", str(doc_file)).replace("{m}", str(model)) for a in command]
        o = run_case(argv)
        record("scenario", problems(o, plain(doc), "--json" in argv, argv[0] == "mission"), (mutations, argv,
                                                                                            o.err[:200]))

    @seed(root_seed + 1)
    @settings(opts, max_examples=max(1, cases // 3))
    @given(damage=MODEL_DAMAGE, command=st.sampled_from(MODEL_COMMANDS))
    def models(damage, command):
        damage_model(str(model), str(bad), damage)
        argv = [a.replace("{s}", str(plain_file)).replace("{m}", str(bad)) for a in command]
        o = run_case(argv)
        record("model", problems(o, base, True, argv[0] == "mission"), (damage, argv, o.err[:200]))

    @seed(root_seed + 2)
    @settings(opts, max_examples=max(1, cases // 3))
    @given(case=CLI_COMMANDS)
    def command_lines(case):
        subst = {"{dir}": str(folder / "adir"), "{missing}": str(folder / "missing.json"),
                 "{s}": str(plain_file), "{m}": str(model)}
        argv = cli_argv(case, subst)
        o = run_case(argv)
        record("cli", problems(o, base if argv[0] == "solve" else None, False), (argv, o.err[:200]))
        if not Path("/dev/null").is_char_device():
            COUNTS["device replaced"] += 1

    scenarios()
    models()
    command_lines()


def as_subprocess(folder: Path, model: Path, n: int, rng: random.Random) -> None:
    """``n`` cases as real processes: the same hostile documents, models and options."""
    base = base_document()
    env = {**os.environ, "PYTHONPATH": SRC}
    from strategies import SCENARIO_COMMANDS

    hostile = [("param", "channel", "power_w", "1e308"), ("param", "uav", "speed_mps", "1e-320"),
               ("param", "channel", "carrier_hz", "1e300"), ("user", 0, 0, "demand_mbit", "1e308"),
               ("hotspot", 0, "id", '"\\udc00"'), ("param", "channel", "rb_hz", "1e12"),
               ("param", "channel", "power_w", "1e-30"), ("param", "params", "width_m", "1e8"),
               ("event", "appear", "new1", [("cx", "1e300")]), ("param", "uav", "altitude_m", "1e6")]
    for k in range(n):
        doc = plain(base)
        muts = rng.sample(hostile, rng.randint(0, 2))
        for m in muts:
            apply(doc, m)
        path = folder / f"sub{k}.json"
        path.write_text(dumps(doc), encoding="utf-8", errors="surrogatepass")
        command = rng.choice(SCENARIO_COMMANDS)
        argv = [a.replace("{s}", str(path)).replace("{m}", str(model)) for a in command]
        start = time.monotonic()
        try:
            r = subprocess.run([sys.executable, "-m", "uavai", *argv], capture_output=True, text=True,
                               env=env, cwd=folder,
                               timeout=120, errors="backslashreplace")
            o = Outcome(r.returncode, r.stdout, r.stderr, argv=argv)
        except subprocess.TimeoutExpired:
            o = Outcome(None, "", "", hung=True)
        COUNTS["subprocess seconds"] += round(time.monotonic() - start)
        found = problems(o, plain(doc), "--json" in argv, argv[0] == "mission")
        record("subprocess", found, (muts, argv, o.err[:300]))


def descendants(pid: int) -> set[int]:
    """Every live process below ``pid`` (children, grandchildren, ...), from /proc."""
    parent: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                text = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            fields = text[text.rindex(")") + 2:].split()
            if fields[0] != "Z":
                parent[int(entry)] = int(fields[1])
    out, todo = set(), [pid]
    while todo:
        p = todo.pop()
        for child, par in parent.items():
            if par == p and child not in out:
                out.add(child)
                todo.append(child)
    return out


def alive(pids: set[int]) -> set[int]:
    left = set()
    for pid in pids:
        try:
            text = Path(f"/proc/{pid}/stat").read_text()
        except OSError:
            continue
        if text[text.rindex(")") + 2:].split()[0] != "Z":
            left.add(pid)
    return left


def _timed_run(argv: list[str], env: dict[str, str]) -> float:
    """Seconds of one uninterrupted run of ``argv`` (its output thrown away)."""
    start = time.monotonic()
    subprocess.run(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=1800,
                   check=False)
    return time.monotonic() - start


def kills(folder: Path, n: int, rng: random.Random) -> None:
    """kill -9 ``uavai reproduce`` ``n`` times at random moments, resuming each time; then finish.

    Even kills land at a random moment of a run (0.3 s to 90 % of the length of an uninterrupted run
    with the model cached, measured first in a folder of its own), odd ones a random 0-2 s after the
    run's worker processes appear: so that the kills fall inside the run, and half of them while
    its workers compute (a resumed run is shorter; a kill after its end is counted, not made)."""
    out, cache = folder / "repro", folder / "cache"
    base = [sys.executable, "-m", "uavai", "reproduce", "--quick", "--workers", "2", "--cache", str(cache),
            "--no-progress"]
    argv = [*base, "--out", str(out)]
    env = {**os.environ, "PYTHONPATH": SRC}
    _timed_run([*base, "--out", str(folder / "repro-untimed")], env)           # trains and caches the model
    length = _timed_run([*base, "--out", str(folder / "repro-timed")], env)   # a run with the model cached
    COUNTS["kill: uninterrupted run (s)"] = round(length, 1)
    for k in range(n):
        proc = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        after_workers = k % 2 == 1
        at = rng.uniform(0.0, 2.0) if after_workers else rng.uniform(0.3, max(0.3, 0.9 * length))
        seen: set[int] = set()
        started = time.monotonic()
        deadline = None if after_workers else started + at
        while proc.poll() is None:
            seen |= descendants(proc.pid)
            now = time.monotonic()
            if deadline is None and seen:
                deadline = now + at
            if deadline is not None and now >= deadline:
                break
            time.sleep(0.05)
        at = time.monotonic() - started
        if proc.poll() is not None:
            COUNTS["kill: run ended before the kill"] += 1
            continue
        seen |= descendants(proc.pid)
        busy = alive(seen)                  # workers running at the moment of the kill
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        time.sleep(5.0)
        left = alive(seen)
        COUNTS["kill: kills"] += 1
        COUNTS["kill: kills with workers alive"] += int(bool(busy))
        COUNTS["kill: workers seen"] += len(seen)
        COUNTS["kill: processes left after 5 s"] += len(left)
        for pid in left:
            os.kill(pid, signal.SIGKILL)
        if left and len(EXAMPLES["kill"]) < 5:
            EXAMPLES["kill"].append((k, at, sorted(left)))
        tmp_before = sorted(p.name for p in out.glob(".*.tmp")) if out.exists() else []
        COUNTS["kill: temporary files right after the kill"] += len(tmp_before)
    # a temporary file as a run killed while writing a figure leaves it (its pid no longer runs)
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    out.mkdir(parents=True, exist_ok=True)
    (out / f".trajectories.png.{dead.pid}.k1ll3d.tmp").write_bytes(b"half a figure")
    COUNTS["kill: planted stale temporary files"] = 1
    r = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=1800)
    COUNTS["kill: final run exit status"] = r.returncode
    COUNTS["kill: temporary files after the next run"] = len(list(out.glob(".*.tmp")))
    rows = (out / "results.csv").read_text(encoding="utf-8").splitlines()
    COUNTS["kill: results rows (header included)"] = len(rows)
    COUNTS["kill: duplicate rows"] = len(rows) - len(set(rows))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=1500,
                    help="scenario cases; model and CLI cases are a third each")
    ap.add_argument("--subprocess", type=int, default=60)
    ap.add_argument("--kills", type=int, default=8)
    ap.add_argument("--seed", type=int, default=int(time.time()))
    args = ap.parse_args()
    rng = random.Random(args.seed)
    start = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="uavai-adversarial-") as tmp:
        folder = Path(tmp)
        model = make_model(folder)
        in_process(folder, model, args.cases, args.seed)
        as_subprocess(folder, model, args.subprocess, rng)
        if args.kills:
            kills(folder, args.kills, rng)
    load = os.getloadavg()
    print(f"adversarial run, seed {args.seed}, {time.monotonic() - start:.0f} s, load {load[0]:.1f}")
    classes = ("traceback", "hang", "warning", "exit", "non-finite", "silent-wrong")
    for key in sorted(COUNTS):
        if key not in classes:
            print(f"  {key:45s} {COUNTS[key]}")
    for kind in classes:
        print(f"  {kind:45s} {COUNTS.get(kind, 0)}")
    for kind, cases in EXAMPLES.items():
        print(f"examples of {kind}:")
        for c in cases:
            print("   ", json.dumps(c, default=str)[:400])


if __name__ == "__main__":
    main()
