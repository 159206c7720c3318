"""The numba local search core: validity, local optimality, fixed edges, open paths, determinism."""

from __future__ import annotations

import itertools
import time

import numpy as np
import pytest

from uavai.errors import SolverError
from uavai.routing import (
    improve_path,
    improve_tour,
    nearest_neighbour_tour,
    optimise_points,
    tour_length,
    tour_length_xy,
)
from uavai.routing.kernels.local_search import neighbour_lists, neighbour_lists_xy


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


@pytest.mark.parametrize("n", [5, 20, 48, 49, 90])
def test_neighbour_lists_both_ways_agree_and_small_tables_break_ties_by_index(n: int) -> None:
    """Full sort (up to FULL_SORT_TO nodes) and partial selection give the same lists without ties;
    with ties, small tables list the lower index first."""
    from uavai.routing.kernels import local_search as ls

    cost = euclidean(n, n)
    got = neighbour_lists(cost, 10)
    k = min(10, n - 1)
    masked = cost.copy()
    np.fill_diagonal(masked, np.inf)
    assert np.array_equal(got, np.argsort(masked, axis=1, kind="stable")[:, :k])
    ties = np.ones((6, 6)) - np.eye(6)                       # every other node at the same cost
    assert ls.FULL_SORT_TO >= 6
    assert neighbour_lists(ties, 3).tolist() == [[j for j in range(6) if j != i][:3] for i in range(6)]


@pytest.mark.parametrize("n", [2, 3, 4, 9, 30, 70])
def test_descend_from_order_is_improve_tour_from_the_identity(n: int) -> None:
    from uavai.routing.kernels.local_search import descend_from_order

    cost = euclidean(n, 40 + n)
    got = descend_from_order(cost)
    ref = improve_tour(cost, np.arange(n))
    z = int(np.flatnonzero(ref == 0)[0])
    assert np.array_equal(got, np.roll(ref, -z)) and got[0] == 0 and is_permutation(got, n)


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


