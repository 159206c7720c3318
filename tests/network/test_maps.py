"""Maps of any kind and size: prefix stability, the paper's maps unchanged, areas and limits."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from uavai.cli import main
from uavai.errors import ScenarioError
from uavai.network.maps import (
    MAP_KINDS,
    MAX_MAP_HOTSPOTS,
    MapSpec,
    area_params,
    make_maps,
    parse_area,
)
from uavai.network.scenario import random_scenario
from uavai.params import ScenarioParams


def run(capsys: pytest.CaptureFixture, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("kind", ["test", "uniform", "clustered"])
def test_every_kind_is_prefix_stable_and_inside_the_shrunk_area(kind: str) -> None:
    p = area_params("5000x3000")
    big = MapSpec(kind).build(p, 3000)
    small = MapSpec(kind).build(p, 120)
    assert small.ids == big.ids[:120] and np.array_equal(small.centres, big.centres[:120])
    assert len(set(big.ids)) == 3000
    r = p.user_radius_m
    assert np.all(big.centres >= r) and np.all(big.centres[:, 0] <= 5000 - r)
    assert np.all(big.centres[:, 1] <= 3000 - r)


def test_the_paper_maps_are_unchanged() -> None:
    train, test = make_maps()
    grown = MapSpec("test").build(ScenarioParams(), 500)
    assert np.array_equal(grown.centres[:100], test.centres) and grown.ids[:100] == test.ids
    assert np.array_equal(MapSpec("train").build().centres, train.centres)
    # random_scenario on the test map draws exactly as it always did (choice of N out of 100)
    rng = np.random.default_rng(4)
    active = np.sort(rng.choice(100, size=30, replace=False))
    assert random_scenario(30, 4).ids == tuple(test.ids[i] for i in active)


def test_kinds_differ_and_clusters_are_tighter_than_uniform() -> None:
    p = ScenarioParams()
    maps = {k: MapSpec(k).build(p, 400) for k in ("test", "uniform", "clustered")}
    assert not np.allclose(maps["uniform"].centres, maps["test"].centres)

    def mean_nn(xy: np.ndarray) -> float:
        d = np.linalg.norm(xy[:, None] - xy[None], axis=2)
        np.fill_diagonal(d, np.inf)
        return float(d.min(axis=1).mean())

    assert mean_nn(maps["clustered"].centres) < 0.75 * mean_nn(maps["uniform"].centres)
    # the cluster parameters are honoured: one tight cluster
    one = MapSpec("clustered", clusters=1, cluster_sigma_m=20.0).build(p, 200)
    assert np.std(one.centres, axis=0).max() < 30


def test_random_scenario_of_ten_thousand_uniform_hotspots() -> None:
    s = random_scenario(10_000, 1, which="uniform", params=area_params("20000x20000"))
    assert s.n == 10_000 and len(set(s.ids)) == 10_000 and s.params.depot_x == 10_000
    assert np.all(np.isfinite(s.sum_rate_mbps)) and np.all(s.sum_rate_mbps > 0)


@pytest.mark.parametrize(("args", "message"), [
    ((MAX_MAP_HOTSPOTS + 1, 0), "hotspots: at most 100,000"),
    ((0, 0), "hotspots: expected an integer >= 1"),
    ((51, 0), "hotspots: expected 1..50 for the train map"),
])
def test_random_scenario_limits(args: tuple[int, int], message: str) -> None:
    which = "train" if args[0] == 51 else "test"
    with pytest.raises(ScenarioError, match=message):
        random_scenario(*args, which=which)


@pytest.mark.parametrize(("text", "message"), [
    ("5000", "expected WIDTHxHEIGHT"), ("axb", "expected WIDTHxHEIGHT"), ("-5x100", "positive finite"),
    ("nanx300", "positive finite"), ("150x3000", "more than twice the user radius"),
    ("1e9x1e3", r"\(200, 1e\+08\]"),
])
def test_bad_areas(text: str, message: str) -> None:
    with pytest.raises(ScenarioError, match=message):
        area_params(text)


def test_parse_area() -> None:
    assert parse_area("5000x3000") == (5000.0, 3000.0) and parse_area("2.5E3X1e3") == (2500.0, 1000.0)


def test_mapspec_checks() -> None:
    with pytest.raises(ScenarioError, match="map: expected one of test, train"):
        MapSpec("spiral")
    with pytest.raises(ScenarioError, match="clusters: expected an integer >= 1"):
        MapSpec("clustered", clusters=0)
    with pytest.raises(ScenarioError, match="cluster sigma"):
        MapSpec("clustered", cluster_sigma_m=float("nan"))
    import uavai.cli.scenario as cli_scenario
    import uavai.network.maps as maps

    assert (cli_scenario.MAP_KINDS, cli_scenario.MAX_MAP_HOTSPOTS, cli_scenario.DEFAULT_CLUSTERS) == (
        MAP_KINDS, MAX_MAP_HOTSPOTS, maps.DEFAULT_CLUSTERS)


def test_cli_scenario_of_ten_thousand_hotspots(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "big.json"
    code, text, err = run(capsys, "scenario", "--hotspots", "10000", "--map", "clustered",
                          "--area", "10000x8000", "--out", str(out))
    assert code == 0 and text == "" and "10000 hotspots of the clustered map" in err
    doc = json.loads(out.read_text())
    assert len(doc["hotspots"]) == 10_000
    assert doc["params"]["width_m"] == 10_000 and doc["depot"] == {"x": 5000.0, "y": 4000.0}


@pytest.mark.parametrize(("args", "message"), [
    (["--hotspots", "100001"], "error: --hotspots: expected 1..100,000, got 100,001"),
    (["--hotspots", "60", "--map", "train"], "error: --hotspots: expected 1..50 for the train map"),
    (["--hotspots", "10", "--map-size", "5"], "error: --hotspots: expected 1..5 for the test map, got 10"),
    (["--hotspots", "10", "--area", "10x10"], "error: --area: each side must be in (200, 1e+08] m"),
    (["--hotspots", "10", "--area", "big"], "error: --area: expected WIDTHxHEIGHT"),
    (["--hotspots", "10", "--map", "clustered", "--clusters", "0"], "error: --clusters: expected 1..100,000"),
    (["--hotspots", "10", "--map", "clustered", "--cluster-sigma", "inf"], "error: --cluster-sigma:"),
    (["--hotspots", "10", "--map-size", "200000"], "error: --map-size: expected 1..100,000"),
])
def test_cli_scenario_refuses_cleanly(tmp_path: Path, capsys: pytest.CaptureFixture, args: list[str],
                                      message: str) -> None:
    code, out, err = run(capsys, "scenario", *args, "--out", str(tmp_path / "x.json"))
    assert code == 2 and out == "" and err.count("\n") == 1 and err.startswith(message), err
    assert not (tmp_path / "x.json").exists()


def test_cli_scenario_events_on_a_uniform_map(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "dyn.json"
    code, _, err = run(capsys, "scenario", "--hotspots", "40", "--map", "uniform", "--map-size", "60",
                       "--appear", "5", "--out", str(out))
    assert code == 0 and err.startswith(f"wrote {out}: ") and err.count("\n") == 1
    doc = json.loads(out.read_text())
    uniform = MapSpec("uniform").build(ScenarioParams(), 60)
    appeared = [e["id"] for e in doc["events"] if e["kind"] == "appear"]
    assert len(appeared) == 5 and set(appeared) <= set(uniform.ids)


def test_the_paper_maps_are_made_once_and_read_only() -> None:
    import numpy as np

    from uavai.network.maps import make_maps
    from uavai.params import ScenarioParams

    train, test = make_maps()
    again = make_maps(ScenarioParams())
    assert again[1] is test and again[0] is train                   # one per parameter set
    with pytest.raises(ValueError):
        test.centres[0, 0] = 0.0                                    # shared, so never changed in place
    other = make_maps(ScenarioParams(map_seed=7))[1]
    assert not np.array_equal(other.centres, test.centres)
