"""Held-Karp against brute force, prize collecting and budget included."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from uavai.errors import SolverError
from uavai.params import TSPWPParams
from uavai.routing import Problem, objective, solve


def brute_force(problem: Problem) -> float:
    """Best eq. 2 objective over every subset and order (feasible for the budget)."""
    empty = np.array([], dtype=np.int64)
    best = objective(problem, empty)
    if problem.weights.budget_s is not None and problem.length_m(empty) / problem.speed_mps > \
            problem.weights.budget_s:
        best = np.inf
    for k in range(1, problem.n + 1):
        for subset in itertools.combinations(range(problem.n), k):
            for perm in itertools.permutations(subset):
                route = np.array(perm)
                # independent of tspwp: legs from the start (or depot) through the route to the depot
                xy = np.vstack([problem.start if problem.start is not None else problem.depot,
                                problem.centres[route], problem.depot])
                length = np.hypot(*np.diff(xy, axis=0).T).sum()
                time_s = length / problem.speed_mps + problem.service_s[route].sum()
                budget = problem.weights.budget_s
                if budget is not None and time_s > budget:
                    continue
                best = min(best, objective(problem, route))
    return best


def random_problem(n: int, seed: int, prize_scale: float = 50.0, budget: float | None = None,
                   start: tuple[float, float] | None = None):
    rng = np.random.default_rng(seed)
    return Problem(
        depot=[1000.0, 1000.0],
        centres=rng.uniform(0, 2000, (n, 2)),
        prize_mbps=rng.uniform(0, prize_scale, n),
        service_s=rng.uniform(0, 100, n),
        weights=TSPWPParams(budget_s=budget),
        start=start,
    )


@pytest.mark.parametrize("n", [1, 2, 3, 5, 7])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_exact_matches_brute_force_with_prizes(n: int, seed: int) -> None:
    # small prizes make dropping hotspots worthwhile: prize collecting is exercised
    problem = random_problem(n, seed, prize_scale=15.0)
    sol = solve(problem, "exact")
    assert sol.metrics.objective == pytest.approx(brute_force(problem), abs=1e-9)


@pytest.mark.parametrize("n", [1, 4, 7])
@pytest.mark.parametrize("seed", [0, 1])
def test_exact_with_start_matches_brute_force(n: int, seed: int) -> None:
    start = tuple(np.random.default_rng(100 + seed).uniform(0, 2000, 2))
    problem = random_problem(n, seed, prize_scale=15.0, start=start)
    sol = solve(problem, "exact")
    assert sol.metrics.objective == pytest.approx(brute_force(problem), abs=1e-9)
    full = random_problem(n, seed, prize_scale=1e4, start=start)          # every hotspot visited
    assert solve(full, "exact").metrics.objective == pytest.approx(brute_force(full), abs=1e-9)


def test_exact_with_start_and_budget_matches_brute_force() -> None:
    problem = random_problem(6, 4, budget=700.0, start=(1500.0, 1200.0))
    sol = solve(problem, "exact")
    assert sol.metrics.completion_time_s <= 700.0
    assert sol.metrics.objective == pytest.approx(brute_force(problem), abs=1e-9)


def test_exact_drops_unprofitable_hotspot() -> None:
    # a hotspot 900 m away worth 1 Mbit/s: 0.9 * 1.8 km >> 0.1 * 1 Mbit/s, it must be skipped
    problem = Problem([0.0, 0.0], [[10.0, 0.0], [900.0, 0.0]], [100.0, 1.0], [0.0, 0.0])
    sol = solve(problem, "exact")
    assert sol.route.tolist() == [0]
    assert sol.skipped.tolist() == [1]


@pytest.mark.parametrize("seed", [0, 3])
def test_exact_with_budget_matches_brute_force(seed: int) -> None:
    problem = random_problem(6, seed, budget=800.0)
    sol = solve(problem, "exact")
    assert sol.metrics.completion_time_s <= 800.0
    assert sol.metrics.objective == pytest.approx(brute_force(problem), abs=1e-9)


def test_exact_rejects_large_instances() -> None:
    with pytest.raises(SolverError, match="at most 12"):
        solve(random_problem(13, 0), "exact")


def test_exact_on_tiny_scenario_visits_all(tiny_problem: Problem) -> None:
    sol = solve(tiny_problem, "exact")
    assert sorted(sol.route.tolist()) == list(range(5))


def held_karp_numpy(dist_m: np.ndarray, first_m: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The vectorised numpy Held-Karp that the compiled kernel replaced (the reference here)."""
    n = len(dist_m) - 1
    d0 = dist_m[0, 1:] if first_m is None else np.asarray(first_m, dtype=float)
    d = dist_m[1:, 1:]
    size = 1 << n
    cost = np.full((size, n), np.inf)
    parent = np.full((size, n), -1, dtype=np.int64)
    for j in range(n):
        cost[1 << j, j] = d0[j]
    bits = np.arange(n)
    for mask in range(1, size):
        members = bits[(mask >> bits) & 1 == 1]
        if len(members) < 2:
            continue
        prev = mask ^ (1 << members)
        cand = cost[prev][:, members] + d[np.ix_(members, members)].T
        best = np.argmin(cand, axis=1)
        cost[mask, members] = cand[np.arange(len(members)), best]
        parent[mask, members] = members[best]
    return cost, parent


@pytest.mark.parametrize("n", [1, 2, 3, 6, 9, 12])
@pytest.mark.parametrize("grid", [False, True])
def test_held_karp_kernel_equals_numpy_reference(n: int, grid: bool) -> None:
    # on a grid many paths have the same length: the ties must be broken the same way
    from uavai.routing.kernels.held_karp import held_karp

    rng = np.random.default_rng(n)
    xy = rng.integers(0, 4, (n + 2, 2)).astype(float) * 100 if grid else rng.uniform(0, 2000, (n + 2, 2))
    dist = np.hypot(*(xy[:n + 1, None, :] - xy[None, :n + 1, :]).transpose(2, 0, 1))
    first = np.hypot(*(xy[1:n + 1] - xy[n + 1]).T)
    for start in (None, first):
        cost, parent = held_karp(dist, start)
        ref_cost, ref_parent = held_karp_numpy(dist, start)
        assert np.array_equal(cost, ref_cost)
        assert np.array_equal(parent, ref_parent)


def test_held_karp_takes_any_layout_and_dtype() -> None:
    from uavai.routing.kernels.held_karp import held_karp

    rng = np.random.default_rng(5)
    dist = rng.integers(1, 9, (6, 6)).astype(np.float32)
    dist = (dist + dist.T) / 2
    cost, parent = held_karp(np.asfortranarray(dist))
    ref_cost, ref_parent = held_karp_numpy(dist.astype(np.float64))
    assert np.array_equal(cost, ref_cost) and np.array_equal(parent, ref_parent)
