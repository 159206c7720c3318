"""Fixed costs of a command: it imports only what it needs and loads only the numba kernels it runs.

Each check runs in a fresh interpreter (``sys.modules`` and numba's dispatchers of this test process
are shared by every test). Behaviour, not timing: the times are in benchmarks/cli.py.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

SRC = str(Path(__file__).resolve().parents[2] / "src")

#: Never needed to solve a scenario file.
NOT_FOR_SOLVE = ("matplotlib", "dask", "distributed", "gymnasium", "pyarrow", "tqdm", "PIL",
                 "scipy.optimize", "uavai.learning", "uavai.planners", "uavai.mission",
                 "uavai.experiments", "uavai.viewer", "uavai.env")

PROBE = """
import io, json, sys, contextlib
from uavai.cli import main
with contextlib.redirect_stdout(io.StringIO()):
    rc = main(sys.argv[1:])
from numba.core.registry import CPUDispatcher
import gc
loaded = sorted(f"{d.py_func.__module__}.{d.py_func.__name__}" for d in gc.get_objects()
                if isinstance(d, CPUDispatcher) and d.overloads)
print(json.dumps({"rc": rc, "modules": sorted(sys.modules), "kernels": loaded}))
"""


def probe(*args: str, code: str = PROBE, strict: bool = False) -> dict:
    """Run ``code`` in a fresh interpreter (``strict``: every warning an error) and read its JSON."""
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    out = subprocess.run([sys.executable, *(["-W", "error"] if strict else []), "-c", code, *args],
                         capture_output=True, text=True, env=env, timeout=300, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _has(modules: list[str], name: str) -> bool:
    return any(m == name or m.startswith(name + ".") for m in modules)


@pytest.fixture(scope="module")
def scenarios(tmp_path_factory) -> dict[int, str]:
    from uavai.network.scenario import random_scenario
    from uavai.network.scenario_io import save_scenario

    folder = tmp_path_factory.mktemp("fixed")
    paths = {}
    for n in (10, 20):
        paths[n] = str(folder / f"s{n}.json")
        save_scenario(paths[n], random_scenario(n, seed=1))
    return paths


def test_solve_imports_only_what_it_needs_and_loads_the_local_search(scenarios) -> None:
    got = probe("solve", scenarios[20], "--quiet")
    assert got["rc"] == 0
    assert [m for m in NOT_FOR_SOLVE if _has(got["modules"], m)] == []
    kernels = got["kernels"]
    assert any(k.startswith("uavai.routing.kernels.local_search.") for k in kernels)
    assert not any(k.startswith(("uavai.planners.", "uavai.learning.", "uavai.routing.prize.search."))
                   for k in kernels)                          # no budget: no prize search


def test_an_exact_solve_loads_only_the_held_karp_kernel(scenarios) -> None:
    got = probe("solve", scenarios[10], "--quiet")           # 10 hotspots: the default is exact
    assert got["rc"] == 0
    assert got["kernels"] == ["uavai.routing.kernels.held_karp._held_karp"]
    assert not _has(got["modules"], "scipy.spatial")          # the k-d tree is the local search's


@pytest.mark.parametrize("budget", [False, True])
def test_warm_up_loads_the_prize_search_for_a_budget_only(budget: bool) -> None:
    code = """
import gc, json, sys
from numba.core.registry import CPUDispatcher
from uavai.routing import warm_up
warm_up("default", 20, budget=sys.argv[1] == "1")
print(json.dumps({"kernels": sorted({d.py_func.__module__ for d in gc.get_objects()
                                     if isinstance(d, CPUDispatcher) and d.overloads})}))
"""
    got = probe("1" if budget else "0", code=code)
    assert "uavai.routing.kernels.local_search" in got["kernels"]
    assert ("uavai.routing.prize.search" in got["kernels"]) == budget
    assert "uavai.routing.solvers.exact" not in got["kernels"]         # 20 hotspots: not the exact solver


@pytest.mark.parametrize("candidates", [None, "alpha"])
def test_warm_up_loads_the_alpha_candidates_when_asked(candidates) -> None:
    code = """
