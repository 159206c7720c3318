"""``uavai solve --time-limit``, ``uavai solvers``, ``--quiet``; plan times without one-off JIT loading."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

import uavai.routing.solvers.registry as solvers_module
from uavai.cli import main


def run(capsys: pytest.CaptureFixture, *args: str) -> tuple[int, str, str]:
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def big(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("solve") / "s300.json"
    assert main(["scenario", "--hotspots", "300", "--map", "uniform", "--out", str(path)]) == 0
    return path


def test_time_limit_reaches_the_solver(big: Path, capsys, monkeypatch: pytest.MonkeyPatch) -> None:
    seen = {}
    spec = solvers_module.solvers()["ils"]

    def spy(problem, seed=0, *, kicks=None, neighbours=10, time_limit_s=None, accept=0.3):
        seen["time_limit_s"] = time_limit_s
        return spec.fn(problem, seed, time_limit_s=time_limit_s)

    monkeypatch.setitem(solvers_module._REGISTRY, "ils",
                        solvers_module.SolverSpec("ils", spy, "spy", jit=True))
    code, out, err = run(capsys, "solve", big, "--solver", "ils", "--time-limit", "0.25", "--json")
    assert code == 0 and err == "" and seen == {"time_limit_s": 0.25}
    assert len(json.loads(out)["route"]) == 300


def test_time_limit_stops_the_search(big: Path, capsys) -> None:
    code, out, _ = run(capsys, "solve", big, "--time-limit", "0.05", "--json")
    limited = json.loads(out)
    code2, out2, _ = run(capsys, "solve", big, "--json")
    full = json.loads(out2)
    assert code == code2 == 0 and sorted(limited["route"]) == sorted(full["route"])
    assert limited["plan_time_ms"] < full["plan_time_ms"]


@pytest.mark.parametrize(("value", "message"), [
    ("0", "error: --time-limit: expected a finite number of seconds > 0, got 0.0"),
    ("-2", "error: --time-limit: expected a finite number of seconds > 0, got -2.0"),
    ("nan", "error: --time-limit: expected a finite number of seconds > 0, got nan"),
    ("inf", "error: --time-limit: expected a finite number of seconds > 0, got inf"),
])
def test_bad_time_limits(big: Path, capsys, value: str, message: str) -> None:
    code, out, err = run(capsys, "solve", big, "--time-limit", value)
    assert code == 2 and out == "" and err == message + "\n"


def test_time_limit_on_a_solver_without_one(big: Path, capsys) -> None:
    code, out, err = run(capsys, "solve", big, "--solver", "two-opt", "--time-limit", "1")
    assert code == 2 and out == ""
    assert err.startswith("error: --time-limit: solver 'two-opt' takes no time limit")
    assert "default, ils" in err and err.count("\n") == 1


def test_solvers_lists_every_solver(capsys) -> None:
    code, out, err = run(capsys, "solvers", "--json")
    rows = [json.loads(line) for line in out.splitlines()]
    assert code == 0 and err == ""
    assert [r["name"] for r in rows] == list(solvers_module.solvers())
    by_name = {r["name"]: r for r in rows}
    assert by_name["exact"]["installed"] and by_name["exact"]["max_hotspots"] == 12
    assert by_name["default"]["time_limit"] and not by_name["two-opt"]["time_limit"]
    for name, spec in solvers_module.solvers().items():
        assert by_name[name]["installed"] == spec.available() and by_name[name]["requires"] == spec.requires
    code, out, _ = run(capsys, "solvers")
    assert code == 0 and out.splitlines()[0].startswith("solver") and len(out.splitlines()) == len(rows) + 1


def test_quiet_summarises_long_routes(big: Path, capsys) -> None:
    code, out, _ = run(capsys, "solve", big, "--quiet")
    assert code == 0 and "... (294 more) ..." in out and len(out) < 600
    code, loud, _ = run(capsys, "solve", big)
    assert len(re.findall(r"\bh\d{3}\b", loud)) == 300 and len(out.splitlines()) < len(loud.splitlines())
    code, out, _ = run(capsys, "plan", big, "--method", "optimizer", "-q")
    assert code == 0 and "more) ..." in out
    code, out, _ = run(capsys, "solve", big, "--quiet", "--json")
    assert len(json.loads(out)["route"]) == 300          # JSON is always complete


def test_first_solve_excludes_kernel_loading(big: Path) -> None:
    """In a fresh interpreter, the first solve's time is close to the second's: the numba kernels are
    loaded before the timer (a first solve used to report ~930 ms for a 9 ms plan)."""
    code = ("import json, sys; from uavai.network.scenario_io import load_scenario;"
            "from uavai.routing.solvers.registry import solve; from uavai.routing.problem import Problem;"
            f"p = Problem.from_scenario(load_scenario({str(big)!r}).subset(range(60)));"
            "print(json.dumps([solve(p, 'default').time_s, solve(p, 'default').time_s]))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                          check=True)
    first, second = json.loads(proc.stdout)
    assert first <= 5 * second + 0.15, (first, second)


def test_the_solvers_table_is_aligned_on_the_rows_of_a_missing_package(capsys, monkeypatch) -> None:
    import dataclasses

    for name in ("fast-tsp", "pyvrp"):
        spec = solvers_module.solvers()[name]
        monkeypatch.setitem(solvers_module._REGISTRY, name,
                            dataclasses.replace(spec, available=lambda: False))
    code, out, _ = run(capsys, "solvers")
    header, *rows = out.splitlines()
    assert code == 0 and any("no (pip install fast-tsp)" in r for r in rows)
    col = header.index("time limit")
    for r in rows:                      # the time-limit column ("yes" / "no") starts under its title
        assert r[col - 2:col] == "  " and r[col:col + 2] in ("ye", "no"), r
