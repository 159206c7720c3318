"""``uavai mission``: JSON keys, static figures, files written, one-line errors."""

from __future__ import annotations

import csv
import json
import re

import numpy as np
import pytest
from PIL import Image

from uavai.cli import main
from uavai.network.events import events_rng, generate_events
from uavai.network.scenario import make_maps, random_scenario
from uavai.network.scenario_io import save_scenario
from uavai.routing import Problem, solve

KEYS = {"served", "missed", "events", "distance_m", "completion_time_s", "sum_rate_mbps", "plan_ms",
        "replan_ms_p50", "replan_ms_max", "deadline_s", "deadline_met", "method", "slot_s", "visits",
        "takeoff_s", "energy_j", "hover_energy_j", "battery_j", "state_of_charge_j"}


@pytest.fixture
def scenario():
    return random_scenario(8, seed=21)


@pytest.fixture
def dynamic_file(tmp_path, scenario):
    sched = generate_events(scenario, make_maps()[1], events_rng(21), n_appear=2, n_disappear=2,
                            n_users=1)
    path = tmp_path / "dyn.json"
    save_scenario(path, scenario, events=sched.to_list())
    return path, sched


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_json_has_the_documented_keys(capsys, dynamic_file, scenario):
    path, sched = dynamic_file
    code, out, err = run(capsys, "mission", path, "--method", "optimizer", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert set(d) == KEYS
    appeared = {e.hotspot for e in sched if e.kind == "appear"}
    assert set(d["served"]) | {m["hotspot"] for m in d["missed"]} == set(scenario.ids) | appeared
    assert all(set(m) == {"hotspot", "reason"} for m in d["missed"])
    kinds = {e["kind"] for e in d["events"]}
    assert {"arrive", "return", "appear", "disappear"} <= kinds
    for e in d["events"]:
        assert set(e) == {"time_s", "kind", "hotspot", "replan_ms"}
    assert any(e["replan_ms"] is not None for e in d["events"] if e["kind"] == "appear")


def test_without_events_the_figures_are_the_solvers(capsys, tmp_path, scenario):
    path = tmp_path / "static.json"
    save_scenario(path, scenario)
    code, out, err = run(capsys, "mission", path, "--method", "optimizer", "--json")
    assert code == 0, err
    d = json.loads(out)
    sol = solve(Problem.from_scenario(scenario), "default", seed=0)
    assert d["served"] == [scenario.ids[i] for i in sol.route]
    assert d["distance_m"] == sol.metrics.distance_m
    assert d["completion_time_s"] == sol.metrics.completion_time_s
    assert d["sum_rate_mbps"] == sol.metrics.sum_rate_mbps


def test_trajectory_and_animation_files(capsys, tmp_path, dynamic_file, scenario):
    path, _ = dynamic_file
    traj, gif = tmp_path / "q.csv", tmp_path / "m.gif"
    code, out, err = run(capsys, "mission", path, "--method", "optimizer", "--slot", "5",
                         "--trajectory", traj, "--animate", gif, "--frames", "12")
    assert code == 0, err
    assert "completion time" in out
    with open(traj, newline="") as fh:
        rows = list(csv.DictReader(fh))
    q = np.array([[float(r["x_m"]), float(r["y_m"])] for r in rows])
    np.testing.assert_allclose(q[0], scenario.depot)
    np.testing.assert_allclose(q[-1], scenario.depot, atol=1e-9)
    assert [int(r["slot"]) for r in rows] == list(range(1, len(rows) + 1))
    assert np.hypot(*np.diff(q, axis=0).T).max() <= 10.0 * 5 * (1 + 1e-9)
    with Image.open(gif) as im:
        assert im.format == "GIF" and im.n_frames == 12


def test_deadline_is_reported(capsys, dynamic_file):
    path, _ = dynamic_file
    code, out, err = run(capsys, "mission", path, "--method", "optimizer", "--deadline", "600", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["deadline_s"] == 600 and d["deadline_met"] is True and d["completion_time_s"] <= 600
    assert any(m["reason"] == "deadline" for m in d["missed"])


@pytest.mark.parametrize(("events", "match"), [
    ([{"time_s": 1, "kind": "explode", "id": "h001"}], r"events\[0\]\.kind: expected one of"),
    ([{"time_s": 1, "kind": "disappear", "id": "h999"}], r"hotspot h999 disappears but is not active"),
])
def test_bad_events_are_one_error_line(capsys, tmp_path, scenario, events, match):
    path = tmp_path / "bad.json"
    save_scenario(path, scenario, events=events)
    code, out, err = run(capsys, "mission", path, "--method", "optimizer")
    assert code == 2 and out == ""
    assert err.startswith(f"error: {path}: ") and err.count("\n") == 1
    assert re.search(match, err)


def test_other_errors_are_one_line(capsys, tmp_path, scenario):
    path = tmp_path / "s.json"
    save_scenario(path, scenario)
    for args, match in [
        (("mission", tmp_path / "nope.json", "--method", "optimizer"), "no such file"),
        (("mission", path, "--method", "teleport"), "unknown method 'teleport'"),
        (("mission", path, "--method", "optimizer", "--slot", "0"), r"--slot: expected a finite number"),
        (("mission", path, "--method", "optimizer", "--slot", "1e-7", "--trajectory", tmp_path / "q.csv"),
         r"--slot 1e-07 s gives .* slots over the .* mission; at most 1,000,000"),
        (("mission", path, "--method", "optimizer", "--uavs", "2", "--slot", "1e-7", "--trajectory",
          tmp_path / "q2.csv"), r"--slot 1e-07 s gives .* slots over the .* mission; at most 1,000,000"),
        (("mission", path, "--method", "optimizer", "--model", tmp_path / "none.npz"), "none.npz"),
    ]:
        code, out, err = run(capsys, *args)
        assert code == 2 and out == "" and err.startswith("error: ") and err.count("\n") == 1, (args, err)
        assert re.search(match, err), (args, err)


def test_scenario_command_stores_a_schedule(capsys, tmp_path):
    from uavai.network.events import EventSchedule
    from uavai.network.scenario_io import load_scenario_document

    out = tmp_path / "s.json"
    code, text, err = run(capsys, "scenario", "--hotspots", 12, "--seed", 5, "--appear", 3,
                          "--disappear", 2, "--out", out)
    assert code == 0 and text == "", err
    assert "5 events" in err
    scenario, doc = load_scenario_document(out)
    assert scenario.ids == random_scenario(12, 5).ids            # the events do not change the draw
    sched = EventSchedule.from_list(doc["events"], scenario.ids)
    kinds = [e.kind for e in sched]
    assert kinds.count("appear") == 3 and kinds.count("disappear") == 2
    again = tmp_path / "again.json"
    assert run(capsys, "scenario", "--hotspots", 12, "--seed", 5, "--appear", 3, "--disappear", 2,
               "--out", again)[0] == 0
    assert again.read_text() == out.read_text()
    # without the options the file has no events
    plain = tmp_path / "plain.json"
    assert run(capsys, "scenario", "--hotspots", 12, "--seed", 5, "--out", plain)[0] == 0
    assert "events" not in load_scenario_document(plain)[1]
    # at N = 100 no test-map hotspot is left: the appearing ones are fresh
    full = tmp_path / "full.json"
    assert run(capsys, "scenario", "--hotspots", 100, "--seed", 5, "--appear", 2, "--out", full)[0] == 0
    assert sorted(e["id"] for e in load_scenario_document(full)[1]["events"]) == ["new000", "new001"]
    code, text, err = run(capsys, "scenario", "--hotspots", 4, "--disappear", 5, "--out", tmp_path / "x.json")
    assert code == 2 and err == "error: disappear: 5 events asked for but only 4 active hotspots\n"


def test_scenario_command_users_change(capsys, tmp_path):
    from uavai.network.events import USERS, EventSchedule
    from uavai.network.scenario_io import load_scenario_document

    out = tmp_path / "u.json"
    code, _, err = run(capsys, "scenario", "--hotspots", 10, "--seed", 3, "--disappear", 2,
                          "--users-change", 3, "--out", out)
    assert code == 0, err
    scenario, doc = load_scenario_document(out)
    sched = EventSchedule.from_list(doc["events"], scenario.ids)
    changed = [e.hotspot for e in sched if e.kind == USERS]
    gone = [e.hotspot for e in sched if e.kind != USERS]
    assert len(changed) == 3 and len(gone) == 2 and not set(changed) & set(gone)
    assert set(changed) <= set(scenario.ids)
    code, _, err = run(capsys, "scenario", "--hotspots", 4, "--disappear", 2, "--users-change", 3,
                          "--out", tmp_path / "x.json")
    assert code == 2 and "disappear + users: 5 events asked for but only 4 active hotspots" in err


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    """A model file (world model + Q-table) from 200 demonstrations."""
    from uavai.learning.demonstrations import make_demonstrations
    from uavai.learning.model_io import save_model
    from uavai.learning.qlearning import train_qtable
    from uavai.learning.world_model import learn_world_model

    demos = make_demonstrations(200, 2, workers=1, progress=False)
    world = learn_world_model(demos)
    qtable = train_qtable(demos.words, np.random.default_rng(0), letters=world.letters)
    path = tmp_path_factory.mktemp("model") / "model.npz"
    save_model(path, world, extra={"qtable": qtable.to_arrays()})
    return path


@pytest.mark.parametrize("method", ["ain", "ain-paper", "ql"])
def test_learned_methods_from_a_model_file(capsys, dynamic_file, model_file, method):
    path, sched = dynamic_file
    code, out, err = run(capsys, "mission", path, "--model", model_file, "--method", method, "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["method"] == method
    appeared = [e for e in d["events"] if e["kind"] == "appear"]
    assert len(appeared) == sum(e.kind == "appear" for e in sched) == 2
    assert all(e["replan_ms"] is not None for e in appeared)
    # without the model: one error line
    code, out, err = run(capsys, "mission", path, "--method", method)
    assert code == 2 and out == "" and err.startswith("error: ") and err.count("\n") == 1


@pytest.mark.parametrize("method", ["optimizer", "ain"])
def test_negative_seed_is_a_usage_error(capsys, dynamic_file, model_file, method):
    """--seed < 0 is refused by the option (as by solve and plan), not a numpy traceback."""
    path, _ = dynamic_file
    code, out, err = run(capsys, "mission", path, "--model", model_file, "--method", method, "--seed", -1)
    assert code == 2 and out == ""
    assert "Invalid value for '--seed'" in err


def test_hidden_demand_mission_lists_observations_and_abnormalities(capsys, tmp_path, scenario):
    model = tmp_path / "m.npz"
    assert main(["train", "--examples", "100", "--workers", "1", "--no-progress", "--no-ql",
                 "--out", str(model)]) == 0
    capsys.readouterr()
    path = tmp_path / "s.json"
    save_scenario(path, scenario)
    for extra in (["--hidden-demand"], ["--hidden-demand", "--open-loop"], ["--filter"]):
        code, out, err = run(capsys, "mission", path, "--model", model, "--deadline", "1500", "--json",
                             *extra)
        assert code == 0, err
        d = json.loads(out)
        assert KEYS | {"hidden_demand", "filtering", "replan_on", "abnormality_threshold", "observations",
                       "abnormalities", "novel_share"} == set(d)
        assert d["deadline_met"] in (True, False)
        assert [o["hotspot"] for o in d["observations"]][:len(d["served"])] == d["served"][:len(
            d["observations"])]
        assert d["filtering"] is ("--open-loop" not in extra)
    code, out, err = run(capsys, "mission", path, "--model", model, "--method", "optimizer",
                         "--hidden-demand", "--deadline", "1500", "--json")
    assert code == 0, err
    assert json.loads(out)["deadline_met"] is True
    code, out, err = run(capsys, "mission", path, "--model", model, "--hidden-demand")
    assert code == 0 and "in flight         Kalman-filtered, demand hidden" in out


@pytest.mark.parametrize("args, message", [
    (["--hidden-demand"], "--hidden-demand: needs --model"),
    (["--filter"], "--filter: needs --model"),
    (["--open-loop"], "--open-loop: only with --hidden-demand"),
])
def test_in_flight_option_errors(capsys, tmp_path, scenario, args, message):
    path = tmp_path / "s.json"
    save_scenario(path, scenario)
    code, _out, err = run(capsys, "mission", path, *args)
    assert code == 2 and err.strip().splitlines() == [f"error: {message}" + err.strip().split(message)[1]]


def test_old_model_file_without_threshold_is_one_error(capsys, tmp_path, scenario):
    from uavai.learning.demonstrations import make_demonstrations
    from uavai.learning.model_io import save_model
    from uavai.learning.world_model import learn_world_model

    model = tmp_path / "old.npz"
    save_model(model, learn_world_model(make_demonstrations(20, 1, workers=1, progress=False)))
    path = tmp_path / "s.json"
    save_scenario(path, scenario)
    code, _out, err = run(capsys, "mission", path, "--model", model, "--filter")
    assert code == 2
    assert err.strip().startswith("error:") and "retrain it with uavai train" in err and len(
        err.strip().splitlines()) == 1


@pytest.mark.parametrize(("option", "value", "message"), [
    ("--frames", "1", "error: --frames: expected an integer in [2, 500], got 1"),
    ("--frames", "501", "error: --frames: expected an integer in [2, 500], got 501"),
    ("--slot", "0", "error: --slot: expected a finite number of seconds in (0, 1e+15], got 0.0"),
    ("--slot", "nan", "error: --slot: expected a finite number of seconds in (0, 1e+15], got nan"),
])
@pytest.mark.parametrize("uavs", ["1", "2"])
def test_a_bad_slot_or_frame_count_is_refused_before_the_mission_flies(
        tmp_path, capsys, monkeypatch, dynamic_file, option, value, message, uavs) -> None:
    import uavai.mission.fleet
    import uavai.mission.simulator

    def never(*args, **kwargs):
        raise AssertionError("the mission flew before its options were checked")

    monkeypatch.setattr(uavai.mission.simulator, "simulate_mission", never)
    monkeypatch.setattr(uavai.mission.fleet, "simulate_fleet", never)
    code, out, err = run(capsys, "mission", dynamic_file[0], "--method", "optimizer", "--uavs", uavs,
                         "--animate", tmp_path / "m.gif", option, value)
    assert code == 2 and out == "" and err.strip() == message
    assert not (tmp_path / "m.gif").exists()