import gc, json, sys
from numba.core.registry import CPUDispatcher
from uavai.routing import warm_up
warm_up("ils", 200, candidates=None if sys.argv[1] == "-" else sys.argv[1])
print(json.dumps({"kernels": sorted({d.py_func.__module__ for d in gc.get_objects()
                                     if isinstance(d, CPUDispatcher) and d.overloads})}))
"""
    got = probe(candidates or "-", code=code)
    assert "uavai.routing.kernels.local_search" in got["kernels"]
    assert ("uavai.routing.kernels.candidates" in got["kernels"]) == (candidates == "alpha")


@pytest.mark.parametrize("args", [["--help"], ["solve", "--help"], ["mission", "--help"],
                                  ["reproduce", "--help"], ["sweep", "--help"]])
def test_help_imports_neither_numpy_nor_numba(args) -> None:
    code = """
import io, json, sys, contextlib
from uavai.cli import main
with contextlib.redirect_stdout(io.StringIO()):
    rc = main(sys.argv[1:])
print(json.dumps({"rc": rc, "modules": sorted(sys.modules)}))
"""
    got = probe(*args, code=code)
    assert got["rc"] == 0
    assert not _has(got["modules"], "numpy") and not _has(got["modules"], "numba")


def test_importing_every_module_compiles_and_loads_no_kernel() -> None:
    code = """
import gc, importlib, importlib.util, json, pkgutil
import uavai
# a module of an optional extra that is not installed (CI installs dev and solvers only) is left out
EXTRAS = {"uavai.env.ppo": ("torch", "stable_baselines3", "sb3_contrib")}
names = [m.name for m in pkgutil.walk_packages(uavai.__path__, "uavai.") if not m.name.endswith("__main__")
         and all(importlib.util.find_spec(p) is not None for p in EXTRAS.get(m.name, ()))]
for name in names:
    importlib.import_module(name)
from numba.core.registry import CPUDispatcher
kernels = [d for d in gc.get_objects() if isinstance(d, CPUDispatcher)]
print(json.dumps({"modules": len(names), "kernels": len(kernels),
                  "loaded": sorted(d.py_func.__name__ for d in kernels if d.overloads)}))
"""
    got = probe(code=code)
    assert got["modules"] > 50 and got["kernels"] > 20
    assert got["loaded"] == []


ONE_SHOT = """
import io, json, sys, contextlib
sys.argv = ["uavai", *sys.argv[1:]]          # as the shell runs it: main() reads sys.argv
from uavai.cli import main
out = io.StringIO()
with contextlib.redirect_stdout(out):
    rc = main()
print(json.dumps({"rc": rc, "modules": sorted(sys.modules), "out": out.getvalue()}))
"""
CALLED = ONE_SHOT.replace("rc = main()", "rc = main(sys.argv[1:])")   # a program calling main(argv)


def _route(got: dict) -> list:
    assert got["rc"] == 0
    return json.loads(got["out"])["route"]


def test_a_small_one_off_solve_runs_the_kernels_interpreted_with_the_same_route(scenarios) -> None:
    for n in (10, 20):                                        # exact (Held-Karp), then ils
        shell = probe("solve", scenarios[n], "--json", code=ONE_SHOT)
        assert not _has(shell["modules"], "numba") and not _has(shell["modules"], "scipy")
        compiled = probe("solve", scenarios[n], "--json", code=CALLED)    # kernels compiled
        assert "numba" in compiled["modules"]
        assert _route(shell) == _route(compiled)


def test_a_small_one_off_fleet_solve_is_interpreted_with_the_same_routes(scenarios) -> None:
    args = ("solve", scenarios[20], "--uavs", "3", "--json")
    shell = probe(*args, code=ONE_SHOT)
    compiled = probe(*args, code=CALLED)
    assert not _has(shell["modules"], "numba") and "numba" in compiled["modules"]
    routes = [json.loads(got["out"])["uavs"] for got in (shell, compiled)]
    assert [u["route"] for u in routes[0]] == [u["route"] for u in routes[1]]
    assert json.loads(shell["out"])["kernels"] == "interpreted"


def test_a_budgeted_or_forced_solve_compiles(scenarios, monkeypatch) -> None:
    got = probe("solve", scenarios[20], "--budget", "3000", "--json", code=ONE_SHOT)
    assert _route(got) and "numba" in got["modules"]          # 20 hotspots under a budget: compiled
    monkeypatch.setenv("UAVAI_KERNELS", "compile")
    got = probe("solve", scenarios[20], "--json", code=ONE_SHOT)
    assert _route(got) and "numba" in got["modules"]


INTERPRETED = """
import json, sys
import numpy as np
from uavai.params import TSPWPParams
from uavai.routing import FleetProblem
from uavai.routing import solve_fleet
from uavai.routing import solve
from uavai.routing import Problem
rows = []
cases = [(13, None, False), (30, None, True), (45, None, False), (100, None, False), (16, 2500.0, False),
         (11, 1500.0, True)]
