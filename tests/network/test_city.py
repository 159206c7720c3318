"""Buildings and no-fly zones (uavai.network.city, docs/city.md): validation, blocking, the file format."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import Polygon

from uavai.errors import ScenarioError
from uavai.network.city import Building, Zone, blocking_polygons
from uavai.network.scenario import random_scenario
from uavai.network.scenario_io import (
    _dumps,
    load_scenario,
    save_scenario,
    scenario_from_dict,
    scenario_to_dict,
)
from uavai.params import UAVParams

SQUARE = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]


def box(x: float, y: float, w: float, h: float) -> list[list[float]]:
    return [[x, y], [x + w, y], [x + w, y + h], [x, y + h]]


def test_polygons_are_normalised_counter_clockwise_and_open() -> None:
    clockwise_closed = [*SQUARE[::-1], SQUARE[-1]]
    b = Building(clockwise_closed, 12.0)
    assert b.footprint.shape == (4, 2)
    assert Polygon(b.footprint).exterior.is_ccw
    assert not np.array_equal(b.footprint[0], b.footprint[-1])
    assert Polygon(b.footprint).equals(Polygon(SQUARE))
    assert not b.footprint.flags.writeable


@pytest.mark.parametrize(("points", "height", "match"), [
    ([[0, 0], [10, 10], [10, 0], [0, 10]], 5.0, "not a simple polygon: self-intersecting"),
    ([[0, 0], [10, 0]], 5.0, "2 vertices; a polygon needs at least 3"),
    ([[0, 0], [10, 0], [0, 0]], 5.0, "2 vertices; a polygon needs at least 3"),
    ([[0, 0], [10, float("nan")], [0, 10]], 5.0, "not a finite number"),
    ([[0, 0], [5, 0], [10, 0]], 5.0, "not a simple polygon|no area"),
    (SQUARE, 0.0, "height_m: 0.0 m; expected a finite number > 0"),
    (SQUARE, float("inf"), "height_m: inf m"),
    ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], 5.0, "expected a list of \\[x, y\\] vertices"),
])
def test_bad_buildings_raise_one_error_naming_the_building(points, height, match) -> None:
    with pytest.raises(ScenarioError, match=match) as info:
        Building(points, height, "b7")
    assert "building ('b7')" in str(info.value)


def test_zone_ceiling_and_blocking() -> None:
    s = random_scenario(3, seed=0)       # altitude 200 m
    far = box(10, 10, 30, 30)
    zones = (Zone(far), Zone(box(50, 10, 30, 30), ceiling_m=150.0), Zone(box(90, 10, 30, 30), 200.0))
    buildings = (Building(box(10, 60, 20, 20), 250.0), Building(box(40, 60, 20, 20), 30.0))
    city = dataclasses.replace(s, buildings=buildings, zones=zones)
    got = blocking_polygons(city)
    want = [zones[0].polygon, zones[2].polygon, buildings[0].footprint]
    assert len(got) == len(want) and all(np.array_equal(a, b) for a, b in zip(got, want, strict=True))
    low = dataclasses.replace(city, uav=UAVParams(altitude_m=100.0))
    assert len(blocking_polygons(low)) == 4      # the 150 m ceiling now above the UAV
    with pytest.raises(ScenarioError, match="ceiling_m"):
        Zone(far, ceiling_m=-1.0)


def test_scenario_refuses_hotspots_inside_and_zones_over_the_depot() -> None:
    s = random_scenario(4, seed=3)
    cx, cy = s.centres[2]
    with pytest.raises(ScenarioError, match=rf"hotspot {s.ids[2]!r} .* inside building 1 \('tower'\)"):
        dataclasses.replace(s, buildings=(Building(box(0, 0, 5, 5), 9.0),
                                          Building(box(cx - 5, cy - 5, 10, 10), 9.0, "tower")))
    with pytest.raises(ScenarioError, match=r"inside zone 0 .*blocks the UAV at 200 m"):
        dataclasses.replace(s, zones=(Zone(box(cx - 5, cy - 5, 10, 10)),))
    # a zone whose ceiling is below the UAV may lie under a hotspot
    ok = dataclasses.replace(s, zones=(Zone(box(cx - 5, cy - 5, 10, 10), ceiling_m=50.0),))
    assert len(ok.zones) == 1
    dx, dy = s.depot
    with pytest.raises(ScenarioError, match=r"zone 0 \('airport'\) covers the depot"):
        dataclasses.replace(s, zones=(Zone(box(dx - 1, dy - 1, 2, 2), 10.0, "airport"),))
    with pytest.raises(ScenarioError, match="expected a Building"):
        dataclasses.replace(s, buildings=(SQUARE,))


def test_subset_keeps_the_city() -> None:
    s = random_scenario(4, seed=3)
    city = dataclasses.replace(s, buildings=(Building(box(0, 0, 5, 5), 9.0),),
                               zones=(Zone(box(0, 20, 5, 5)),))
    sub = city.subset([1, 0])
    assert sub.buildings == city.buildings and sub.zones == city.zones


def test_city_file_round_trip(tmp_path: Path) -> None:
    s = random_scenario(5, seed=1)
    city = dataclasses.replace(s, buildings=(Building(box(300, 300, 50, 40), 30.0, "b1"),
                                             Building(box(400, 300, 50, 40), 12.5)),
                               zones=(Zone(box(600, 600, 100, 100)), Zone(box(0, 0, 50, 50), 80.0, "z")))
    path = tmp_path / "city.json"
    save_scenario(path, city)
    text = path.read_text()
    assert text == _dumps(scenario_to_dict(city))
    doc = json.loads(text)
    assert doc["version"] == 2
    assert doc["buildings"][0] == {"id": "b1", "footprint": box(300, 300, 50, 40), "height_m": 30.0}
    assert doc["zones"][0] == {"polygon": box(600, 600, 100, 100)}
    back = load_scenario(path)
    assert len(back.buildings) == 2 and len(back.zones) == 2
    for a, b in zip(back.buildings, city.buildings, strict=True):
        assert np.array_equal(a.footprint, b.footprint) and a.height_m == b.height_m and a.id == b.id
    for a, b in zip(back.zones, city.zones, strict=True):
        assert np.array_equal(a.polygon, b.polygon) and a.ceiling_m == b.ceiling_m and a.id == b.id
    assert np.array_equal(back.service_s, city.service_s)
    save_scenario(tmp_path / "again.json", back)
    assert (tmp_path / "again.json").read_bytes() == path.read_bytes()


def test_open_field_files_are_unchanged(tmp_path: Path) -> None:
    s = random_scenario(3, seed=2)
    doc = scenario_to_dict(s)
    assert doc["version"] == 1 and "buildings" not in doc and "zones" not in doc
    assert load_scenario(Path(__file__).parent / "data" / "valid" / "full.json").buildings == ()


BASE = {"depot": {"x": 1000, "y": 1000}, "hotspots": [{"id": "a", "x": 500, "y": 500, "n_users": 2}]}


@pytest.mark.parametrize(("extra", "match"), [
    ({"version": 1, "buildings": []}, r"^f: version: 1 has no buildings or zones; a city file is version 2"),
    ({"buildings": [{"footprint": [[0, 0], [10, 10], [10, 0], [0, 10]], "height_m": 5}]},
     r"^f: buildings\[0\]\.footprint: not a simple polygon: self-intersecting"),
    ({"zones": [{"id": "air", "polygon": [[0, 0], [1, 0], [2, 0]]}]},
     r"^f: zones\[0\] \('air'\)\.polygon: not a simple polygon|no area"),
    ({"buildings": [{"footprint": [[0, 0], [1, 0]], "height_m": 5}]}, r"buildings\[0\]\.footprint"),
    ({"buildings": [{"footprint": box(0, 0, 5, 5), "height_m": 0}]}, r"^f: buildings\[0\]\.height_m"),
    ({"buildings": [{"footprint": box(0, 0, 5, 5)}]}, r"^f: buildings\[0\]: missing key \"height_m\""),
    ({"zones": [{"polygon": box(900, 900, 200, 200)}]}, r"^f: zone 0 covers the depot \(1000, 1000\)$"),
    ({"buildings": [{"id": "b", "footprint": box(490, 490, 20, 20), "height_m": 5}]},
     r"^f: hotspot 'a' at \(500, 500\) is inside building 0 \('b'\)$"),
    ({"zones": [{"polygon": box(490, 490, 20, 20), "ceiling_m": 300}]}, r"^f: hotspot 'a' .* inside zone 0"),
])
def test_bad_city_documents_give_one_line(extra, match) -> None:
    with pytest.raises(ScenarioError, match=match) as info:
        scenario_from_dict({**BASE, **extra}, source="f")
    assert "\n" not in str(info.value)


def test_city_document_without_version_loads() -> None:
    s = scenario_from_dict({**BASE, "zones": [{"polygon": box(490, 490, 20, 20), "ceiling_m": 100}]})
    assert s.zones[0].ceiling_m == 100.0 and not s.zones[0].blocks(s.uav.altitude_m)


def test_too_many_features_is_one_error(monkeypatch: pytest.MonkeyPatch) -> None:
    import uavai.network.city as city

    monkeypatch.setattr(city, "MAX_FEATURES", 2)
    doc = {**BASE, "buildings": [{"footprint": box(10 * k, 0, 5, 5), "height_m": 5} for k in range(3)]}
    with pytest.raises(ScenarioError, match=r"^f: buildings: 3 buildings and zones; at most 2 in all"):
        scenario_from_dict(doc, source="f")
    with pytest.raises(ScenarioError, match="3 buildings and 0 zones; at most 2 in all"):
        dataclasses.replace(random_scenario(2, seed=0),
                            buildings=tuple(Building(box(10 * k, 0, 5, 5), 5.0) for k in range(3)))
