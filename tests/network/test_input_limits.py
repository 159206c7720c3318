"""Numbers and sizes are checked where they enter (docs/limits.md): a parameter combination the model
cannot compute with is one ScenarioError/ParameterError naming the fields, never inf/NaN later."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from uavai.errors import ParameterError, ScenarioError, UavaiError
from uavai.network import scenario_checks, scenario_io, scenario_json
from uavai.network.events import EventSchedule
from uavai.network.scenario import random_scenario
from uavai.network.scenario_io import load_scenario, scenario_from_dict, scenario_to_dict
from uavai.params import ChannelParams, ScenarioParams, UAVParams


@pytest.fixture(scope="module")
def doc():
    return scenario_to_dict(random_scenario(4, seed=5))


def _with(doc, section, key, value):
    d = copy.deepcopy(doc)
    d.setdefault(section, {})[key] = value
    return d


@pytest.mark.parametrize("section, key, value, match", [
    ("uav", "speed_mps", 1e-320, r"uav\.speed_mps"),
    ("uav", "altitude_m", 1e300, r"uav\.altitude_m"),
    ("channel", "power_w", 1e308, r"uav\.altitude_m = 200, channel\.power_w = 1e\+308.*finite rate > 0"),
    ("channel", "power_w", 1e-308, r"hotspot .*sum-rate R_n .*hover time"),
    ("channel", "carrier_hz", 1e-300, r"channel\.carrier_hz and light_mps: K0"),
    ("channel", "carrier_hz", 1e300, r"channel\.carrier_hz and light_mps: K0"),
    ("channel", "light_mps", 1e300, r"channel\.carrier_hz and light_mps: K0"),
    ("channel", "rb_hz", 1e308, r"channel\.rb_hz"),
    ("params", "request_mbit", 1e308, r"params\.request_mbit"),
    ("params", "n_train_hotspots", 10**18, r"params\.n_train_hotspots \+ n_new_hotspots"),
])
def test_extreme_parameters_are_refused_naming_the_field(doc, section, key, value, match):
    with pytest.raises(ScenarioError, match=r"^scenario: " + match):
        scenario_from_dict(_with(doc, section, key, value))


def test_zero_hotspots_with_an_overflowing_k0_is_refused(doc):
    d = _with(doc, "channel", "carrier_hz", 1e300)
    d["hotspots"] = []
    with pytest.raises(ScenarioError, match="K0"):
        scenario_from_dict(d)


def test_library_params_refuse_unusable_channels():
    with pytest.raises(ParameterError, match="K0"):
        ChannelParams(carrier_hz=1e-300)
    with pytest.raises(ParameterError, match="speed_mps"):
        UAVParams(speed_mps=1e-320)
    with pytest.raises(ParameterError, match="request_mbit"):
        ScenarioParams(request_mbit=1e308)


def test_user_demand_is_bounded(doc):
    d = copy.deepcopy(doc)
    d["hotspots"][0]["users"][0]["demand_mbit"] = 1e308
    with pytest.raises(ScenarioError, match=r"hotspots\[0\]\.users\[0\]\.demand_mbit: expected a number in"):
        scenario_from_dict(d)


def test_every_accepted_scenario_has_finite_rates_and_times(doc):
    s = scenario_from_dict(doc)
    assert np.all(np.isfinite(s.sum_rate_mbps)) and np.all(np.isfinite(s.service_s))
    assert np.all((s.sum_rate_mbps > 0) | (s.demand_mbit == 0))


def test_lone_surrogate_ids_are_refused(tmp_path, doc):
    d = copy.deepcopy(doc)
    d["hotspots"][0]["id"] = "\udc00"
    path = tmp_path / "s.json"
    path.write_text(json.dumps(d), encoding="ascii")      # json escapes it as \udc00
    with pytest.raises(ScenarioError, match=r"hotspots\[0\]\.id: .*lone surrogate"):
        load_scenario(path)


def test_size_limits_are_checked_before_work(monkeypatch, doc):
    monkeypatch.setattr(scenario_checks, "MAX_HOTSPOTS", 3)
    with pytest.raises(ScenarioError, match=r"hotspots: 4 hotspots; at most 3"):
        scenario_from_dict(doc)
    monkeypatch.setattr(scenario_checks, "MAX_HOTSPOTS", 10)
    monkeypatch.setattr(scenario_checks, "MAX_EVENTS", 1)
    d = copy.deepcopy(doc)
    d["events"] = [{"time_s": 1, "kind": "disappear", "id": d["hotspots"][0]["id"]}] * 2
    with pytest.raises(ScenarioError, match=r"events: 2 events; at most 1"):
        scenario_from_dict(d)
    monkeypatch.setattr(scenario_io, "MAX_USERS", 50)
    d = copy.deepcopy(doc)
    for h in d["hotspots"]:
        h.pop("users")
    d["params"]["users_mean"] = 100.0
    with pytest.raises(ScenarioError, match=r"users .* at most 50"):
        scenario_from_dict(d)


def test_big_files_are_refused_without_reading_them_whole(monkeypatch, tmp_path):
    monkeypatch.setattr(scenario_json, "MAX_FILE_BYTES", 100)
    path = tmp_path / "big.json"
    path.write_text(" " * 1000 + "{}", encoding="utf-8")
    with pytest.raises(ScenarioError, match="larger than"):
        load_scenario(path)


@pytest.mark.parametrize("event, match", [
    ({"time_s": 1, "kind": "appear", "id": "zz", "x": 1e300, "y": 1e300,
      "users": [{"x": 1.0, "y": 1.0, "demand_mbit": 1.0}]}, r"outside the area"),
    ({"time_s": 1, "kind": "appear", "id": "zz", "x": 10.0, "y": 10.0,
      "users": [{"x": 1e12, "y": 1.0, "demand_mbit": 1.0}]}, r"a user lies outside the area"),
    ({"time_s": 1, "kind": "appear", "id": "zz", "x": 10.0, "y": 10.0,
      "users": [{"x": 10.0, "y": 10.0, "demand_mbit": 1e308}]}, r"demand_mbit must be <="),
    ({"time_s": 1e300, "kind": "appear", "id": "zz", "x": 10.0, "y": 10.0,
      "users": [{"x": 10.0, "y": 10.0, "demand_mbit": 1.0}]}, r"time_s must be <="),
])
def test_event_hotspots_are_checked_against_the_area(event, match):
    s = random_scenario(4, seed=5)
    with pytest.raises(UavaiError, match=match):
        EventSchedule.from_list([event], scenario.ids if (scenario := s) else None, scenario=s)


def test_routes_are_planned_over_a_bounded_number_of_hotspots(monkeypatch):
    from uavai.errors import RouteError
    from uavai.routing import problem as tspwp

    monkeypatch.setattr(tspwp, "MAX_ROUTED_HOTSPOTS", 3)
    with pytest.raises(RouteError, match="at most 3"):
        tspwp.Problem.from_scenario(random_scenario(4, seed=5))
