"""Plug-in planners: module paths, entry points (group ``uavai.planners``), declarations, failures."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from uavai.cli import main
from uavai.errors import ParameterError
from uavai.experiments.runner import ExperimentConfig, read_results, run_experiment
from uavai.network.scenario import random_scenario
from uavai.network.scenario_io import save_scenario
from uavai.planners import PlannerError, list_planners, make_planner, planner_info, planner_names
from uavai.routing import validate_route

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = str(ROOT / "examples" / "nearest_neighbour.py") + ":factory"

PLUGIN = '''
from uavai.planners import planner_factory

class Reverse:
    name = "reverse"
    def __init__(self, seed):
        self.seed = seed
    def plan(self, scenario):
        import numpy as np
        return np.arange(scenario.n)[::-1].copy()
    def replan(self, scenario, start_xy, route, added):
        import numpy as np
        return np.concatenate([np.asarray(route), np.asarray(added)]).astype(np.int64)

@planner_factory(kind="other", description="hotspots in reverse order")
def factory(model=None, *, seed=0):
    return Reverse(seed)

def raises(model=None, *, seed=0):
    raise RuntimeError("boom")

def no_replan(model=None, *, seed=0):
    return object()

factory_not_callable = 3

class Crashes(Reverse):
    def plan(self, scenario):
        return 1 / 0

def plan_raises(model=None, *, seed=0):
    return Crashes(seed)
'''


@pytest.fixture
def plugin_dir(tmp_path, monkeypatch):
    """A module ``uavai_test_plugin`` and a package's ``*.dist-info`` with an entry point, on sys.path."""
    (tmp_path / "uavai_test_plugin.py").write_text(PLUGIN)
    info = tmp_path / "uavai_test_plugin-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: uavai-test-plugin\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(textwrap.dedent("""\
        [uavai.planners]
        reverse = uavai_test_plugin:factory
        broken-ep = uavai_test_plugin_missing:factory
        ain = uavai_test_plugin:factory
        """))
    monkeypatch.syspath_prepend(str(tmp_path))
    yield tmp_path
    sys.modules.pop("uavai_test_plugin", None)


@pytest.fixture
def scenario_file(tmp_path):
    path = tmp_path / "s.json"
    save_scenario(path, random_scenario(8, seed=3))
    return str(path)


def test_module_path_and_file_path_make_the_same_planner(plugin_dir) -> None:
    sc = random_scenario(9, seed=1)
    by_module = make_planner("uavai_test_plugin:factory", seed=2).plan(sc)
    assert by_module.tolist() == list(range(8, -1, -1))
    by_file = make_planner(str(plugin_dir / "uavai_test_plugin.py") + ":factory").plan(sc)
    assert by_file.tolist() == by_module.tolist()
    info = planner_info("uavai_test_plugin:factory")
    assert (info.kind, info.needs_model, info.source) == ("other", False, "module path")
    assert info.description == "hotspots in reverse order"


def test_entry_point_is_discovered_listed_and_made(plugin_dir, capsys) -> None:
    assert "reverse" in planner_names() and "broken-ep" in planner_names()
    assert planner_info("reverse").source == "entry point"
    sc = random_scenario(5, seed=1)
    assert make_planner("reverse").plan(sc).tolist() == [4, 3, 2, 1, 0]
    assert main(["planners"]) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.startswith("reverse "))
    assert "entry point" in line and "hotspots in reverse order" in line
    broken = next(x for x in out.splitlines() if x.startswith("broken-ep "))
    assert "cannot be loaded" in broken
    assert main(["planners", "--json"]) == 0
    listed = {p["name"]: p for p in json.loads(capsys.readouterr().out)["planners"]}
    assert listed["ain"] == {"name": "ain", "target": "uavai.planners.ain:factory", "source": "built-in",
                             "kind": "learned", "needs_model": True,
                             "description": listed["ain"]["description"]}
    assert listed["optimizer"]["kind"] == "optimizer" and not listed["optimizer"]["needs_model"]
    assert "error" in listed["broken-ep"]
    # an entry point named like a built-in does not replace it
    assert planner_info("ain").source == "built-in" and planner_names().count("ain") == 1


def test_builtin_names_win_and_list_declares_every_builtin() -> None:
    infos = {i.name: i for i in list_planners() if not isinstance(i, tuple)}
    assert {n: (i.kind, i.needs_model) for n, i in infos.items() if i.source == "built-in"} == {
        "optimizer": ("optimizer", False), "ain": ("learned", True), "ain-paper": ("learned", True),
        "ql": ("learned", True), "fleet-optimizer": ("optimizer", False), "fleet-ain": ("learned", True),
        "fleet-ql": ("learned", True)}


@pytest.mark.parametrize("method, message", [
    ("uavai_test_plugin_nope:factory", r"planner plug-in 'uavai_test_plugin_nope:factory': cannot import"),
    ("uavai_test_plugin:nothing", r"planner plug-in 'uavai_test_plugin:nothing': module .* no attribute"),
    ("uavai_test_plugin:factory_not_callable", r"'uavai_test_plugin:factory_not_callable' is not callable"),
    ("uavai_test_plugin:raises", r"planner plug-in 'uavai_test_plugin:raises': its factory raised "
                                 r"RuntimeError: boom"),
    ("uavai_test_plugin:no_replan", r"planner plug-in 'uavai_test_plugin:no_replan': its factory returned "
                                    r"a value of type object without plan and replan"),
    ("broken-ep", r"planner plug-in 'broken-ep': cannot import 'uavai_test_plugin_missing'"),
    ("nn", r"unknown method 'nn'; expected one of optimizer, ain, ain-paper, ql, fleet-optimizer, fleet-ain, "
           r"fleet-ql, reverse, broken-ep, or package.module:factory"),
    ("missing/file.py:factory", r"planner plug-in 'missing/file.py:factory': no such file"),
])
def test_a_bad_plug_in_is_one_error_line_naming_it(plugin_dir, scenario_file, capsys, method,
                                                   message) -> None:
    with pytest.raises(PlannerError, match=message):
        make_planner(method)
    for command in (["plan", scenario_file, "--method", method],
                    ["mission", scenario_file, "--method", method]):
        assert main(command) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and len(err.strip().splitlines()) == 1, err
        assert method in err


def test_a_plug_in_whose_plan_raises_is_one_error_line(plugin_dir, scenario_file, capsys) -> None:
    planner = make_planner("uavai_test_plugin:plan_raises", seed=4)
    assert planner.seed == 4 and planner.name == "reverse"          # the plug-in's own attributes
    with pytest.raises(PlannerError, match=r"planner plug-in 'uavai_test_plugin:plan_raises': plan raised "
                                           r"ZeroDivisionError: division by zero"):
        planner.plan(random_scenario(3, seed=0))
    for command in ("plan", "mission"):
        assert main([command, scenario_file, "--method", "uavai_test_plugin:plan_raises"]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and "ZeroDivisionError" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("method", ["uavai_test_plugin_nope:factory", "broken-ep"])
def test_reproduce_refuses_an_unimportable_plug_in(plugin_dir, tmp_path, capsys, method) -> None:
    assert main(["reproduce", "--quick", "--out", str(tmp_path / "o"), "--cache", str(tmp_path / "c"),
                 "--methods", f"optimizer,{method}", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --methods: planner plug-in") and method in err
    assert len(err.strip().splitlines()) == 1
    with pytest.raises(ParameterError, match="planner plug-in"):
        ExperimentConfig(hotspots=(4,), instances=1, methods=("optimizer", method))


@pytest.mark.parametrize("factory, message", [
    ("raises", "its factory raised RuntimeError: boom"),
    ("no_replan", "its factory returned a value of type object without plan and replan"),
])
def test_reproduce_with_a_broken_factory_is_one_error_line(plugin_dir, tmp_path, capsys, factory,
                                                           message) -> None:
    assert main(["reproduce", "--quick", "--out", str(tmp_path / "o"), "--cache", str(tmp_path / "c"),
                 "--hotspots", "4", "--instances", "1", "--workers", "1", "--no-progress",
                 "--methods", f"optimizer,uavai_test_plugin:{factory}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith(f"error: planner plug-in 'uavai_test_plugin:{factory}': {message}")
    assert not any(line.startswith("Traceback") for line in err)


def test_example_nearest_neighbour_plans_and_replans() -> None:
    sc = random_scenario(12, seed=4)
    p = make_planner(EXAMPLE, seed=0)
    route = validate_route(p.plan(sc), sc.n)
    assert sorted(route.tolist()) == list(range(12))
    # each step goes to the nearest hotspot not yet visited
    here, left = sc.depot, set(range(12))
    for h in route:
        d = {k: np.hypot(*(sc.centres[k] - here)) for k in left}
        assert d[h] == min(d.values())
        left.remove(h)
        here = sc.centres[h]
    new = p.replan(sc, sc.centres[route[2]], route[3:7], np.array([route[9]]))
    assert sorted(new.tolist()) == sorted([*route[3:7].tolist(), int(route[9])])
    assert planner_info(EXAMPLE).kind == "other"


def test_plug_in_runs_in_worker_processes(tmp_path) -> None:
    cfg = ExperimentConfig(hotspots=(5,), instances=2, seed=1, methods=("optimizer", EXAMPLE))
    serial = run_experiment(cfg, tmp_path / "a.csv")
    parallel = run_experiment(cfg, tmp_path / "b.csv", workers=2)
    strip = [{k: v for k, v in r.items() if k != "plan_time_ms"} for r in serial]
    assert strip == [{k: v for k, v in r.items() if k != "plan_time_ms"} for r in parallel]
    assert {r["method"] for r in read_results(tmp_path / "b.csv")} == {"optimizer", EXAMPLE}


def test_reproduce_quick_with_the_example_plug_in(tmp_path, capsys, monkeypatch) -> None:
    monkeypatch.chdir(ROOT)
    nn = "examples/nearest_neighbour.py:factory"
    out = tmp_path / "out"
    assert main(["reproduce", "--quick", "--out", str(out), "--cache", str(tmp_path / "cache"),
                 "--examples", "40", "--hotspots", "4,7", "--instances", "2", "--workers", "1",
                 "--methods", f"optimizer,ain,{nn}", "--no-progress"]) == 0
    rows = read_results(out / "results.csv")
    assert {r["method"] for r in rows} == {"optimizer", "ain", nn}
    mine = [r for r in rows if r["method"] == nn]
    assert len(mine) == 4 and all(r["skipped"] == 0 for r in mine)
    report = (out / "report.md").read_text()
    # grouped by what each planner declares: nearest neighbour is not called a learned method
    assert (f"optimizer: TSPWP optimizer; learned from demonstrations: AIn + local search; other: {nn}"
            in report)
    learned_line = next(x for x in report.splitlines() if "*The learned methods approach" in x)
    assert nn not in learned_line and "AIn + local search collects" in learned_line
    other_line = next(x for x in report.splitlines() if "*Other methods" in x)
    assert f"{nn} collects" in other_line and "x the optimizer's (mean per N)" in other_line


def test_importing_planners_stays_light() -> None:
    code = ("import sys, uavai.planners; "
            "print(sorted(m for m in ('importlib.metadata', 'uavai.planners.ain', 'numba') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={"PYTHONPATH": str(ROOT / "src"), "PATH": "/usr/bin:/bin"})
    assert out.stdout.strip() == "[]"


def test_mission_json_names_the_method_as_typed(tmp_path, capsys) -> None:
    import json

    from uavai.cli import main
    from uavai.network.scenario import random_scenario
    from uavai.network.scenario_io import save_scenario

    path = tmp_path / "s.json"
    save_scenario(path, random_scenario(6, seed=3))
    assert main(["mission", str(path), "--method", EXAMPLE, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["method"] == EXAMPLE
