"""ain: global least-surprise insertion, refinement on predicted times, near-optimal routes, CLI."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from uavai.learning.demonstrations import make_demonstrations
from uavai.learning.world_model import learn_world_model
from uavai.network.scenario import random_scenario
from uavai.planners import make_planner
from uavai.planners.active_inference import (
    _global_insertion,
    _global_insertion_cached,
    expected_free_energy,
    insert_least_surprise,
    insert_least_surprise_parts,
    insertion_surprise,
    pooled_tables,
    predicted_time_cost,
    predicted_word_time,
    word_prediction,
)
from uavai.planners.ain import AInPlanner
from uavai.routing import Problem, route_metrics, solve, validate_route


@pytest.fixture(scope="module")
def world():
    return learn_world_model(make_demonstrations(200, 2, workers=1, progress=False))


@pytest.mark.parametrize("mode", ["pooled", "generalized"])
def test_global_insertion_takes_the_least_surprise_pair(world, mode):
    sc = random_scenario(14, 6)
    mean, cov = world.node_tables(sc.ids, sc.centres, sc.depot, mode=mode)
    seq = np.array([0, 2, 5, 9, 0])
    pending = [1, 4, 7, 11, 13]
    got = insert_least_surprise(mean, cov, seq, np.array(pending), world.obs_var)
    # independent replay: at each step evaluate every (letter, edge) pair with the numpy eq. 7
    cur = seq.copy()
    todo = list(pending)
    while todo:
        scores = [(float(u), k, t) for k in todo
                  for t, u in enumerate(insertion_surprise(mean, cov, cur, k, world.obs_var))]
        _, k, t = min(scores)
        cur = np.insert(cur, t + 1, k)
        todo.remove(k)
    assert got.tolist() == cur.tolist()


def _pooled_tables(n: int, rng: np.random.Generator, positive_corr: bool):
    """Random tables with the pooled structure: entry [a, b] = [R_a, tau_a + c_ab], covariance of a."""
    pts = rng.uniform(0, 1, (n, 2))
    flight = np.hypot(*(pts[:, None] - pts[None]).transpose(2, 0, 1))
    lm = np.c_[rng.uniform(0.1, 1, n), rng.uniform(0.01, 0.1, n)]
    half = rng.normal(size=(n, 2, 2)) * 0.05
    lc = half @ half.transpose(0, 2, 1) + 1e-4 * np.eye(2)
    if positive_corr:                        # the quadratic's minimum can lie beyond the least detour
        lc[:, 0, 1] = lc[:, 1, 0] = np.abs(lc[:, 0, 1])
    mean = np.empty((n, n, 2))
    mean[:, :, 0] = lm[:, 0][:, None]
    mean[:, :, 1] = lm[:, 1][:, None] + flight
    return mean, np.broadcast_to(lc[:, None], (n, n, 2, 2)).copy()


@pytest.mark.parametrize("seed", range(40))
def test_cached_insertion_kernel_equals_the_plain_one(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 90))
    mean, cov = _pooled_tables(n, rng, seed % 2 == 1)
    if seed % 5 == 0:                        # ties: duplicate places
        mean[:, 3 % n, 1] = mean[:, 1, 1]
        mean[3 % n, :, 1] = mean[1, :, 1]
    perm = rng.permutation(np.arange(1, n))
    m = int(rng.integers(0, n - 1))
    seq = np.r_[0, perm[:m], 0].astype(np.int64)
    pending = perm[m:].astype(np.int64)
    obs_var = float(rng.choice([1e-4, 1e-2, 1.0]))
    plain = _global_insertion(mean, cov, seq, pending, obs_var)
    assert np.array_equal(_global_insertion_cached(mean, cov, np.zeros((0, 2)), 1.0, seq, pending, obs_var),
                          plain)
    assert np.array_equal(insert_least_surprise(mean, cov, seq, pending, obs_var), plain)


@pytest.mark.parametrize("seed", range(30))
def test_insertion_on_factored_tables_equals_the_plain_kernel(seed):
    # the kernel on points + letter parts (no n x n array) picks the same pairs as the plain O(N^3)
    # kernel on the tables those parts stand for
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(3, 80))
    pts = rng.uniform(0, 2000, (n, 2))
    if seed % 5 == 0:                        # ties: duplicate places
        pts[3 % n] = pts[1]
    lm = np.c_[rng.uniform(0.1, 1, n), rng.uniform(0.01, 0.1, n)]
    half = rng.normal(size=(n, 2, 2)) * 0.05
    lc = half @ half.transpose(0, 2, 1) + 1e-4 * np.eye(2)
    if seed % 2:
        lc[:, 0, 1] = lc[:, 1, 0] = np.abs(lc[:, 0, 1])
    unit = float(rng.uniform(500, 5000))
    perm = rng.permutation(np.arange(1, n))
    m = int(rng.integers(0, n - 1))
    seq = np.r_[0, perm[:m], 0].astype(np.int64)
    pending = perm[m:].astype(np.int64)
    obs_var = float(rng.choice([1e-4, 1e-2, 1.0]))
    mean, cov = pooled_tables(pts, lm, lc, unit)
    assert np.array_equal(insert_least_surprise_parts(pts, lm, lc, unit, seq, pending, obs_var),
                          _global_insertion(mean, cov, seq, pending, obs_var))


def test_node_parts_are_the_pooled_tables(world):
    sc = random_scenario(30, 4)
    start = np.array([321.0, 1234.0])
    mean, cov = world.node_tables(sc.ids, sc.centres, sc.depot, mode="pooled", start_xy=start)
    pts, lm, lc = world.node_parts(sc.ids, sc.centres, sc.depot, start_xy=start)
    m2, c2 = pooled_tables(pts, lm, lc, world.flight_unit)
    assert np.array_equal(m2[:, :, 0], mean[:, :, 0]) and np.array_equal(c2, cov)
    assert np.allclose(m2[:, :, 1], mean[:, :, 1], rtol=1e-14, atol=0)      # flight: last bit at most
    assert predicted_word_time(pts, lm, world.flight_unit, np.r_[0, 1:31, 0]) == pytest.approx(
        expected_free_energy(mean, cov, np.r_[0, 1:31, 0]), rel=1e-12)


def test_cached_insertion_on_a_learned_model_equals_the_plain_one(world):
    sc = random_scenario(60, 3)
    mean, cov = world.node_tables(sc.ids, sc.centres, sc.depot, mode="pooled")
    seq = np.array([0, 5, 17, 30, 0])
    pending = np.array([v for v in range(1, 61) if v not in (5, 17, 30)])
    assert np.array_equal(_global_insertion_cached(mean, cov, np.zeros((0, 2)), 1.0, seq, pending,
                                                   world.obs_var),
                          _global_insertion(mean, cov, seq, pending, world.obs_var))
    pts, lm, lc = world.node_parts(sc.ids, sc.centres, sc.depot)
    mean, cov = pooled_tables(pts, lm, lc, world.flight_unit)
    assert np.array_equal(insert_least_surprise_parts(pts, lm, lc, world.flight_unit, seq, pending,
                                                      world.obs_var),
                          _global_insertion(mean, cov, seq, pending, world.obs_var))


def test_predicted_time_cost_differs_from_completion_time_by_a_constant(world):
    sc = random_scenario(9, 2)
    mean, cov = world.node_tables(sc.ids, sc.centres, sc.depot, mode="pooled")
    cost = predicted_time_cost(mean)
    assert np.allclose(cost, cost.T)
    gaps = []
    for perm in itertools.islice(itertools.permutations(range(1, 10)), 0, 4000, 97):
        seq = np.array([0, *perm, 0])
        tour = cost[seq[:-1], seq[1:]].sum()
        gaps.append(expected_free_energy(mean, cov, seq) - tour)
        assert word_prediction(mean, cov, seq)[0][1] == pytest.approx(expected_free_energy(mean, cov, seq))
    assert np.ptp(gaps) < 1e-9


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_near_optimal_at_ten_hotspots(world, seed):
    sc = random_scenario(10, 100 + seed)
    problem = Problem.from_scenario(sc)
    best = solve(problem, "exact").metrics.distance_m
    got = route_metrics(problem, make_planner("ain", world, seed=0).plan(sc)).distance_m
    literal = route_metrics(problem, make_planner("ain-paper", world, seed=0).plan(sc)).distance_m
    assert got <= 1.02 * best
    assert got <= literal + 1e-6


@pytest.mark.parametrize("options", [
    {"reference": "levenshtein"}, {"reference": "none"}, {"mode": "generalized"},
    {"insertion": "ordered"}, {"refine": False}, {"max_kicks": 0}, {"replan_refine": False},
])
def test_every_ablation_switch_plans_valid_routes(world, options):
    sc = random_scenario(25, 7)
    planner = make_planner("ain", world, seed=1, **options)
    route = validate_route(planner.plan(sc), sc.n)
    assert sorted(route.tolist()) == list(range(sc.n))
    again = validate_route(planner.replan(sc, np.array([500.0, 500.0]), route[:-4], route[-4:]), sc.n)
    assert sorted(again.tolist()) == list(range(sc.n))


def test_replan_refinement_does_not_lengthen(world):
    sc = random_scenario(40, 8)
    planner = AInPlanner(world, seed=0)
    route = planner.plan(sc)
    start = np.array([1500.0, 300.0])
    plain = AInPlanner(world, seed=0, replan_refine=False).replan(sc, start, route[6:], route[:6])
    refined = planner.replan(sc, start, route[6:], route[:6])
    pts = np.vstack([sc.depot, sc.centres])

    def length(r):
        seq = np.vstack([start, pts[r + 1], sc.depot])
        return np.linalg.norm(np.diff(seq, axis=0), axis=1).sum()

    assert length(refined) <= length(plain) + 1e-6


def test_same_seed_same_plan(world):
    sc = random_scenario(50, 1)
    a = make_planner("ain", world, seed=4).plan(sc)
    assert np.array_equal(a, make_planner("ain", world, seed=4).plan(sc))


def test_bad_options(world):
    from uavai.errors import ParameterError

    with pytest.raises(ParameterError, match="reference"):
        AInPlanner(world, reference="best")
    with pytest.raises(ParameterError, match="max_kicks"):
        AInPlanner(world, max_kicks=-1)
    with pytest.raises(ParameterError, match="max_kicks"):
        AInPlanner(world, max_kicks=True)                 # not 1 kick
    for flag in ("refine", "replan_refine"):
        with pytest.raises(ParameterError, match=flag):
            AInPlanner(world, **{flag: "no"})             # a non-empty string would mean True
    with pytest.raises(ParameterError, match="mode"):
        make_planner("ain-paper", world, mode="exact")
    from uavai.planners.base import PlannerError

    with pytest.raises(PlannerError, match="world model"):
        make_planner("ain", None)


def test_cli_train_and_plan(tmp_path, capsys):
    from uavai.cli import main

    model = tmp_path / "model.npz"
    assert main(["train", "--examples", "120", "--seed", "1", "--workers", "1", "--no-progress",
                 "--out", str(model)]) == 0
    capsys.readouterr()
    scenario = tmp_path / "mine.json"
    scenario.write_text(json.dumps({"depot": {"x": 1000, "y": 1000}, "hotspots": [
        {"id": "north", "x": 1000, "y": 1800}, {"id": "east", "x": 1800, "y": 1000},
        {"id": "far", "x": 1990, "y": 1990}, {"id": "south", "x": 1000, "y": 200}]}))
    for method in ("ain", "ain-paper"):
        assert main(["plan", str(scenario), "--model", str(model), "--method", method, "--json"]) == 0
        out = capsys.readouterr().out
        assert out.count("\n") == 1
        result = json.loads(out)
        for key in ("route", "skipped", "distance_m", "completion_time_s", "sum_rate_mbps", "plan_time_ms"):
            assert key in result
        assert sorted(result["route"]) == ["east", "far", "north", "south"]
        assert result["method"] == method and sorted(result["novel"]) == sorted(result["route"])
    assert main(["plan", str(scenario), "--model", str(model)]) == 0
    assert "4 served" in capsys.readouterr().out
    # without a model: the optimizer plans, a learned method says it needs one
    assert main(["plan", str(scenario), "--method", "optimizer", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert sorted(result["route"]) == ["east", "far", "north", "south"] and "novel" not in result
    assert main(["plan", str(scenario), "--method", "ain"]) == 2
    assert capsys.readouterr().err.startswith("error: this method needs a world model")
    # a single known hotspot (no novel letter), and a whole training-map mission
    for n in (1, 30):
        path = tmp_path / f"train{n}.json"
        args = ["scenario", "--hotspots", str(n), "--seed", "3", "--map", "train", "--out", str(path)]
        assert main(args) == 0
        capsys.readouterr()
        for method in ("ain", "ain-paper"):
            assert main(["plan", str(path), "--model", str(model), "--method", method, "--json"]) == 0
            result = json.loads(capsys.readouterr().out)
            assert len(result["route"]) == n and result["novel"] == [] and result["skipped"] == []


def test_literal_switches_reproduce_ain_paper(world):
    literal = {"reference": "levenshtein", "n_words": 50, "mode": "generalized", "insertion": "ordered",
               "refine": False}
    for n, seed in ((12, 1), (35, 2)):
        sc = random_scenario(n, seed)
        assert np.array_equal(make_planner("ain", world, seed=3, **literal).plan(sc),
                              make_planner("ain-paper", world, seed=3).plan(sc))


@pytest.mark.parametrize("mean_value, seq, new, obs_var, message", [
    (np.nan, [0, 1, 0], [2, 3], 1e-4, "finite"),
    (1.0, [0, 1, 0], [2, 7], 1e-4, "node"),
    (1.0, [0, -1, 0], [2, 3], 1e-4, "node"),
    (1.0, [0, 1, 0], [2, 3], 0.0, "obs_var"),
    ("indefinite", [0, 1, 0], [2, 3], 1e-4, "surprise"),
])
def test_least_surprise_insertion_refuses_what_would_crash_its_kernel(mean_value, seq, new, obs_var,
                                                                      message) -> None:
    # the numba kernel does no bounds checks: NaN surprises everywhere (no argmin) or a node outside the
    # tables used to write out of bounds (a segfault); now a ParameterError
    from uavai.errors import ParameterError

    # "indefinite": finite tables whose covariances have a negative variance, so every expected
    # surprise is NaN (the log of a negative determinant) and no (letter, edge) pair wins
    mean = np.full((4, 4, 2), 1.0 if mean_value == "indefinite" else mean_value)
    cov = np.broadcast_to(np.diag([-1.0, 1.0]) if mean_value == "indefinite" else np.eye(2),
                          (4, 4, 2, 2)).copy()
    with pytest.raises(ParameterError, match=message):
        insert_least_surprise(mean, cov, np.array(seq), np.array(new), obs_var)
