"""The crossover of two tours (uavai.routing.kernels.crossover): a valid tour over all nodes, never
longer than the shorter parent, a parent where the parents are equal, the better halves combined."""

from __future__ import annotations

import numpy as np
import pytest

from uavai.routing import improve_path, optimise_points, tour_length_xy
from uavai.routing.kernels import crossover as cx
from uavai.routing.kernels.local_search import neighbour_lists_xy


def points(n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(0, 1000, (n, 2))


def edges(tour: np.ndarray) -> set[tuple[int, int]]:
    t = tour.tolist()
    return {(min(a, b), max(a, b)) for a, b in zip(t, t[1:] + t[:1], strict=True)}


def is_tour(tour: np.ndarray, n: int) -> bool:
    return tour.dtype == np.int64 and sorted(tour.tolist()) == list(range(n))


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("repair", [0, 3])
def test_child_is_a_tour_never_longer_than_the_shorter_parent(seed: int, repair: int) -> None:
    xy = points(300, seed)
    a = optimise_points(xy, None, max_kicks=5, seed=seed)
    b = optimise_points(xy, np.random.default_rng(seed).permutation(300), max_kicks=5, seed=seed + 1)
    assert edges(a) != edges(b)
    child, info = cx.crossover(xy, a, b, neighbour_lists_xy(xy, 10), repair_rounds=repair)
    assert is_tour(child, 300)
    assert info[0] >= 1
    assert tour_length_xy(xy, child) <= min(tour_length_xy(xy, a), tour_length_xy(xy, b)) + 1e-7
    # every edge of the child is an edge of a parent unless the subtour merging added it
    if repair == 0:
        assert edges(child) <= edges(a) | edges(b)


def test_repair_never_longer_than_the_choice_alone() -> None:
    for seed in range(4):
        xy = points(400, 10 + seed)
        a = optimise_points(xy, None, max_kicks=40, seed=seed, lk_depth=5, kick="walk")
        b = optimise_points(xy, np.arange(400), max_kicks=40, seed=seed + 9, lk_depth=5, kick="walk")
        nb = neighbour_lists_xy(xy, 10)
        c0, _ = cx.crossover(xy, a, b, nb, repair_rounds=0)
        c3, _ = cx.crossover(xy, a, b, nb, repair_rounds=3)
        assert is_tour(c3, 400)
        assert tour_length_xy(xy, c3) <= tour_length_xy(xy, c0) + 1e-7


def test_equal_parents_give_that_parent() -> None:
    xy = points(120, 3)
    a = optimise_points(xy, None, max_kicks=20, seed=0)
    nb = neighbour_lists_xy(xy, 10)
    child, info = cx.crossover(xy, a, a.copy(), nb)
    assert np.array_equal(child, a) and info[0] == 0
    # the same cycle rotated and reversed: the same edges, so no component, the first parent back
    b = np.roll(a[::-1], 17).copy()
    child, info = cx.crossover(xy, a, b, nb)
    assert np.array_equal(child, a) and info[0] == 0


def test_the_better_halves_are_combined() -> None:
    """Left and right clusters joined by the same two edges in both parents: A has a good path through
    the left cluster and a bad one through the right, B the reverse; the child is at least as short as
    the good left with the good right, shorter than both parents."""
    rng = np.random.default_rng(5)
    left = rng.uniform(0, 400, (60, 2))
    right = rng.uniform(0, 400, (60, 2)) + np.array([2000.0, 0.0])
    xy = np.vstack([left, right])

    def good_path(nodes: np.ndarray) -> np.ndarray:
        p = xy[nodes]
        cost = np.sqrt(((p[:, None, :] - p[None, :, :]) ** 2).sum(-1))
        return nodes[improve_path(cost, np.arange(len(nodes)), max_kicks=200, seed=1)]

    def bad_path(nodes: np.ndarray) -> np.ndarray:
        inner = nodes[1:-1].copy()
        rng.shuffle(inner)
        return np.r_[nodes[0], inner, nodes[-1]]

    ln = np.arange(60)
    rn = np.arange(60, 120)
    gl, bl = good_path(ln), bad_path(ln)
    gr, br = good_path(rn), bad_path(rn)
    a = np.r_[gl, br]           # the closing edges (l_end, r_start) and (r_end, l_start) shared
    b = np.r_[bl, gr]
    best = np.r_[gl, gr]
    child, info = cx.crossover(xy, a, b, neighbour_lists_xy(xy, 10), repair_rounds=0)
    assert is_tour(child, 120)
    assert info[0] >= 2 and info[1] >= 1
    lc = tour_length_xy(xy, child)
    assert lc <= tour_length_xy(xy, best) + 1e-7
    assert lc < min(tour_length_xy(xy, a), tour_length_xy(xy, b)) - 1000.0


def test_subtour_merging_joins_every_cycle() -> None:
    xy = points(90, 8)
    # a 2-factor of three cycles: nodes 0-29, 30-59, 60-89 each in index order
    adj = np.empty((90, 2), dtype=np.int64)
    for c in range(3):
        ids = np.arange(30 * c, 30 * c + 30)
        adj[ids, 0] = np.roll(ids, 1)
        adj[ids, 1] = np.roll(ids, -1)
    before = sum(np.hypot(*(xy[i] - xy[adj[i, 1]])) for i in range(90))
    added = cx._merge_subtours(xy, neighbour_lists_xy(xy, 10), adj, -1, -1)
    lab = np.empty(90, dtype=np.int64)
    assert cx._cycles(adj, lab) == 1
    tour = cx._adj_tour(adj)
    assert is_tour(tour, 90)
    assert tour_length_xy(xy, tour) == pytest.approx(before + added)


def test_many_components_take_the_descent() -> None:
    xy = points(500, 2)
    a = optimise_points(xy, None, max_kicks=10, seed=0, lk_depth=3, kick="walk")
    b = optimise_points(xy, np.random.default_rng(1).permutation(500), max_kicks=10, seed=3, lk_depth=3,
                        kick="walk")
    nb = neighbour_lists_xy(xy, 10)
    child, info = cx.crossover(xy, a, b, nb, max_enum=2)
    assert is_tour(child, 500)
    assert info[0] > 2
    assert tour_length_xy(xy, child) <= min(tour_length_xy(xy, a), tour_length_xy(xy, b)) + 1e-7


def test_ab_cycles_split_the_differing_edges_alternately() -> None:
    xy = points(250, 4)
    a = optimise_points(xy, None, max_kicks=3, seed=0)
    b = optimise_points(xy, np.random.default_rng(4).permutation(250), max_kicks=3, seed=1)
    nodes, start = cx._ab_cycles(cx._adjacency(a), cx._adjacency(b))
    ea, eb = edges(a), edges(b)
    got_a: list[tuple[int, int]] = []
    got_b: list[tuple[int, int]] = []
    for c in range(len(start) - 1):
        cyc = nodes[start[c]:start[c + 1]].tolist()
        assert len(cyc) >= 4 and len(cyc) % 2 == 0
        for j, (x, y) in enumerate(zip(cyc, cyc[1:] + cyc[:1], strict=True)):
            (got_a if j % 2 == 0 else got_b).append((min(x, y), max(x, y)))
    assert sorted(got_a) == sorted(ea - eb) and sorted(got_b) == sorted(eb - ea)


def test_hilbert_order_is_a_tour_holding_the_fixed_edge() -> None:
    xy = points(400, 6)
    order = cx.hilbert_order(xy)
    assert is_tour(order, 400)
    # a space-filling order: much shorter than a random one
    assert tour_length_xy(xy, order) < 0.25 * tour_length_xy(xy, np.random.default_rng(0).permutation(400))
    order = cx.hilbert_order(xy, fixed_edge=(399, 0))
    assert is_tour(order, 400) and (0, 399) in edges(order)


def test_fixed_edge_is_kept_by_the_subtour_merging() -> None:
    for seed in range(4):
        xy = points(300, 20 + seed)
        fe = (299, 0)
        a = optimise_points(xy, None, max_kicks=5, seed=seed, fixed_edge=fe)
        b = optimise_points(xy, cx.hilbert_order(xy, fe), max_kicks=5, seed=seed + 1, fixed_edge=fe)
        child, _ = cx.crossover(xy, a, b, neighbour_lists_xy(xy, 10), fixed_edge=fe)
        assert is_tour(child, 300) and (0, 299) in edges(child)
        assert tour_length_xy(xy, child) <= min(tour_length_xy(xy, a), tour_length_xy(xy, b)) + 1e-7


def test_crossover_search_gives_valid_repeatable_tours() -> None:
    from uavai.routing.tsp import tour as rules

    xy = points(520, 1)
    opts = dict(max_kicks=300, stall_kicks=0, seed=3, accept=0.3, or3opt=True, **rules._lk_options(True, 520))
    t1 = rules.crossover_search(xy, **opts)
    t2 = rules.crossover_search(xy, **opts)
    assert is_tour(t1, 520) and np.array_equal(t1, t2)
    t3 = rules.crossover_search(xy, fixed_edge=(519, 0), **opts)
    assert is_tour(t3, 520) and (0, 519) in edges(t3)


def test_default_crossover_sizes_and_the_nearest_neighbour_start() -> None:
    from uavai.routing.tsp import tour as rules

    assert not rules.default_crossover(101) and not rules.default_crossover(999)
    assert rules.default_crossover(1000) and rules.default_crossover(1100)
    assert not rules.default_crossover(1101)
    xy = points(200, 9)
    for start in ("hilbert", "nearest"):
        t = rules._start_tour(xy, start, (199, 0))
        assert is_tour(t, 200) and (0, 199) in edges(t)
    assert rules._start_tour(xy, "greedy", None) is None
    # a start tour given, or a time limit: one run of optimise_points, as it would be called
    t0 = np.random.default_rng(0).permutation(200)
    assert np.array_equal(rules.crossover_search(xy, t0, max_kicks=20, seed=1),
                          optimise_points(xy, t0, max_kicks=20, seed=1))


def test_nearest_neighbour_order_is_the_tour_of_the_distance_table() -> None:
    from uavai.routing.kernels.local_search import nearest_neighbour_tour

    for seed in range(4):
        xy = points(250, seed)
        xy[7] = xy[3]                                   # a duplicate point: ties to the lower index
        d = np.sqrt(((xy[:, None, :] - xy[None, :, :]) ** 2).sum(-1))
        assert np.array_equal(cx.nearest_neighbour_order(xy), nearest_neighbour_tour(d, 0))
        t = cx.nearest_neighbour_order(xy, (249, 0))
        assert np.array_equal(t, cx.with_fixed_edge(nearest_neighbour_tour(d, 0), (249, 0)))
        assert is_tour(t, 250) and (0, 249) in edges(t)


def test_crossover_search_final_crossover_never_lengthens(monkeypatch: pytest.MonkeyPatch) -> None:
    from uavai.routing.tsp import tour as rules

    xy = points(400, 5)
    opts = dict(max_kicks=200, stall_kicks=0, seed=2, accept=0.3, or3opt=True, **rules._lk_options(True, 400))
    with_final = rules.crossover_search(xy, **opts)
    monkeypatch.setattr(rules, "CROSSOVER_FINAL", False)
    without = rules.crossover_search(xy, **opts)
    assert is_tour(with_final, 400) and is_tour(without, 400)
    assert tour_length_xy(xy, with_final) <= tour_length_xy(xy, without) + 1e-7
