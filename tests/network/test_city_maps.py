"""Generated cities and GeoJSON cities (uavai.network.city_maps, city_geojson; docs/city.md)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
import shapely

from uavai.cli import main
from uavai.cli import scenario as cli_scenario
from uavai.errors import ScenarioError
from uavai.network.city_geojson import EARTH_RADIUS_M, lonlat_to_metres, read_geojson
from uavai.network.city_maps import (
    CITY_ENVIRONMENTS,
    MIN_BUILDING_M,
    STREET_MARGIN_M,
    CitySpec,
    city_scenario,
)
from uavai.network.scenario import ScenarioParams
from uavai.network.scenario_io import load_scenario, scenario_to_dict


def run(capsys: pytest.CaptureFixture, *args) -> tuple[int, str, str]:
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_environments_restated_in_the_cli() -> None:
    assert cli_scenario.CITY_ENVIRONMENTS == tuple(CITY_ENVIRONMENTS)


@pytest.mark.parametrize("env", list(CITY_ENVIRONMENTS))
def test_the_grid_has_the_itu_parameters(env: str) -> None:
    """Built-up share alpha and buildings per km^2 beta of the generated grid, measured with shapely,
    match the environment's (up to the cells cut off at the border of the area)."""
    bu = CITY_ENVIRONMENTS[env]
    params = ScenarioParams(width_m=3000.0, height_m=3000.0, depot_x=1500.0, depot_y=1500.0)
    s = city_scenario(5, 0, spec=CitySpec(environment=env), params=params)
    polys = shapely.polygons([b.footprint for b in s.buildings])
    pitch = bu.building_m + bu.street_m
    covered = shapely.union_all(polys).area
    # the grid's full cells: a square of whole pitches
    n_side = math.sqrt(len(s.buildings))
    assert n_side == int(n_side)
    assert covered / (n_side * pitch) ** 2 == pytest.approx(bu.alpha, rel=1e-9)
    assert len(s.buildings) / (n_side * pitch / 1000) ** 2 == pytest.approx(bu.beta, rel=1e-9)
    assert len(s.buildings) == pytest.approx(bu.beta * 9.0, rel=0.1)
    heights = np.array([b.height_m for b in s.buildings])
    assert heights.min() >= MIN_BUILDING_M
    # Rayleigh(gamma) mean gamma sqrt(pi/2) (raised at the floor): within 5 % on >= 900 buildings
    assert heights.mean() == pytest.approx(bu.gamma_m * math.sqrt(math.pi / 2), rel=0.05)


def test_generator_is_deterministic_and_places_people_in_the_streets() -> None:
    spec = CitySpec(zones=6, zone_ceiling_m=150.0)
    a, b = city_scenario(40, 7, spec=spec), city_scenario(40, 7, spec=spec)
    assert json.dumps(scenario_to_dict(a)) == json.dumps(scenario_to_dict(b))
    c = city_scenario(40, 8, spec=spec)
    assert not np.array_equal(a.centres, c.centres)
    assert len(a.zones) == 6 and all(z.ceiling_m == 150.0 for z in a.zones)
    footprints = shapely.union_all(shapely.polygons([x.footprint for x in a.buildings]))
    zones = shapely.union_all(shapely.polygons([z.polygon for z in a.zones]))
    centres = shapely.points(a.centres)
    assert (shapely.distance(footprints, centres) >= STREET_MARGIN_M - 1e-9).all()
    assert not shapely.intersects(zones, centres).any()
    assert not shapely.intersects(footprints, shapely.points(a.users.xy)).any()
    # zones neither overlap nor cover the depot; users keep their hotspot's disk
    for i, z in enumerate(a.zones):
        assert not shapely.Polygon(z.polygon).covers(shapely.Point(a.depot))
        for w in a.zones[i + 1:]:
            assert not shapely.Polygon(z.polygon).intersects(shapely.Polygon(w.polygon))
    off = np.hypot(*(a.users.xy - a.centres[a.users.hotspot]).T)
    assert off.max() <= a.params.user_radius_m + 1e-9


