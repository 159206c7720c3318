"""The numba local search core: validity, local optimality, fixed edges, open paths, determinism."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from uavai.errors import SolverError
from uavai.routing.local_search import (
    improve_path,
    improve_tour,
    nearest_neighbour_tour,
    neighbour_lists,
    tour_length,
)


def euclidean(n: int, seed: int) -> np.ndarray:
    pts = np.random.default_rng(seed).uniform(0, 1000, (n, 2))
    return np.sqrt(((pts[:, None, :] - pts[None, :, :]) ** 2).sum(-1))


def brute_tour(cost: np.ndarray) -> float:
    n = len(cost)
    return min(tour_length(cost, np.array((0, *p))) for p in itertools.permutations(range(1, n)))


def brute_path(cost: np.ndarray, s: int, t: int) -> float:
    inner = [v for v in range(len(cost)) if v not in (s, t)]
    return min(tour_length(cost, np.array((s, *p, t))) - cost[t, s] for p in itertools.permutations(inner))


def is_permutation(tour: np.ndarray, n: int) -> bool:
    return tour.dtype == np.int64 and sorted(tour.tolist()) == list(range(n))


def has_improving_2opt(cost: np.ndarray, tour: np.ndarray) -> bool:
    n = len(tour)
    for i in range(n):
        for j in range(i + 2, n):
            a, b, c, d = tour[i], tour[i + 1], tour[j], tour[(j + 1) % n]
            if a == d:
                continue
            if cost[a, c] + cost[b, d] < cost[a, b] + cost[c, d] - 1e-9:
                return True
    return False


@pytest.mark.parametrize("seed", range(4))
def test_kicks_reach_brute_force_optimum(seed: int) -> None:
    cost = euclidean(8, seed)
    tour = improve_tour(cost, np.arange(8), max_kicks=300, seed=seed)
    assert is_permutation(tour, 8)
    assert tour_length(cost, tour) == pytest.approx(brute_tour(cost), rel=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_local_search_only_is_a_2opt_local_optimum(seed: int) -> None:
    cost = euclidean(60, seed)
    start = np.random.default_rng(seed).permutation(60)
    plain = improve_tour(cost, start, neighbours=59, or_opt=False)
    assert is_permutation(plain, 60)
    assert not has_improving_2opt(cost, plain)
    both = improve_tour(cost, start, neighbours=59)
    assert not has_improving_2opt(cost, both)
    assert tour_length(cost, both) < tour_length(cost, start)


def test_never_longer_than_the_start_and_kicks_help() -> None:
    cost = euclidean(200, 5)
    nn = nearest_neighbour_tour(cost)
    ls = improve_tour(cost, nn)
    ils = improve_tour(cost, nn, max_kicks=2000, seed=1)
    assert tour_length(cost, ils) <= tour_length(cost, ls) <= tour_length(cost, nn)
    assert tour_length(cost, ils) < tour_length(cost, ls)


def test_same_seed_same_tour_other_seed_may_differ() -> None:
    cost = euclidean(150, 2)
    nn = nearest_neighbour_tour(cost)
    a = improve_tour(cost, nn, max_kicks=500, seed=3)
    b = improve_tour(cost, nn, max_kicks=500, seed=3)
    assert np.array_equal(a, b)


@pytest.mark.parametrize("seed", range(3))
def test_fixed_edge_is_kept(seed: int) -> None:
    cost = euclidean(40, seed)
    nn = nearest_neighbour_tour(cost)
    fa, fb = int(nn[10]), int(nn[11])
    cost[fa, fb] = cost[fb, fa] = 5000.0            # a long edge any search would like to remove
    tour = improve_tour(cost, nn, max_kicks=500, seed=seed, fixed_edge=(fb, fa))
    i = int(np.flatnonzero(tour == fa)[0])
    assert fb in (tour[(i + 1) % 40], tour[i - 1])


@pytest.mark.parametrize("seed", range(3))
def test_open_path_matches_brute_force(seed: int) -> None:
    cost = euclidean(8, 10 + seed)
    path = np.random.default_rng(seed).permutation(8)
    out = improve_path(cost, path, max_kicks=300, seed=0)
    assert out[0] == path[0] and out[-1] == path[-1] and is_permutation(out, 8)
    length = tour_length(cost, out) - cost[out[-1], out[0]]
    assert length == pytest.approx(brute_path(cost, int(path[0]), int(path[-1])), rel=1e-12)


def test_neighbour_lists_are_nearest_first() -> None:
    cost = euclidean(30, 0)
    neigh = neighbour_lists(cost, 5)
    for i in range(30):
        expect = [j for j in np.argsort(cost[i], kind="stable") if j != i][:5]
        assert np.allclose(cost[i, neigh[i]], cost[i, expect])


def test_tiny_tours_and_bad_input() -> None:
    cost = euclidean(3, 0)
    assert improve_tour(cost, np.array([2, 0, 1])).tolist() == [2, 0, 1]
    with pytest.raises(SolverError, match="permutation"):
        improve_tour(euclidean(5, 0), np.array([0, 1, 2, 3, 3]))
    with pytest.raises(SolverError, match="square"):
        improve_tour(np.zeros((3, 4)), np.arange(3))
    with pytest.raises(SolverError, match="not an edge"):
        improve_tour(euclidean(6, 0), np.arange(6), fixed_edge=(0, 3))


def test_threshold_acceptance_returns_the_best_tour_seen() -> None:
    cost = euclidean(120, 8)
    nn = nearest_neighbour_tour(cost)
    ls = improve_tour(cost, nn)
    a = improve_tour(cost, nn, max_kicks=3000, seed=2, accept=0.3)
    assert is_permutation(a, 120)
    assert tour_length(cost, a) < tour_length(cost, ls)
    assert np.array_equal(a, improve_tour(cost, nn, max_kicks=3000, seed=2, accept=0.3))
    with pytest.raises(SolverError, match="accept >= 0"):
        improve_tour(cost, nn, accept=-1.0)
