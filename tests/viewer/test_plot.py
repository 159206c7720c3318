"""``uavai plot`` and the mission GIF: files written, counts per life, clean errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from uavai.cli import main
from uavai.mission.simulator import simulate_mission
from uavai.network.events import generate_events_for
from uavai.network.scenario import random_scenario
from uavai.planners import make_planner
from uavai.viewer.animation import frame_state
from uavai.viewer.plot import Trajectory, plot_plan, trajectory_from_json
from uavai.viewer.timeline import mission_lives


def run(capsys: pytest.CaptureFixture, *args: str) -> tuple[int, str, str]:
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    tmp = tmp_path_factory.mktemp("plot")
    scenario, plan = tmp / "s.json", tmp / "plan.json"
    assert main(["scenario", "--hotspots", "25", "--seed", "3", "--out", str(scenario)]) == 0
    return scenario, plan


def test_plot_a_solved_plan_png_and_svg(files, capsys, tmp_path: Path) -> None:
    scenario, plan = files
    code, out, _ = run(capsys, "solve", scenario, "--json")
    plan.write_text(out)
    result = json.loads(out)
    png, svg = tmp_path / "p.png", tmp_path / "p.svg"
    code, out, err = run(capsys, "plot", scenario, "--plan", plan, "--out", png)
    assert code == 0 and out == "" and f"{result['distance_m']:,.0f} m" in err
    with Image.open(png) as im:
        assert im.format == "PNG" and im.width > 600 and im.height > 400
    code, _, err = run(capsys, "plot", scenario, "--plan", plan, "--out", svg)
    text = svg.read_text()
    assert code == 0 and text.lstrip().startswith("<?xml") and "<svg" in text
    # the legend says method, distance and completion time; the axes are in metres
    for label in ("x (m)", "y (m)", "depot", f"{result['distance_m']:,.0f} m",
                  f"completion {result['completion_time_s']:,.0f} s", "optimizer (default)"):
        assert label in text, label


def test_plot_with_a_method_and_two_plans(files, capsys, tmp_path: Path) -> None:
    scenario, plan = files
    out_png = tmp_path / "m.png"
    code, out, err = run(capsys, "plot", scenario, "--method", "optimizer", "--out", out_png)
    assert code == 0 and out == "" and "optimizer:" in err and out_png.stat().st_size > 10_000
    two = tmp_path / "two.svg"
    code, _, err = run(capsys, "plot", scenario, "--plan", plan, "--plan", plan, "--out", two)
    assert code == 0 and err.count("; optimizer (default):") == 2


def test_plot_scenario_only(files, capsys, tmp_path: Path) -> None:
    scenario, _ = files
    code, out, err = run(capsys, "plot", scenario, "--out", tmp_path / "s.png")
    assert code == 0 and out == "" and err.startswith("wrote ")


@pytest.mark.parametrize(("args", "message"), [
    (["--out", "x.jpg"], "error: --out: expected a .png or .svg file, got 'x.jpg'"),
    (["--plan", "nowhere.json", "--out", "x.png"], "error: --plan nowhere.json: no such file"),
    (["--plan", "ok.json", "--method", "optimizer", "--out", "x.png"], "error: --plan and --method: give"),
    (["--model", "m.npz", "--out", "x.png"], "error: --model: only with --method"),
    (["--plan", "bad.json", "--out", "x.png"], "error: --plan bad.json: not a JSON result"),
    (["--plan", "foreign.json", "--out", "x.png"], "error: --plan foreign.json: hotspot 'zzz' is not in"),
    (["--plan", "ids.json", "--out", "x.png"], "error: --plan ids.json: expected a 'route'"),
    (["--out", "folder.png"], "error: --out: cannot write folder.png"),
])
def test_plot_errors_are_one_line(files, capsys, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                  args: list[str], message: str) -> None:
    scenario, _ = files
    monkeypatch.chdir(tmp_path)
    Path("ok.json").write_text(json.dumps({"route": []}))
    Path("bad.json").write_text("{not json")
    Path("foreign.json").write_text(json.dumps({"route": ["zzz"], "distance_m": 1.0}))
    Path("ids.json").write_text(json.dumps({"route": [1, 2]}))
    Path("folder.png").mkdir()
    code, out, err = run(capsys, "plot", scenario, *args)
    assert code == 2 and out == "" and err.startswith(message) and err.count("\n") == 1, err
    assert not list(tmp_path.glob("x.*"))


def test_trajectory_from_json() -> None:
    t = trajectory_from_json({"route": ["a", "b"], "method": "ain", "distance_m": 5.0,
                              "completion_time_s": float("nan")})
    assert t == Trajectory("ain", ("a", "b"), 5.0, None)
    assert trajectory_from_json({"served": ["a"], "method": "ql"}).route == ("a",)
    big = trajectory_from_json({"route": ["a"], "distance_m": 10**400, "completion_time_s": -10**400})
    assert (big.distance_m, big.completion_time_s) == (None, None)        # no float holds them
    with pytest.raises(Exception, match="expected a 'route'"):
        trajectory_from_json({"route": [1, 2]})


def test_many_trajectories_one_colour_each(tmp_path: Path) -> None:
    s = random_scenario(30, 1)
    halves = [Trajectory(f"UAV {k}", tuple(s.ids[k::3])) for k in range(3)]
    out = plot_plan(tmp_path / "fleet.svg", s, halves)
    text = out.read_text()
    assert all(f"UAV {k}" in text for k in range(3))


def test_the_gif_counts_a_served_then_vanished_hotspot_as_served(tmp_path: Path) -> None:
    s = random_scenario(40, 0)
    schedule = generate_events_for(s, 0, n_appear=8, n_disappear=10, n_users=3)
    result = simulate_mission(s, make_planner("optimizer", None), schedule)
    lives = mission_lives(s, schedule, result)
    later = (lives.served_s < np.inf) & (lives.vanish_s > lives.served_s) & (lives.vanish_s < np.inf)
    assert later.any()
    end = result.completion_time_s
    assert lives.counts(end) == {"served": len(result.served), "missed": len(result.missed), "pending": 0}
    state = frame_state(lives, end)
    assert state["served"][later].all() and not state["missed"][later].any()
    assert int(state["served"].sum()) == len(result.served)
    assert int(state["missed"].sum()) == len(result.missed)
    # served ids per life are the mission's
    assert sorted(np.array(lives.ids)[lives.served_s < np.inf]) == sorted(result.served)
    assert sorted(np.array(lives.ids)[lives.missed_s < np.inf]) == sorted(h for h, _ in result.missed)
    from uavai.viewer.animation import animate_mission

    gif = tmp_path / "m.gif"
    assert animate_mission(gif, s, result, schedule, frames=6) == 6
    with Image.open(gif) as im:
        assert im.n_frames == 6 and im.width >= 480


def test_plot_a_mission_result_with_appearing_hotspots(capsys, tmp_path: Path) -> None:
    dyn, mission = tmp_path / "dyn.json", tmp_path / "mission.json"
    assert run(capsys, "scenario", "--hotspots", "30", "--seed", "2", "--appear", "6", "--out", dyn)[0] == 0
    code, out, _ = run(capsys, "mission", dyn, "--method", "optimizer", "--json")
    mission.write_text(out)
    served = json.loads(out)["served"]
    doc = json.loads(dyn.read_text())
    assert set(served) - {h["id"] for h in doc["hotspots"]}, "some served hotspot should have appeared"
    code, out, err = run(capsys, "plot", dyn, "--plan", mission, "--out", tmp_path / "m.svg")
    assert code == 0 and out == "" and f"{len(served)} hotspots" in err


def test_plot_a_fleet_plan_one_colour_per_uav(files, capsys, tmp_path: Path) -> None:
    scenario, _ = files
    fleet = tmp_path / "fleet.json"
    fleet.write_text(json.dumps({"method": "fleet-x", "uavs": [
        {"uav": 0, "depot": {"x": 1000.0, "y": 1000.0}, "route": ["h001"], "distance_m": 10.0},
        {"uav": 1, "depot": {"x": 100.0, "y": 100.0}, "route": [], "completion_time_s": 5.0}]}))
    doc = json.loads(scenario.read_text())
    first = doc["hotspots"][0]["id"]
    fleet.write_text(fleet.read_text().replace("h001", first))
    code, out, err = run(capsys, "plot", scenario, "--plan", fleet, "--out", tmp_path / "f.svg")
    assert code == 0 and out == "" and "fleet-x UAV 0: 10 m" in err and "fleet-x UAV 1: completion 5 s" in err
    text = (tmp_path / "f.svg").read_text()
    assert "depots" in text and "fleet-x UAV 1" in text
    fleet.write_text(json.dumps({"uavs": [{"route": "h001"}]}))
    code, out, err = run(capsys, "plot", scenario, "--plan", fleet, "--out", tmp_path / "g.svg")
    assert code == 2 and err.startswith(f"error: --plan {fleet}: uavs[0]: expected a 'route'")
