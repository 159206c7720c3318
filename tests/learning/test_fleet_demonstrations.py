"""Fleet demonstrations (docs/fleet.md): fleet-optimizer words, one per UAV, and the world model of them."""

from __future__ import annotations

import numpy as np
import pytest

from uavai.errors import ParameterError
from uavai.learning.demonstrations import FLEET_DEMONSTRATOR, _key_dict, make_demonstrations
from uavai.learning.world_model import learn_world_model
from uavai.params import ChannelParams, ScenarioParams, TSPWPParams, UAVParams
from uavai.routing import FleetProblem, Problem, fleet_metrics, solve_fleet


@pytest.fixture(scope="module")
def fleet_demos():
    return make_demonstrations(12, 3, workers=1, progress=False, uavs=2)


def _examples(demos) -> dict[tuple[int, ...], list[int]]:
    """Rows grouped by example (its active hotspots; two examples with the same 10 of 50 are unlikely)."""
    groups: dict[tuple[int, ...], list[int]] = {}
    for row, act in enumerate(demos.active):
        groups.setdefault(tuple(act.tolist()), []).append(row)
    return groups


def test_each_uav_route_is_a_word_of_an_optimal_fleet_plan(fleet_demos) -> None:
    d = fleet_demos
    assert (d.uavs, d.examples, d.hotspots, d.solver) == (2, 12, 10, FLEET_DEMONSTRATOR)
    assert d.m == len(d.words) <= 24 and bool(np.all(d.lengths > 0))
    groups = _examples(d)
    assert len(groups) == 12
    depot = np.array([d.scenario.depot_x, d.scenario.depot_y])
    checked = 0
    for rows in groups.values():
        assert len(rows) <= 2
        visited = np.concatenate([d.routes[r, :d.lengths[r]] for r in rows])
        assert len(set(visited.tolist())) == len(visited)                       # disjoint words
        assert set(visited.tolist()) <= set(d.active[rows[0]].tolist())
        for r in rows:
            word = d.routes[r, :d.lengths[r]]
            assert len(word) == 1 or word[0] < word[-1]                           # canonical orientation
        if len(visited) < d.hotspots:
            continue                   # a prize drop: the dropped hotspot's rate is not recorded
        # the recorded hotspots as a fleet problem: the words' makespan is the exact optimum
        rate = np.concatenate([d.rate_mbps[r, :d.lengths[r]] for r in rows])
        serv = np.concatenate([d.service_s[r, :d.lengths[r]] for r in rows])
        problem = Problem(depot, d.map_centres[visited], rate, serv, d.uav.speed_mps, d.weights)
        fp = FleetProblem(problem, np.tile(depot, (2, 1)))
        pos = {int(h): i for i, h in enumerate(visited)}
        words = [np.array([pos[int(h)] for h in d.routes[r, :d.lengths[r]]], dtype=np.int64) for r in rows]
        words += [np.zeros(0, dtype=np.int64)] * (2 - len(words))
        best = solve_fleet(fp, "exact").metrics.makespan_s
        assert fleet_metrics(fp, words).makespan_s == pytest.approx(best, rel=1e-9)
        checked += 1
    assert checked >= 6


def test_cache_round_trip_and_single_uav_keys_unchanged(tmp_path, fleet_demos) -> None:
    a = make_demonstrations(12, 3, workers=1, progress=False, uavs=2, cache_dir=tmp_path)
    b = make_demonstrations(12, 3, workers=1, progress=False, uavs=2, cache_dir=tmp_path)
    for x in (a, b):
        assert (x.uavs, x.examples, x.m) == (2, 12, fleet_demos.m)
        assert np.array_equal(x.routes, fleet_demos.routes) and x.words == fleet_demos.words
    # a one-UAV key is what it was before fleets (old caches and model headers still match)
    key = _key_dict(5, 0, 5, ScenarioParams(), UAVParams(), ChannelParams(), TSPWPParams())
    assert "uavs" not in key and "uavs" not in make_demonstrations(3, 0, workers=1, progress=False).meta()
    assert fleet_demos.meta()["uavs"] == 2 and fleet_demos.meta()["m"] == 12


def test_the_world_model_learns_from_fleet_words(fleet_demos) -> None:
    world = learn_world_model(fleet_demos)
    assert int(world.word_counts.sum()) == fleet_demos.m
    assert world.meta["demonstrations"]["uavs"] == 2
    assert set(world.dictionary) == set(fleet_demos.words)
    assert world.counts[0].sum() == fleet_demos.m               # every word leaves the depot once


@pytest.mark.parametrize("kwargs, match", [
    ({"uavs": 2, "solver": "two-opt"}, "fleet optimizer"),
    ({"uavs": 0}, "uavs"),
    ({"uavs": 65}, "uavs"),
    ({"uavs": 2, "hotspots": 51}, "hotspots per example"),
    ({"hotspots": 13}, "hotspots per example"),
])
def test_bad_fleet_parameters(kwargs, match) -> None:
    with pytest.raises(ParameterError, match=match):
        make_demonstrations(2, 0, workers=1, progress=False, **kwargs)


def test_train_uavs_writes_a_fleet_model_that_fleet_ain_plans_with(tmp_path, capsys) -> None:
    from uavai.cli import main
    from uavai.learning.model_io import load_model
    from uavai.network.scenario import random_scenario
    from uavai.planners.fleet import make_fleet_planner

    model = tmp_path / "fleet.npz"
    assert main(["train", "--examples", "8", "--uavs", "3", "--workers", "1", "--no-progress",
                 "--out", str(model)]) == 0
    out = capsys.readouterr().out
    assert "words of 8 fleet examples (3 UAVs, fleet optimizer, seed 0)" in out
    bundle = load_model(model)
    assert bundle.meta["uavs"] == 3 and bundle.meta["demonstrator"] == FLEET_DEMONSTRATOR
    assert bundle.meta["words"] == int(bundle.world.word_counts.sum())
    assert bundle.world.meta["demonstrations"]["hotspots"] == 15
    scenario = random_scenario(20, 1)
    for method in ("ain", "ql"):
        planner = make_fleet_planner(method, bundle, seed=0)
        routes = planner.plan_fleet(scenario, np.tile(scenario.depot, (3, 1)))
        assert sorted(np.concatenate(routes).tolist()) == list(range(20))
    assert main(["train", "--examples", "3", "--uavs", "2", "--demonstrator", "two-opt",
                 "--out", str(model)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --demonstrator: fleet examples (--uavs 2)") and err.count("\n") == 1


def test_fleet_demonstrations_are_the_same_for_any_worker_count(monkeypatch) -> None:
    import uavai.learning.demonstrations as dm

    monkeypatch.setattr(dm, "CHUNK", 3)          # three chunks of 3, 3 and 2 examples
    one = make_demonstrations(8, 5, workers=1, progress=False, uavs=2)
    two = make_demonstrations(8, 5, workers=2, progress=False, uavs=2)
    assert one.words == two.words and one.m >= 8
    for name in ("routes", "rate_mbps", "service_s", "active"):
        assert np.array_equal(getattr(one, name), getattr(two, name))
