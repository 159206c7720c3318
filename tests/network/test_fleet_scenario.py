"""The optional fleet section of scenario files (docs/fleet.md)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from uavai.errors import ScenarioError
from uavai.network.fleet import Fleet
from uavai.network.scenario import random_scenario
from uavai.network.scenario_io import (
    load_fleet_scenario,
    load_scenario,
    save_scenario,
    scenario_from_dict,
    scenario_to_dict,
)

VALID = Path(__file__).parent / "data" / "valid"
BASE = {"depot": {"x": 1000, "y": 1000}, "hotspots": [{"id": "a", "x": 100, "y": 100, "n_users": 2}]}


def _write(tmp_path: Path, doc: dict) -> Path:
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    return path


def test_files_without_fleet_are_one_uav_at_the_depot() -> None:
    for path in VALID.iterdir():
        scenario, fleet, _ = load_fleet_scenario(path)
        assert fleet.k == 1 and np.array_equal(fleet.depots[0], scenario.depot)


def test_uavs_and_depots(tmp_path: Path) -> None:
    _, fleet, _ = load_fleet_scenario(_write(tmp_path, {**BASE, "fleet": {"uavs": 3}}))
    assert fleet.k == 3 and fleet.shared_depot and np.array_equal(fleet.depots[2], [1000, 1000])
    doc = {**BASE, "fleet": {"depots": [{"x": 0, "y": 0}, {"x": 2000, "y": 500}]}}
    _, fleet, _ = load_fleet_scenario(_write(tmp_path, doc))
    assert fleet.k == 2 and not fleet.shared_depot
    assert np.array_equal(fleet.depots, [[0, 0], [2000, 500]])


def test_uavs_option_overrides(tmp_path: Path) -> None:
    _, fleet, _ = load_fleet_scenario(_write(tmp_path, BASE), uavs=4)
    assert fleet.k == 4 and fleet.shared_depot
    _, fleet, _ = load_fleet_scenario(_write(tmp_path, {**BASE, "fleet": {"uavs": 3}}), uavs=2)
    assert fleet.k == 2
    path = _write(tmp_path, {**BASE, "fleet": {"depots": [{"x": 0, "y": 0}, {"x": 5, "y": 5}]}})
    assert load_fleet_scenario(path, uavs=2)[1].k == 2
    with pytest.raises(ScenarioError, match=r"s\.json: uavs: the file gives 2 depots .* --uavs 3"):
        load_fleet_scenario(path, uavs=3)


@pytest.mark.parametrize(("fleet", "message"), [
    ({"uavs": 0}, r"fleet\.uavs: expected an integer >= 1, got 0$"),
    ({"uavs": 65}, r"fleet\.uavs: expected an integer <= 64, got 65$"),
    ({"uavs": 2.5}, r"fleet\.uavs: expected an integer, got 2\.5$"),
    ({"uav": 2}, r'fleet: unknown key "uav"; expected some of depots, uavs$'),
    ({"depots": []}, r"fleet\.depots: expected at least 1 item\(s\), got none$"),
    ({"depots": [{"x": 1}]}, r'fleet\.depots\[0\]: missing key "y"$'),
    ({"depots": [{"x": 1, "y": 5000}]},
     r"fleet\.depots\[0\]\.y: expected a number in \[0, 2000\], got 5000$"),
    ({"uavs": 3, "depots": [{"x": 1, "y": 1}]}, r"fleet\.uavs: 3 disagrees with the 1 depots"),
    ({"depots": [{"x": 1, "y": float("nan")}]}, r"fleet\.depots\[0\]\.y: expected a finite number, got NaN$"),
    ([2], r"fleet: expected an object, got a list$"),
])
def test_broken_fleet_sections(tmp_path: Path, fleet, message: str) -> None:
    path = _write(tmp_path, {**BASE, "fleet": fleet})
    with pytest.raises(ScenarioError, match=message) as info:
        load_scenario(path)                                      # checked on every load
    assert str(info.value).startswith(f"{path}: ")


def test_round_trip(tmp_path: Path) -> None:
    s = random_scenario(5, 1)
    own = Fleet(np.array([[1.5, 2.0], [3.0, 4.0]]))
    for fleet in (Fleet.shared(s.depot, 1), Fleet.shared(s.depot, 3), own):
        path = tmp_path / "f.json"
        save_scenario(path, s, fleet=fleet)
        back, got, doc = load_fleet_scenario(path)
        assert np.array_equal(got.depots, fleet.depots)
        assert ("fleet" in doc) == (fleet.k > 1 or not fleet.shared_depot)
        assert np.array_equal(back.sum_rate_mbps, s.sum_rate_mbps)
    # no fleet: the document is exactly the one-UAV document
    assert scenario_to_dict(s, fleet=Fleet.shared(s.depot, 1)) == scenario_to_dict(s)
    assert scenario_from_dict(scenario_to_dict(s, fleet=Fleet.shared(s.depot, 2))).n == 5


def test_fleet_object_checks() -> None:
    with pytest.raises(ScenarioError, match=r"uavs: expected an integer in 1\.\.64, got 0"):
        Fleet.shared(np.zeros(2), 0)
    with pytest.raises(ScenarioError, match="depot coordinates must be finite"):
        Fleet(np.array([[0.0, np.inf]]))
