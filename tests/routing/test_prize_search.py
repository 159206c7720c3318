"""The compiled prize search under a budget: feasible, never worse than where it starts, deterministic,
required hotspots kept, the exact optimum on small instances."""

from __future__ import annotations

import numpy as np
import pytest

from uavai.params import TSPWPParams
from uavai.routing import Problem, objective, solve, within_budget
from uavai.routing.prize.search import search_route
from uavai.routing.prize.step import extended_dist_m


def _problem(n: int, seed: int, fraction: float, *, start=None, required=None) -> Problem:
    rng = np.random.default_rng(np.random.SeedSequence([77, n, seed]))
    args = ([1000.0, 1000.0], rng.uniform(0, 2000, (n, 2)), rng.uniform(10, 90, n), rng.uniform(20, 90, n))
    full = solve(Problem(*args, start=start), "ils", seed=0).metrics.completion_time_s
    return Problem(*args, weights=TSPWPParams(budget_s=fraction * full), start=start, required=required)


def _search(p: Problem, route: np.ndarray, rounds: int, seed: int = 0) -> np.ndarray:
    req = np.zeros(p.n, dtype=bool)
    if p.required is not None:
        req[p.required] = True
    w = p.weights
    return search_route(extended_dist_m(p), p.prize_mbps, p.service_s, req, w.budget_s, w.alpha, w.beta,
                        p.speed_mps, route, iterations=rounds, seed=seed)


@pytest.mark.parametrize("seed", range(8))
def test_search_is_feasible_never_worse_and_deterministic(seed):
    start = None if seed % 2 else np.array([300.0, 1700.0])
    required = np.array([seed % 5, 7]) if seed % 3 == 0 else None
    p = _problem(40, seed, (0.3, 0.5, 0.8)[seed % 3], start=start, required=required)
    first = solve(p, "two-opt").route                   # feasible, the greedy steps only
    got = _search(p, first, 300, seed)
    assert within_budget(p, got)
    assert len(np.unique(got)) == len(got) and ((got >= 0) & (got < p.n)).all()
    assert objective(p, got) <= objective(p, first) + 1e-9
    if required is not None:
        assert set(required.tolist()) <= set(got.tolist())
    assert np.array_equal(got, _search(p, first, 300, seed))
    assert np.array_equal(_search(p, first, 0, seed), _search(p, first, 0, seed))


@pytest.mark.parametrize("seed", range(6))
def test_search_finds_the_exact_optimum_on_small_instances(seed):
    for fraction in (0.3, 0.5, 0.8):
        p = _problem(11, seed, fraction, start=None if seed % 2 else np.array([100.0, 100.0]))
        exact = objective(p, solve(p, "exact").route)
        got = _search(p, np.zeros(0, dtype=np.int64), 200, seed)
        assert within_budget(p, got)
        assert objective(p, got) == pytest.approx(exact, abs=1e-9)