for k, (n, budget, start) in enumerate(cases):
    rng = np.random.default_rng(k)
    p = Problem([1000.0, 1000.0], rng.uniform(0, 2000, (n, 2)), rng.uniform(1, 60, n),
                rng.uniform(20, 80, n), weights=TSPWPParams(budget_s=budget),
                start=np.array([300.0, 200.0]) if start else None)
    rows.append(solve(p, "default", seed=k).route.tolist())
rng = np.random.default_rng(9)
p = Problem([1000.0, 1000.0], rng.uniform(0, 2000, (14, 2)), rng.uniform(1, 60, 14), rng.uniform(20, 80, 14))
fp = FleetProblem(p, np.array([[1000.0, 1000.0]] * 3))
rows.append([r.tolist() for r in solve_fleet(fp, "default", seed=1).routes])
print(json.dumps({"rows": rows, "numba": "numba" in sys.modules}))
"""


def test_interpreted_kernels_give_the_compiled_routes(monkeypatch) -> None:
    compiled = probe(code=INTERPRETED)
    monkeypatch.setenv("UAVAI_KERNELS", "interpret")
    interpreted = probe(code=INTERPRETED, strict=True)   # no warning either (the 64-bit wrap-around)
    assert compiled["numba"] and not interpreted["numba"]
    assert interpreted["rows"] == compiled["rows"]


@pytest.fixture(scope="module")
def model(tmp_path_factory) -> str:
    """A world model from 200 demonstrations."""
    from uavai.learning.demonstrations import make_demonstrations
    from uavai.learning.model_io import save_model
    from uavai.learning.world_model import learn_world_model

    path = tmp_path_factory.mktemp("model") / "model.npz"
    save_model(path, learn_world_model(make_demonstrations(200, 2, workers=1, progress=False)))
    return str(path)


@pytest.mark.parametrize("method", ["ain", "ain-paper"])
def test_a_small_one_off_plan_is_interpreted_with_the_same_route(scenarios, model, method: str) -> None:
    args = ("plan", scenarios[20], "--model", model, "--method", method, "--json")
    shell = probe(*args, code=ONE_SHOT)
    compiled = probe(*args, code=CALLED)
    assert not _has(shell["modules"], "numba") and "numba" in compiled["modules"]
    assert _route(shell) == _route(compiled)
    assert json.loads(shell["out"])["kernels"] == "interpreted"
    assert json.loads(compiled["out"])["kernels"] == "compiled"


def test_the_text_output_says_when_the_kernels_ran_interpreted(scenarios) -> None:
    shell = probe("solve", scenarios[20], code=ONE_SHOT)
    assert "planned in" in shell["out"] and "(kernels interpreted;" in shell["out"]
    called = probe("solve", scenarios[20], code=CALLED)
    assert "planned in" in called["out"] and "interpreted" not in called["out"]


def test_a_command_runs_with_one_openblas_thread_unless_the_user_set_it(monkeypatch, capsys) -> None:
    from uavai.cli import main

    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    assert main(["--help"]) == 0 and os.environ["OPENBLAS_NUM_THREADS"] == "1"
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "4")
    assert main(["--help"]) == 0 and os.environ["OPENBLAS_NUM_THREADS"] == "4"
    capsys.readouterr()
