"""Build the kernels shipped with uavai (:mod:`uavai.shipped`) for this platform, or check them.

Run: ``python -m uavai.experiments.ship_kernels`` (build: about 1 min on 2 idle cores) or ``--check``
(exit status 1 when the shipped kernels are stale against the sources, or none are shipped for this
numba release, Python version and target). The build compiles every warm-up of :func:`warm_ups` (the
commands' kernels: ``uavai reproduce``'s, the solvers', the fleet's) in a fresh process with an empty
numba cache, ``NUMBA_CPU_NAME=generic`` and nothing shipped loaded, in one process (``--processes``
for more, :func:`uavai.jit.load_all`) with the hash seed fixed and the address space not randomised
(:func:`_run`'s ``steady``: the same bytes from the same sources); copies numba's cache files of the
package's kernels into ``src/uavai/_shipped_kernels/<tag>/`` with their manifest (:mod:`uavai.shipped`),
replacing that tag's folder and removing the other tags' folders whose sources are stale; then checks,
in another fresh process with an empty numba cache, that every warm-up loads without compiling.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from uavai import shipped

#: The command that rebuilds the shipped kernels (named by the freshness test).
REBUILD = "python -m uavai.experiments.ship_kernels"


def warm_ups() -> list[Any]:
    """Every warm-up whose kernels are shipped: ``uavai reproduce``'s (the full run's, which holds the
    quick run's), the Q-learning's training (a model trained: ``uavai train``, a reproduction without
    a cached model), the prize search from :data:`uavai.routing.prize.step.LARGE_FROM` hotspots on
    (a solve under a budget that binds), the two-opt solver's and ils's alpha-nearness candidates,
    ils's tour search on the two-level list (from :data:`uavai.routing.tsp.tour.TWO_LEVEL_FROM`
    nodes) and its crossover of three runs (:func:`uavai.routing.tsp.tour.default_crossover`)."""
    from uavai.experiments.reproduce import ReproduceConfig, kernel_warm_ups
    from uavai.jit import WarmUp
    from uavai.routing import warm_up

    return [*kernel_warm_ups(ReproduceConfig.full()),
            WarmUp("q-learning", _warm_qlearning, 1.2),
            WarmUp("large prize", _warm_large_prize, 12.0, ("ils",)),
            WarmUp("two-opt", lambda: warm_up("two-opt"), 1.0),
            WarmUp("alpha", lambda: warm_up("ils", candidates="alpha"), 2.0, ("ils",)),
            WarmUp("two-level", _warm_two_level, 12.0, ("ils",)),
            WarmUp("crossover", _warm_crossover, 6.0, ("ils",))]


def _warm_crossover() -> None:
    """ils's first tour from :data:`~uavai.routing.tsp.tour.CROSSOVER_FROM` points
    (:func:`~uavai.routing.tsp.tour.crossover_search`: the crossover's kernels, the Hilbert-curve and
    nearest-neighbour starts; a closed tour and a path with a fixed edge, as ``ils`` passes them),
    five kicks a run."""
    import numpy as np

    from uavai.routing.solvers.heuristics import ACCEPT
    from uavai.routing.tsp.tour import CROSSOVER_FROM, first_tour

    m = CROSSOVER_FROM + 1
    pts = np.random.default_rng(0).uniform(0.0, 1000.0, (m, 2))
    for fixed_edge in (None, (m - 1, 0)):
        first_tour(pts, kicks=5, stall=5, seed=0, accept=ACCEPT, lk=True, fixed_edge=fixed_edge)


def _warm_two_level() -> None:
    """ils's tour search on :data:`~uavai.routing.tsp.tour.TWO_LEVEL_FROM` points (the two-level list's
    kernels, as a solve of that many hotspots calls them: a closed tour and a path with both ends
    fixed), five kicks."""
    import numpy as np

    from uavai.routing.tsp.tour import TWO_LEVEL_FROM, reorder_points

    n = TWO_LEVEL_FROM
    pts = np.random.default_rng(0).uniform(0.0, 1000.0, (n + 2, 2))
    for has_start in (False, True):
        reorder_points(pts, np.arange(n), n, kicks=5, stall=5, seed=0, has_start=has_start, accept=0.3)


def _warm_qlearning() -> None:
    """Train a Q-table on two words (its kernel, as a model's training runs it)."""
    import numpy as np

    from uavai.learning.qlearning import train_qtable

    train_qtable([("1", "2"), ("2",)], np.random.default_rng(0))


def _warm_large_prize() -> None:
    """Solve :data:`~uavai.routing.prize.step.LARGE_FROM` hotspots under a budget that binds, a
    closed tour and an open path (the large-N prize search's kernels; about 1.5 s once compiled)."""
    import numpy as np

    from uavai.params import TSPWPParams
    from uavai.routing import Problem, solve
    from uavai.routing.prize.step import LARGE_FROM

    for start in (None, np.array([10.0, 10.0])):
        rng = np.random.default_rng(0)
        n = LARGE_FROM
        problem = Problem(np.full(2, 500.0), rng.uniform(0, 1000, (n, 2)), np.full(n, 50.0), np.ones(n),
                          weights=TSPWPParams(budget_s=500.0), start=start)
        solve(problem, "default", seed=0)


def _clean_env(cache: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_") or k in shipped.HARMLESS}
    env.update(NUMBA_CACHE_DIR=str(cache), UAVAI_KERNELS="compile")
    return env


def _compile(out: Path, processes: int | None) -> None:
    """(In the build's first process.) Compile every warm-up; write the kernels' source files and
    their folders in numba's cache to ``out`` (JSON)."""
    import importlib

    from numba.core import config
    from numba.core.caching import UserProvidedCacheLocator

    from uavai.jit import kernel_sources, load_all

    load_all(warm_ups(), processes)
    for name in _modules([str(p) for p in _kernel_files()]):    # those no warm-up imported: their
        importlib.import_module(name)                            # sources are watched all the same
    files = [f for f in kernel_sources() if Path(f).resolve().is_relative_to(shipped.PACKAGE)]
    folders = {f: os.path.join(config.CACHE_DIR, UserProvidedCacheLocator.get_suitable_cache_subpath(f))
               for f in files}
    out.write_text(json.dumps({"tag": shipped.tag(), "folders": folders}), encoding="utf-8")


def _modules(files: Sequence[str]) -> list[str]:
    names = []
    for f in files:
        rel = Path(f).resolve().relative_to(shipped.PACKAGE.parent).with_suffix("")
        names.append(".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts))
    return names


#: (The build's second process, ``python -c``: nothing of the package imported but the kernel modules.)
#: Import the modules named after the output file; write the package's source files then imported
#: (the kernel modules' import closure) to it.
_IMPORTS = """
import importlib, json, sys
from pathlib import Path
for name in sys.argv[3:]:
    importlib.import_module(name)
package = Path(sys.argv[2])
files = sorted({str(Path(m.__file__).resolve()) for m in list(sys.modules.values())
                if getattr(m, "__file__", None) and Path(m.__file__).resolve().is_relative_to(package)})
Path(sys.argv[1]).write_text(json.dumps(files), encoding="utf-8")
"""


def _read_index(path: Path) -> tuple[str, Any, dict]:
    """numba's cache index: (numba's version, the source stamp, key -> data file name)."""
    import pickle

    with open(path, "rb") as fh:
        version = pickle.load(fh)
        stamp, overloads = pickle.loads(fh.read())
    return version, stamp, overloads


def _run(args: list[str], env: dict[str, str], code: str | None = None, *, steady: bool = False) -> None:
    """Run this module (or ``code``) in a fresh interpreter. ``steady``: with Python's hash seed fixed
    and, where util-linux's ``setarch`` is there, the address space not randomised, so that two builds
    of the same sources write the same bytes for most kernels (numba names some symbols after
    addresses, and orders some of its work by hashes): a rebuild then changes in git only what moved."""
    command = ["-c", code] if code is not None else ["-m", "uavai.experiments.ship_kernels"]
    prefix: list[str] = []
    if steady:
        env = {**env, "PYTHONHASHSEED": "0"}
        setarch = shutil.which("setarch")
        if setarch is not None and sys.platform.startswith("linux"):
            prefix = [setarch, os.uname().machine, "-R"]
    done = subprocess.run([*prefix, sys.executable, *command, *args], env=env)
    if done.returncode != 0:
        raise SystemExit(f"error: {' '.join(args)} failed (exit {done.returncode})")


def build(processes: int | None = None) -> Path:
    """Build this platform's shipped kernels (module docstring); their folder."""
    import numba

    with tempfile.TemporaryDirectory(prefix="uavai-ship-") as tmp:
        work = Path(tmp)
        env = _clean_env(work / "numba")
        env["NUMBA_CPU_NAME"] = shipped.CPU_NAME
        env[shipped.VARIABLE] = "off"
        _run(["--compile-into", str(work / "compiled.json"), "--processes", str(processes or 1)], env,
             steady=True)
        compiled = json.loads((work / "compiled.json").read_text(encoding="utf-8"))
        files = sorted(compiled["folders"])
        _run([str(work / "imports.json"), str(shipped.PACKAGE), *_modules(files)],
             _clean_env(work / "unused"), _IMPORTS)
        closure = json.loads((work / "imports.json").read_text(encoding="utf-8"))
        tag = compiled["tag"]
        staging = shipped.FOLDER / f".{tag}.new"
        shutil.rmtree(staging, ignore_errors=True)
        magic: set[tuple] = set()
        signatures = kernels = 0
        for f in files:
            source = Path(f).resolve()
            into = staging / source.parent.relative_to(shipped.PACKAGE)
            into.mkdir(parents=True, exist_ok=True)
            for index in sorted(Path(compiled["folders"][f]).glob(f"{source.stem}.*.nbi")):
                version, _, overloads = _read_index(index)
                if version != numba.__version__:
                    raise SystemExit(f"error: {index}: written by numba {version}, not {numba.__version__}")
                magic.update(key[1] for key in overloads)
                shutil.copy2(index, into / index.name)
                for data in overloads.values():
                    shutil.copy2(index.parent / data, into / data)
                kernels += 1
                signatures += len(overloads)
        key = next(iter(magic)) if len(magic) == 1 else ()
        if key[1:] != (shipped.CPU_NAME, ""):
            raise SystemExit(f"error: the compiled kernels are keyed {sorted(magic)}, expected one key for "
                             f"CPU {shipped.CPU_NAME!r} without features")
        size = sum(p.stat().st_size for p in staging.rglob("*") if p.is_file())
        manifest = {"tag": tag, "numba": numba.__version__, "magic": list(key),
                    "kernels": kernels, "signatures": signatures, "bytes": size,
                    "kernel_modules": sorted(str(Path(f).resolve().relative_to(shipped.PACKAGE))
                                             for f in files),
                    "sources": {str(Path(f).relative_to(shipped.PACKAGE)): shipped.file_digest(Path(f))
                                for f in closure}}
        (staging / "manifest.json").write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n",
                                               encoding="utf-8")
        final = shipped.FOLDER / tag
        shutil.rmtree(final, ignore_errors=True)
        staging.rename(final)
        for other in shipped.FOLDER.iterdir():
            old = shipped.read_manifest(other) if other.is_dir() and other != final else None
            if old is not None and shipped.stale_sources(old):
                shutil.rmtree(other)
        verify = _clean_env(work / "verify")
        _run(["--verify"], verify)
    return final


def _verify() -> None:
    """(In a fresh process, empty numba cache.) Every warm-up loads from the shipped kernels: none
    compiles."""
    from numba.core import event

    reason = shipped.why_not()
    if reason is not None:
        raise SystemExit(f"error: the shipped kernels are not used here: {reason}")
    compiled: list[str] = []

    class Recorder(event.Listener):
        def on_start(self, ev: Any) -> None:
            py = getattr(ev.data.get("dispatcher"), "py_func", None)
            compiled.append(f"{getattr(py, '__module__', '?')}.{getattr(py, '__qualname__', '?')}")

        def on_end(self, ev: Any) -> None:
            pass

    event.register("numba:compile", Recorder())
    for w in warm_ups():
        w.run()
    own = [c for c in compiled if c.startswith("uavai.")]
    if own:
        raise SystemExit(f"error: {len(own)} kernel(s) compiled instead of loading: {', '.join(own[:5])}")


#: A line that makes a cached kernel (``@njit(cache=True ...)``).
_DEFINES_KERNELS = re.compile(r"^\s*@njit\(.*cache=True", re.M)


def _kernel_files() -> list[Path]:
    """The package's source files that make cached kernels."""
    return [p for p in sorted(shipped.PACKAGE.rglob("*.py"))
            if _DEFINES_KERNELS.search(p.read_text(encoding="utf-8"))]


def check() -> list[str]:
    """Why the shipped kernels do not serve this checkout (empty: they are fresh): stale sources, none
    for this numba release / Python / target, or a kernel module they do not hold."""
    folder = shipped.FOLDER / shipped.tag()
    manifest = shipped.read_manifest(folder)
    if manifest is None:
        return [f"no kernels shipped for {shipped.tag()}"]
    problems = [f"{rel} changed since the kernels were built" for rel in shipped.stale_sources(manifest)]
    held = set(manifest.get("kernel_modules", []))
    for path in _kernel_files():
        rel = str(path.relative_to(shipped.PACKAGE))
        if rel not in held:
            problems.append(f"{rel} defines kernels the shipped ones do not watch")
    return problems


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uavai.experiments.ship_kernels",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only check that the shipped kernels are fresh")
    ap.add_argument("--processes", type=int, default=None,
                    help="compiling processes (default: 1, the build that repeats its bytes best)")
    ap.add_argument("--compile-into", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--verify", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.compile_into:
        _compile(args.compile_into, args.processes)
    elif args.verify:
        _verify()
    elif args.check:
        problems = check()
        for p in problems:
            print(f"stale: {p}", file=sys.stderr)
        if problems:
            print(f"rebuild them with: {REBUILD}", file=sys.stderr)
        return 1 if problems else 0
    else:
        folder = build(args.processes)
        m = shipped.read_manifest(folder) or {}
        print(f"{folder}: {m.get('kernels')} kernels, {m.get('signatures')} signatures, "
              f"{m.get('bytes', 0) / 1e6:.1f} MB, {len(m.get('sources', {}))} source files; commit them: "
              f"git add -A {folder.parent}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