# ---------------------------------------------------------------------------------- from coordinates
def points(n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(0, 1000, (n, 2))


def test_neighbour_lists_xy_match_the_matrix_lists() -> None:
    xy = points(80, 3)
    cost = np.sqrt(((xy[:, None, :] - xy[None, :, :]) ** 2).sum(-1))
    a = neighbour_lists_xy(xy, 7)
    b = neighbour_lists(cost, 7)
    assert a.shape == (80, 7) and not (a == np.arange(80)[:, None]).any()
    assert np.allclose(cost[np.arange(80)[:, None], a], cost[np.arange(80)[:, None], b])
    dup = np.vstack([xy[:5], xy[:5]])                      # duplicate points: self never listed
    d = neighbour_lists_xy(dup, 3)
    assert not (d == np.arange(10)[:, None]).any()


@pytest.mark.parametrize("seed", range(3))
def test_points_reach_brute_force_optimum_with_or3opt(seed: int) -> None:
    xy = points(8, 20 + seed)
    cost = np.sqrt(((xy[:, None, :] - xy[None, :, :]) ** 2).sum(-1))
    tour = optimise_points(xy, max_kicks=300, seed=seed, or3opt=True)
    assert is_permutation(tour, 8)
    assert tour_length_xy(xy, tour) == pytest.approx(brute_tour(cost), rel=1e-12)
    mat = improve_tour(cost, np.arange(8), max_kicks=300, seed=seed, or3opt=True)
    assert tour_length(cost, mat) == pytest.approx(brute_tour(cost), rel=1e-12)


def test_points_greedy_start_fixed_edge_and_never_longer() -> None:
    xy = points(300, 4)
    greedy = optimise_points(xy, max_kicks=0, or_opt=False, neighbours=1)     # greedy + weak search
    ls = optimise_points(xy)
    ils = optimise_points(xy, max_kicks=2000, seed=1, accept=0.3, or3opt=True)
    assert is_permutation(greedy, 300) and is_permutation(ils, 300)
    assert tour_length_xy(xy, ils) < tour_length_xy(xy, ls) <= tour_length_xy(xy, greedy)
    xy[7] = xy[200] + 900.0                                  # a far-away pair held together
    tour = optimise_points(xy, max_kicks=500, seed=2, fixed_edge=(7, 200), or3opt=True)
    i = int(np.flatnonzero(tour == 7)[0])
    assert 200 in (tour[(i + 1) % 300], tour[i - 1])


def test_points_chunked_time_limit_gives_the_same_tour_and_stall_stops() -> None:
    xy = points(400, 5)
    a = optimise_points(xy, max_kicks=3000, seed=3, accept=0.3, or3opt=True)
    b = optimise_points(xy, max_kicks=3000, seed=3, accept=0.3, or3opt=True, time_limit_s=1e6)
    assert np.array_equal(a, b)                              # kicks in chunks resume exactly
    t = time.perf_counter()
    optimise_points(points(3000, 6), max_kicks=10**7, seed=0, time_limit_s=0.3)
    assert time.perf_counter() - t < 5.0                      # stopped by the limit, not 10^7 kicks
    s1 = optimise_points(xy, max_kicks=10**6, stall_kicks=50, seed=3)
    s2 = optimise_points(xy, max_kicks=10**6, stall_kicks=50, seed=3)
    assert np.array_equal(s1, s2)


def test_points_bad_input() -> None:
    with pytest.raises(SolverError, match="points"):
        optimise_points(np.zeros((4, 3)))
    with pytest.raises(SolverError, match="points"):
        optimise_points(np.array([[0.0, np.nan], [1.0, 1.0]]))
    with pytest.raises(SolverError, match="time_limit_s"):
        optimise_points(points(10, 0), time_limit_s=0.0)
    with pytest.raises(SolverError, match="stall_kicks"):
        optimise_points(points(10, 0), stall_kicks=-1)


def test_points_renumbering_makes_the_same_moves() -> None:
    """optimise_points renumbers the nodes in start-tour order for memory locality; the search must
    make the same moves as on the original numbering (same tour), with and without a fixed edge."""
    from uavai.routing.kernels import local_search as core

    xy = points(600, 8)
    neigh = neighbour_lists_xy(xy, 10)
    for fixed in (None, (3, 77)):
        fa, fb = fixed if fixed else (-1, -1)
        start = core._greedy(core._NO_COST, xy, neigh, fa, fb)
        plain = core._search(core._NO_COST, xy, neigh, start, fa, fb, or_opt=True, or3=True, max_kicks=3000,
                             stall_kicks=0, seed=4, accept=0.3)
        tour = optimise_points(xy, max_kicks=3000, seed=4, accept=0.3, or3opt=True, fixed_edge=fixed)
        assert np.array_equal(tour, plain)


@pytest.mark.parametrize("n", [5, 13, 40, 101, 400])
def test_small_instances_table_gives_the_tours_of_the_points(n: int, monkeypatch: pytest.MonkeyPatch) -> None:
    """Up to KD_TREE_FROM points the kernels read a distance table made as they compute each distance:
    the same numbers bit for bit, so the same tour as the kernels computing the distances from the
    points (greedy start, kicks of both kinds, Or-3opt, LK chains, a fixed edge, acceptance)."""
    from uavai.routing.kernels import local_search as core

    assert n <= core.KD_TREE_FROM
    xy = points(n, n)
    runs = [dict(max_kicks=40 * n, seed=3), dict(max_kicks=20 * n, seed=1, or3opt=True, accept=0.3),
            dict(max_kicks=5 * n, seed=2, lk_depth=5, kick="bridge", fixed_edge=(1, n - 1))]
    table = [optimise_points(xy, **kw) for kw in runs]
    assert core._points_or_table(xy)[0].shape == (n, n)
    monkeypatch.setattr(core, "_points_or_table", lambda xy: (core._NO_COST, xy))
    for kw, tour in zip(runs, table, strict=True):
        assert np.array_equal(optimise_points(xy, **kw), tour), kw


def test_descend_from_order_of_small_tables_in_one_compiled_call() -> None:
    """Up to FULL_SORT_TO nodes descend_from_order runs as one compiled call; its tours are those of the
    general path (neighbour_lists, then the search without kicks, rotated to node 0), ties in the
    candidate lists included (points on a grid: many equal distances)."""
    from uavai.routing.kernels import local_search as core

    rng = np.random.default_rng(3)
    for trial in range(300):
        n = int(rng.integers(4, core.FULL_SORT_TO + 1))
        pts = rng.uniform(0, 1000, (n, 2))
        if trial % 2:
            pts = np.round(pts / 100) * 100
        cost = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(-1))
        tour = core._search(cost, core._NO_POINTS, neighbour_lists(cost, 10), np.arange(n, dtype=np.int64),
                            -1, -1, or_opt=True, or3=False, max_kicks=0, stall_kicks=0, seed=0, accept=0.0)
        want = np.roll(tour, -int(np.flatnonzero(tour == 0)[0]))
        got = core.descend_from_order(cost)
        assert got.dtype == np.int64 and np.array_equal(got, want), (trial, n)
