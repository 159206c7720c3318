"""``--uavs K`` on uavai scenario / solve / plan / mission (docs/fleet.md)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from uavai.cli import main


def run(capsys: pytest.CaptureFixture, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture
def s12(tmp_path: Path, capsys: pytest.CaptureFixture) -> Path:
    path = tmp_path / "s12.json"
    assert run(capsys, "scenario", "--hotspots", "12", "--seed", "2", "--out", str(path))[0] == 0
    return path


def test_scenario_writes_the_fleet(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = tmp_path / "f.json"
    code, out, err = run(capsys, "scenario", "--hotspots", "6", "--uavs", "3", "--out", str(path))
    assert code == 0 and out == "" and err.rstrip().endswith(", 3 UAVs")
    assert json.loads(path.read_text())["fleet"] == {"uavs": 3}
    code, out, _ = run(capsys, "solve", str(path), "--json")
    result = json.loads(out)
    assert result["n_uavs"] == 3 and len(result["uavs"]) == 3


def test_solve_fleet_json(s12: Path, capsys: pytest.CaptureFixture) -> None:
    code, out, err = run(capsys, "solve", str(s12), "--uavs", "3", "--json")
    assert code == 0 and err == "" and len(out.splitlines()) == 1
    r = json.loads(out)
    assert r["makespan_s"] == r["completion_time_s"] == max(u["completion_time_s"] for u in r["uavs"])
    assert r["distance_m"] == pytest.approx(sum(u["distance_m"] for u in r["uavs"]))
    assert r["sum_rate_mbps"] == pytest.approx(sum(u["sum_rate_mbps"] for u in r["uavs"]))
    served = [h for u in r["uavs"] for h in u["route"]]
    assert len(served) == len(set(served)) == 12 - len(r["skipped"])
    code, text, _ = run(capsys, "solve", str(s12), "--uavs", "3")
    assert code == 0 and "12 hotspots, 3 UAVs" in text and "makespan" in text


def test_one_uav_is_todays_output(s12: Path, capsys: pytest.CaptureFixture) -> None:
    _, plain, _ = run(capsys, "solve", str(s12), "--json")
    _, one, _ = run(capsys, "solve", str(s12), "--json", "--uavs", "1")
    a, b = json.loads(plain), json.loads(one)
    a.pop("plan_time_ms"), b.pop("plan_time_ms")
    assert a == b and "uavs" not in a


@pytest.mark.parametrize("args", [("--uavs", "0"), ("--uavs", "65"), ("--uavs", "x")])
def test_bad_uavs(s12: Path, capsys: pytest.CaptureFixture, args: tuple[str, ...]) -> None:
    code, out, err = run(capsys, "solve", str(s12), *args)
    assert code == 2 and out == "" and "--uavs" in err


def test_unknown_fleet_solver(s12: Path, capsys: pytest.CaptureFixture) -> None:
    code, out, err = run(capsys, "solve", str(s12), "--uavs", "2", "--solver", "two-opt")
    assert code == 2 and out == ""
    assert err.startswith("error: unknown fleet solver 'two-opt'") and err.count("\n") == 1


def test_plan_and_mission_with_a_fleet(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = tmp_path / "d.json"
    assert run(capsys, "scenario", "--hotspots", "10", "--seed", "4", "--appear", "3", "--disappear", "2",
               "--uavs", "2", "--out", str(path))[0] == 0
    code, out, err = run(capsys, "plan", str(path), "--method", "optimizer", "--json")
    assert code == 0 and json.loads(out)["n_uavs"] == 2
    png, csv_path = tmp_path / "f.png", tmp_path / "q.csv"
    code, out, err = run(capsys, "mission", str(path), "--method", "optimizer", "--json", "--plot", str(png),
                         "--trajectory", str(csv_path))
    assert code == 0 and err.splitlines() == [f"wrote {csv_path}: the fleet's trajectories (CSV)",
                                              f"wrote {png}: the fleet's routes"]       # each file said
    r = json.loads(out)
    assert r["n_uavs"] == 2 and len(r["uavs"]) == 2 and r["completion_time_s"] == r["makespan_s"]
    assert len(r["served"]) + len(r["missed"]) == 13
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert csv_path.read_text().splitlines()[0] == "uav,slot,t_s,x_m,y_m"
    plugin = Path(__file__).resolve().parents[2] / "examples" / "nearest_neighbour.py"
    code, out, err = run(capsys, "mission", str(path), "--method", f"{plugin}:factory")
    assert code == 2 and "not a fleet planner" in err and err.count("\n") == 1
    code, out, err = run(capsys, "mission", str(path), "--method", "optimizer", "--uavs", "1", "--plot",
                         str(png))
    assert code == 2 and err.startswith("error: --plot: fleet missions only")


EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "nearest_neighbour.py"
FLEET_PLUGIN = f"{EXAMPLE}:fleet_factory"


def test_a_fleet_plug_in_from_a_file_plans_and_flies_a_fleet_mission(tmp_path: Path,
                                                                      capsys: pytest.CaptureFixture) -> None:
    from uavai.planners import planner_info

    path = tmp_path / "d.json"
    assert run(capsys, "scenario", "--hotspots", "12", "--seed", "4", "--appear", "3", "--disappear", "2",
               "--uavs", "3", "--out", str(path))[0] == 0
    assert planner_info(FLEET_PLUGIN).kind == "other"
    code, out, err = run(capsys, "plan", str(path), "--method", FLEET_PLUGIN, "--json")
    assert code == 0 and err == ""
    plan = json.loads(out)
    assert plan["n_uavs"] == 3 and sum(len(u["route"]) for u in plan["uavs"]) == 12
    assert all(u["route"] for u in plan["uavs"])             # the UAV free first takes the next one
    code, out, err = run(capsys, "mission", str(path), "--method", FLEET_PLUGIN, "--json")
    assert code == 0 and err == ""
    r = json.loads(out)
    assert r["method"] == FLEET_PLUGIN and r["n_uavs"] == 3 and len(r["uavs"]) == 3   # as typed
    assert len(r["served"]) + len(r["missed"]) == 15
    assert len(r["assignments"]) == 3 and r["makespan_s"] == max(u["completion_time_s"] for u in r["uavs"])
    # the plug-in's own rule decided the appearances: every appearing hotspot is in its UAV's visits
    for a in r["assignments"]:
        visited = [v["hotspot"] for v in r["uavs"][a["uav"]]["visits"]]
        missed = [m["hotspot"] for m in r["missed"] if m["uav"] == a["uav"]]
        assert a["hotspot"] in visited + missed
    code, out, err = run(capsys, "mission", str(path), "--method", FLEET_PLUGIN, "--uavs", "2", "--json")
    assert code == 0 and json.loads(out)["n_uavs"] == 2


@pytest.mark.parametrize("body, message", [
    ("def plan_fleet(self, scenario, depots):\n        return 1 / 0",
     "plan_fleet raised ZeroDivisionError"),
    ("def plan_fleet(self, scenario, depots):\n        return [[0]] * len(depots)",
     "is in the routes of UAV 0 and UAV 1"),
    ("def assign(self, *args):\n        raise KeyError('x')", "assign raised KeyError"),
    ("def assign(self, *args):\n        return 'no'", "assign returned 'no'"),
])
def test_a_broken_fleet_plug_in_is_one_error_line(tmp_path: Path, capsys: pytest.CaptureFixture, body: str,
                                                  message: str) -> None:
    example = Path(FLEET_PLUGIN.rsplit(":", 1)[0])
    plugin = tmp_path / "broken_fleet.py"
    plugin.write_text(example.read_text() + "\n\nclass Broken(FleetNearestNeighbour):\n    " + body
                      + "\n\n\ndef broken(model=None, *, seed=0):\n    return Broken(seed)\n")
    path = tmp_path / "d.json"
    assert run(capsys, "scenario", "--hotspots", "8", "--seed", "1", "--appear", "2", "--uavs", "2",
               "--out", str(path))[0] == 0
    code, out, err = run(capsys, "mission", str(path), "--method", f"{plugin}:broken")
    assert code == 2 and out == "" and err.startswith("error: ") and err.count("\n") == 1, err
    assert message in err