def test_the_cli_writes_a_city_that_loads(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "city.json"
    code, text, err = run(capsys, "scenario", "--map", "city", "--hotspots", "12", "--zones", "3",
                          "--area", "1000x800", "--altitude", "60", "--out", str(out))
    assert code == 0 and text == "" and err.count("\n") == 1, err       # the note of the file, on stderr
    assert "12 hotspots in the streets of a generated urban city" in err
    s = load_scenario(out)
    assert (s.n, len(s.zones), s.uav.altitude_m, s.params.width_m) == (12, 3, 60.0, 1000.0)
    again = tmp_path / "again.json"
    run(capsys, "scenario", "--map", "city", "--hotspots", "12", "--zones", "3", "--area", "1000x800",
        "--altitude", "60", "--out", str(again))
    assert again.read_bytes() == out.read_bytes()


@pytest.mark.parametrize(("args", "message"), [
    (["--map", "city", "--busy-share", "0.5"], "error: --busy-share: not available with --map city"),
    (["--map", "city", "--appear", "1001"], "error: appear: 1001 events asked for but only 1000"),
    (["--map", "city", "--disappear", "4"], "error: disappear: 4 events asked for but only 3 active"),
    (["--map", "city", "--map-size", "9"], "error: --map-size: not available with --map city"),
    (["--zones", "2"], "error: --zones and --zone-ceiling: a generated city's (add --map city)"),
    (["--map", "city", "--zones", "500", "--area", "500x500"], "error: --zones 500: only"),
])
def test_cli_city_refusals(tmp_path: Path, capsys: pytest.CaptureFixture, args: list[str],
                           message: str) -> None:
    out = tmp_path / "x.json"
    code, text, err = run(capsys, "scenario", "--hotspots", "3", *args, "--out", str(out))
    assert code == 2 and text == "" and err.startswith(message), err
    assert err.count("\n") == 1 and not out.exists()


def test_city_events_are_in_the_streets_outdoors_and_seeded(tmp_path: Path, capsys: pytest.CaptureFixture
                                                            ) -> None:
    import shapely

    from uavai.network.city_maps import STREET_MARGIN_M, CitySpec, city_events, city_scenario
    from uavai.network.events import APPEAR, DISAPPEAR, USERS

    s = city_scenario(15, 4, spec=CitySpec(zones=3))
    e = city_events(s, 4, n_appear=4, n_disappear=2, n_users=3)
    kinds = [x.kind for x in e]
    assert (kinds.count(APPEAR), kinds.count(DISAPPEAR), kinds.count(USERS)) == (4, 2, 3)
    blocks = shapely.union_all([shapely.Polygon(b.footprint) for b in s.buildings])
    zones = shapely.union_all([shapely.Polygon(z.polygon) for z in s.zones])
    for x in e:
        if x.kind == APPEAR:
            assert x.hotspot.startswith("new") and x.hotspot not in s.ids
            assert blocks.distance(shapely.Point(x.centre)) >= STREET_MARGIN_M - 1e-9
            assert not zones.contains(shapely.Point(x.centre))
        if x.kind in (APPEAR, USERS):                   # every user outdoors
            assert len(x.user_xy) and not shapely.intersects_xy(blocks, *x.user_xy.T).any()
        assert 0 <= x.time_s <= float(s.service_s.sum())
    again = city_events(s, 4, n_appear=4, n_disappear=2, n_users=3)
    assert again.to_list() == e.to_list()
    # the scenario is the same with or without events; the file carries them; a mission flies them
    out, plain = tmp_path / "c.json", tmp_path / "p.json"
    base = ["scenario", "--map", "city", "--hotspots", "15", "--zones", "3", "--seed", "4"]
    code, _, err = run(capsys, *base, "--appear", "4", "--disappear", "2", "--users-change", "3",
                       "--out", str(out))
    assert code == 0 and ", 9 events" in err, err
    run(capsys, *base, "--out", str(plain))
    with_events, without = load_scenario(out), load_scenario(plain)
    assert np.array_equal(with_events.centres, without.centres)
    from uavai.network.scenario_io import load_scenario_document

    mine = city_events(with_events, 4, n_appear=4, n_disappear=2, n_users=3)   # the file's city, its LoS
    assert load_scenario_document(out)[1]["events"] == mine.to_list()
    code, text, err = run(capsys, "mission", str(out), "--method", "optimizer", "--json")
    assert code == 0, err
    import json

    flown = json.loads(text)
    appeared = {x.hotspot for x in mine if x.kind == APPEAR}
    assert appeared <= set(flown["served"])                # each one appears during the flight, is served
    assert all(m["reason"] == "vanished before service" for m in flown["missed"])


# ------------------------------------------------------------------------------------------- GeoJSON

def square(lon: float, lat: float, d: float = 0.0004) -> list[list[float]]:
    return [[lon, lat], [lon + d, lat], [lon + d, lat + d], [lon, lat + d], [lon, lat]]


def feature(props: dict, coords, kind: str = "Polygon", fid: str | None = None) -> dict:
    out = {"type": "Feature", "properties": props, "geometry": {"type": kind, "coordinates": coords}}
    if fid is not None:
        out["id"] = fid
    return out


def collection(*features: dict) -> dict:
    return {"type": "FeatureCollection", "features": list(features)}


GOOD = collection(
    feature({"building": "yes", "height": "21 m"}, [square(2.350, 48.850)], fid="way/1"),
    feature({"building": "yes", "building:levels": 4}, [square(2.352, 48.850)]),
    feature({"building": "yes"}, [[square(2.354, 48.851)], [square(2.356, 48.851)]], "MultiPolygon", "way/3"),
    feature({"no_fly": True, "ceiling_m": 120, "name": "palace"}, [square(2.358, 48.853, 0.002)]),
    feature({"no_fly": True}, [square(2.346, 48.846, 0.001)]),
    feature({"highway": "primary"}, [[2.35, 48.85], [2.36, 48.86]], "LineString"),
    feature({"leisure": "park"}, [square(2.345, 48.855)]),
)


def test_geojson_import(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = tmp_path / "city.geojson"
    path.write_text(json.dumps(GOOD))
    city = read_geojson(path)
    assert [b.height_m for b in city.buildings] == [21.0, 12.0, 10.0, 10.0]
    assert [b.id for b in city.buildings] == ["way/1", None, "way/3#0", "way/3#1"]
    assert [(z.id, z.ceiling_m) for z in city.zones] == [("palace", 120.0), (None, None)]
    assert city.skipped == 2
    # a square of 0.0004 degrees: 0.0004 R pi / 180 tall, that times cos(lat) wide
    side = 0.0004 * math.pi / 180 * EARTH_RADIUS_M
    fp = city.buildings[0].footprint
    assert np.ptp(fp[:, 1]) == pytest.approx(side, rel=1e-9)
    lat0 = (48.846 + 48.855) / 2     # the centre of the bounding box of the polygons read
    assert np.ptp(fp[:, 0]) == pytest.approx(side * math.cos(math.radians(lat0)), rel=1e-9)
    every = np.concatenate([b.footprint for b in city.buildings] + [z.polygon for z in city.zones])
    top = np.array([city.width_m, city.height_m]) - 100.0           # the area in whole metres
    assert every.min() == pytest.approx(100.0)
    assert ((top - 1 < every.max(axis=0)) & (every.max(axis=0) <= top)).all()
    out = tmp_path / "s.json"
    code, text, err = run(capsys, "scenario", "--city", str(path), "--hotspots", "6", "--out", str(out))
    assert code == 0 and text == "" and err.count("\n") == 1, err
    assert "4 buildings, 2 zones, 2 other features skipped" in err
    s = load_scenario(out)
    assert len(s.buildings) == 4 and s.n == 6


def test_local_projection_against_the_haversine_distance() -> None:
    rng = np.random.default_rng(0)
    origin = (10.0, 50.0)
    pts = np.array(origin) + rng.uniform(-0.03, 0.03, size=(200, 2))     # ~ +- 2 to 3 km
    xy = lonlat_to_metres(pts, origin)
    lon, lat = np.radians(pts.T)
    lon0, lat0 = np.radians(origin)
    hav = (np.sin((lat - lat0) / 2) ** 2 + np.cos(lat) * np.cos(lat0) * np.sin((lon - lon0) / 2) ** 2)
    geodesic = 2 * EARTH_RADIUS_M * np.arcsin(np.sqrt(hav))
    assert np.abs(np.hypot(*xy.T) / geodesic - 1).max() < 2e-3


def test_geojson_in_metres(tmp_path: Path) -> None:
    path = tmp_path / "m.geojson"
    path.write_text(json.dumps(collection(feature({"height": 30}, [[[0, 0], [20, 0], [20, 20], [0, 20]]]))))
    city = read_geojson(path, units="m")
    assert city.buildings[0].footprint.min(axis=0).tolist() == [100.0, 100.0]
    assert (city.width_m, city.height_m) == (220.0, 220.0)
    odd = [[[0, 0], [20.5, 0], [20.5, 20], [0, 20]]]
    path.write_text(json.dumps(collection(feature({"height": 30}, odd))))
    assert read_geojson(path, units="m").width_m == 221.0               # whole metres
    with pytest.raises(ScenarioError, match="beyond longitude/latitude range; a file in metres needs"):
        path.write_text(json.dumps(collection(feature({"height": 30}, [[[0, 0], [200, 0], [200, 200]]]))))
        read_geojson(path)


BAD = {
    "bowtie": (collection(feature({"building": "yes"}, [[[0, 0], [0.001, 0.001], [0.001, 0], [0, 0.001]]],
                                  fid="w9")),
               r"features\[0\] \('w9'\): geometry: not a simple polygon: self-intersecting"),
    "two_vertices": (collection(feature({"height": 5}, [[[0, 0], [0.001, 0], [0, 0]]])),
                     r"features\[0\]: geometry: 2 vertices"),
    "bad_height": (collection(feature({"height": "tall"}, [square(0, 0)])),
                   r"features\[0\]: property 'height': expected a number of metres, got \"tall\""),
    "negative_height": (collection(feature({"height": -3}, [square(0, 0)])),
                        r"features\[0\]: property 'height': expected a number in \(0, 10000\]"),
    "bad_ceiling": (collection(feature({"no_fly": True, "ceiling_m": "high"}, [square(0, 0)])),
                    r"features\[0\]: property 'ceiling_m': expected a number"),
    "no_fly_point": (collection(feature({"no_fly": True}, [0, 0], "Point")),
                     r"features\[0\]: a no-fly zone needs a Polygon or MultiPolygon geometry"),
    "no_fly_text": (collection(feature({"no_fly": "yes"}, [square(0, 0)])),
                    r"features\[0\]: property 'no_fly': expected true or false"),
    "strings": (collection(feature({"height": 5}, [[["a", "b"], [1, 2], [3, 4]]])),
                r"features\[0\]: geometry: coordinates must be \[x, y\] numbers"),
    "nan": (collection(feature({"height": 5}, [[[0, 0], [float("nan"), 0], [0, 0.001]]])),
            r"features\[0\]: geometry: a coordinate is not a finite number"),
    "empty": (collection(feature({"height": 5}, [], "Polygon")), r"features\[0\]: geometry: a Polygon needs"),
    "nothing": (collection(feature({"highway": "x"}, [[0, 0], [1, 1]], "LineString")),
                r"no building or no-fly zone"),
    "not_geojson": ({"type": "Topology"}, r"expected a GeoJSON FeatureCollection or Feature"),
    "not_feature": ({"type": "FeatureCollection", "features": [{"type": "Polygon"}]},
                    r"features\[0\]: expected a GeoJSON Feature"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_geojson_is_one_error_line(tmp_path: Path, capsys: pytest.CaptureFixture, name: str) -> None:
    doc, pattern = BAD[name]
    path = tmp_path / f"{name}.geojson"
    path.write_text(json.dumps(doc))
    out = tmp_path / "s.json"
    code, text, err = run(capsys, "scenario", "--city", str(path), "--hotspots", "2", "--out", str(out))
    assert code == 2 and text == "", err
    assert err.startswith(f"error: {path}: ") and err.count("\n") == 1, err
    assert re.search(pattern, err), err
    assert not out.exists()


def test_geojson_refusals(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    path = tmp_path / "c.geojson"
    path.write_text("{not json")
    code, _, err = run(capsys, "scenario", "--city", str(path), "--hotspots", "2",
                       "--out", str(tmp_path / "s.json"))
    assert code == 2 and "not valid JSON" in err
    path.write_text(json.dumps(GOOD))
    code, _, err = run(capsys, "scenario", "--city", str(path), "--map", "city", "--hotspots", "2",
                       "--out", str(tmp_path / "s.json"))
    assert code == 2 and err.startswith("error: --map: not available with --city"), err


def test_the_shipped_example_city(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """examples/city.geojson (docs/city.md): 60 buildings (heights, levels, the default), a no-fly zone and
    a road that is skipped."""
    path = Path(__file__).resolve().parents[2] / "examples" / "city.geojson"
    out = tmp_path / "s.json"
    code, text, err = run(capsys, "scenario", "--city", path, "--hotspots", "8", "--out", out)
    assert code == 0 and text == "" and err.count("\n") == 1, err       # the file's note, on stderr
    assert "60 buildings, 1 zones, 1 other features skipped" in err
    s = load_scenario(out)
    assert s.zones[0].id == "relation/1" and s.channel.los_source == "buildings"
