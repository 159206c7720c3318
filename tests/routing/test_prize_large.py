"""The prize search at large N (neighbour lists, uavai.routing.prize.large): feasible, never worse than
where it starts, required hotspots kept, deterministic, the exact optimum on small instances; ``ils``
uses it from prize.LARGE_FROM hotspots (and the full-scan search below)."""

from __future__ import annotations

import numpy as np
import pytest

from uavai.params import TSPWPParams
from uavai.routing import Problem, objective, solve, within_budget
from uavai.routing.prize import step as prize
from uavai.routing.prize.large import neighbour_lists, search_route_large
from uavai.routing.prize.step import extended_points


def _problem(n: int, seed: int, fraction: float, *, start=None, required=None) -> Problem:
    rng = np.random.default_rng(np.random.SeedSequence([78, n, seed]))
    args = ([1000.0, 1000.0], rng.uniform(0, 2000, (n, 2)), rng.uniform(10, 90, n), rng.uniform(20, 90, n))
    full = solve(Problem(*args, start=start), "ils", seed=0).metrics.completion_time_s
    return Problem(*args, weights=TSPWPParams(budget_s=fraction * full), start=start, required=required)


def _search(p: Problem, route: np.ndarray, rounds: int, seed: int = 0, **kw) -> np.ndarray:
    req = np.zeros(p.n, dtype=bool)
    if p.required is not None:
        req[p.required] = True
    w = p.weights
    return search_route_large(extended_points(p), p.prize_mbps, p.service_s, req, w.budget_s, w.alpha,
                              w.beta, p.speed_mps, route, iterations=rounds, seed=seed, **kw)


def _valid(p: Problem, route: np.ndarray) -> None:
    assert len(np.unique(route)) == len(route) and ((route >= 0) & (route < p.n)).all()
    assert within_budget(p, route)
    if p.required is not None:
        assert set(np.asarray(p.required).tolist()) <= set(route.tolist())


@pytest.mark.parametrize("seed", range(6))
def test_large_search_is_feasible_never_worse_and_deterministic(seed):
    start = None if seed % 2 else np.array([300.0, 1700.0])
    required = np.array([seed % 5, 7]) if seed % 3 == 0 else None
    p = _problem(120, seed, (0.3, 0.5, 0.8)[seed % 3], start=start, required=required)
    first = solve(p, "two-opt").route                   # feasible, the greedy steps only
    got = _search(p, first, 300, seed)
    _valid(p, got)
    assert objective(p, got) <= objective(p, first) + 1e-9
    assert np.array_equal(got, _search(p, first, 300, seed))
    assert np.array_equal(_search(p, first, 0, seed), _search(p, first, 0, seed))


def test_large_search_improves_a_poor_start():
    p = _problem(150, 3, 0.5)
    rng = np.random.default_rng(5)
    first = rng.permutation(p.n)[:10]                   # 10 hotspots in a random order
    assert within_budget(p, first)
    got = _search(p, first, 200)
    _valid(p, got)
    assert objective(p, got) < objective(p, first) - 1.0
    # the order: no 2-opt move (any pair of edges) shortens it by more than 0.5 %
    pts = extended_points(p)
    path = pts[np.concatenate([[p.n + 1], got + 1, [0]])]
    seg = np.linalg.norm(path[1:] - path[:-1], axis=1)
    i, j = np.triu_indices(len(seg), 2)
    delta = (np.linalg.norm(path[i] - path[j], axis=1) + np.linalg.norm(path[i + 1] - path[j + 1], axis=1)
             - seg[i] - seg[j])
    assert delta.min() > -0.005 * seg.sum()


@pytest.mark.parametrize("seed", range(4))
def test_large_search_finds_the_exact_optimum_on_small_instances(seed):
    for fraction in (0.3, 0.5, 0.8):
        p = _problem(11, seed, fraction, start=None if seed % 2 else np.array([100.0, 100.0]))
        exact = objective(p, solve(p, "exact").route)
        got = _search(p, np.zeros(0, dtype=np.int64), 200, seed)
        _valid(p, got)
        assert objective(p, got) == pytest.approx(exact, abs=1e-9)


def test_neighbour_lists_leave_out_the_node_itself_with_duplicate_points():
    pts = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [5.0, 5.0], [0.0, 0.0]])
    nbr = neighbour_lists(pts, 3)
    assert nbr.shape == (5, 3)
    for v in range(5):
        assert v not in nbr[v]
    assert set(nbr[0].tolist()) == {1, 4, 2}


def test_ils_uses_the_large_search_from_its_threshold(monkeypatch):
    calls = {"large": 0, "dense": 0}
    large, dense = prize.search_route_large, prize.search_route

    def count_large(*a, **k):
        calls["large"] += 1
        return large(*a, **k)

    def count_dense(*a, **k):
        calls["dense"] += 1
        return dense(*a, **k)

    monkeypatch.setattr(prize, "search_route_large", count_large)
    monkeypatch.setattr(prize, "search_route", count_dense)
    p = _problem(prize.LARGE_FROM - 1, 1, 0.5)
    _valid(p, solve(p, "ils", seed=0).route)
    assert calls["dense"] >= 1 and calls["large"] == 0
    calls["dense"] = 0
    p = _problem(prize.LARGE_FROM, 1, 0.5)
    _valid(p, solve(p, "ils", seed=0).route)
    assert calls["large"] >= 1 and calls["dense"] == 0
    assert prize.prize_rounds(prize.LARGE_FROM) == prize.LARGE_ROUNDS_PER_HOTSPOT * prize.LARGE_FROM


@pytest.mark.parametrize("seed", range(2))
def test_ils_at_large_n_is_valid_deterministic_and_never_worse_than_the_extremes(seed):
    required = np.array([0, 11, 42]) if seed == 0 else None
    p = _problem(260, seed, 0.5, required=required, start=None if seed == 0 else np.array([0.0, 0.0]))
    got = solve(p, "ils", seed=seed).route
    _valid(p, got)
    assert np.array_equal(got, solve(p, "ils", seed=seed).route)
    if required is None:
        assert objective(p, got) <= objective(p, np.zeros(0, dtype=np.int64)) + 1e-9
    # a budget that fits the tour over every hotspot: never worse than serving everything
    roomy = Problem(p.depot, p.centres, p.prize_mbps, p.service_s, start=p.start, required=p.required,
                    weights=TSPWPParams(budget_s=1e7))
    tour = solve(roomy, "ils", seed=seed).route
    assert objective(roomy, tour) <= objective(roomy, solve(Problem(p.depot, p.centres, p.prize_mbps,
                                                                    p.service_s, start=p.start),
                                                            "ils", seed=seed).route) + 1e-9


def test_ils_at_large_n_returns_the_empty_route_when_nothing_pays():
    n = prize.LARGE_FROM + 10
    q = _problem(n, 4, 0.5)
    p = Problem(q.depot, q.centres, np.full(n, 1e-3), q.service_s, weights=q.weights)   # 0.001 Mbit/s each
    got = solve(p, "ils", seed=0).route
    assert objective(p, got) <= objective(p, np.zeros(0, dtype=np.int64)) + 1e-9
