"""Reference solvers of the optional extra ``uavai[solvers]``; each test skips when its package is absent."""

from __future__ import annotations

import numpy as np
import pytest

from uavai.errors import SolverError
from uavai.params import TSPWPParams
from uavai.routing import Problem, solve, validate_route

REFERENCES = {"ortools": "ortools", "elkai": "elkai", "pyvrp": "pyvrp", "fast-tsp": "fast_tsp"}
FAST = {"ortools": {"time_limit_s": 0.2}, "fast-tsp": {"time_limit_s": 0.1}, "pyvrp": {"iterations": 300},
        "elkai": {}}


def problem(n: int, seed: int, *, start=None, budget=None, required=None, prize=50.0) -> Problem:
    rng = np.random.default_rng(seed)
    return Problem([1000.0, 1000.0], rng.uniform(0, 2000, (n, 2)), rng.uniform(0.5, 1.5, n) * prize,
                   rng.uniform(10, 100, n), weights=TSPWPParams(budget_s=budget), required=required,
                   start=start)


def need(name: str) -> None:
    pytest.importorskip(REFERENCES[name])


@pytest.mark.parametrize("name", REFERENCES)
@pytest.mark.parametrize("seed", range(2))
def test_reference_matches_exact_at_10(name: str, seed: int) -> None:
    need(name)
    p = problem(10, seed)
    sol = solve(p, name, seed=0, **FAST[name])
    assert validate_route(sol.route, 10).size == 10
    assert sol.metrics.objective == pytest.approx(solve(p, "exact").metrics.objective, abs=1e-3)


@pytest.mark.parametrize("name", ["ortools", "elkai", "pyvrp"])
def test_reference_with_start(name: str) -> None:
    need(name)
    p = problem(9, 3, start=(1900.0, 150.0))
    sol = solve(p, name, seed=0, **FAST[name])
    assert sol.metrics.objective == pytest.approx(solve(p, "exact").metrics.objective, abs=1e-3)


def test_fast_tsp_rejects_start() -> None:
    need("fast-tsp")
    with pytest.raises(SolverError, match="open paths"):
        solve(problem(9, 3, start=(1900.0, 150.0)), "fast-tsp", **FAST["fast-tsp"])


@pytest.mark.parametrize("name", REFERENCES)
def test_reference_large_instance_close_to_ils(name: str) -> None:
    need(name)
    p = problem(60, 1)
    ref = solve(p, name, seed=0, **FAST[name]).metrics
    ils = solve(p, "ils", seed=0).metrics
    assert ref.served == 60
    assert ref.distance_m <= 1.10 * ils.distance_m


@pytest.mark.parametrize("name", REFERENCES)
def test_reference_drops_and_budget(name: str) -> None:
    need(name)
    rng = np.random.default_rng(0)
    centres = np.vstack([rng.uniform(900, 1100, (12, 2)), [[4000, 1000], [1000, 4000]]])
    prize = np.r_[np.full(12, 50.0), 1.0, 1.0]
    p = Problem([1000.0, 1000.0], centres, prize, np.full(14, 5.0))
    assert sorted(solve(p, name, **FAST[name]).route.tolist()) == list(range(12))
    b = problem(20, 2, budget=900.0)
    sol = solve(b, name, **FAST[name])
    assert sol.metrics.completion_time_s <= 900.0
    assert 0 < sol.metrics.served < 20


def test_pyvrp_same_seed_same_route() -> None:
    need("pyvrp")
    p = problem(40, 5)
    a = solve(p, "pyvrp", seed=3, iterations=200).route
    assert np.array_equal(a, solve(p, "pyvrp", seed=3, iterations=200).route)
