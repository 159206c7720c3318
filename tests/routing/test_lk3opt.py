"""The LK step with a sequential 3-opt basis move and the double-bridge kick of the local search:
validity, local optimality against brute force, fixed edges, determinism, time limit, the ils switch."""

from __future__ import annotations

import itertools
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from uavai.errors import SolverError
from uavai.routing import Problem, optimise_points, solve, tour_length_xy
from uavai.routing.kernels import local_search as core
from uavai.routing.tsp import tour as rules


def points(n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(0, 1000, (n, 2))


def dist(xy: np.ndarray) -> np.ndarray:
    return np.sqrt(((xy[:, None, :] - xy[None, :, :]) ** 2).sum(-1))


def is_permutation(tour: np.ndarray, n: int) -> bool:
    return tour.dtype == np.int64 and sorted(tour.tolist()) == list(range(n))


def best_3opt_gain(cost: np.ndarray, tour: np.ndarray) -> float:
    """The largest gain of any 2-opt or 3-opt move (every choice of three removed tour edges, every
    reconnection of the three segments that makes a tour), by enumeration."""
    n = len(tour)
    t = list(tour)
    length = sum(cost[t[k], t[(k + 1) % n]] for k in range(n))
    best = 0.0
    for i, j, k in itertools.combinations(range(n), 3):
        a, b, c = t[i + 1:j + 1], t[j + 1:k + 1], t[k + 1:] + t[:i + 1]
        for first, second in ((a, b), (b, a)):
            for r1, r2 in itertools.product((False, True), repeat=2):
                x = first[::-1] if r1 else first
                y = second[::-1] if r2 else second
                new = c + x + y
                new_len = sum(cost[new[q], new[(q + 1) % n]] for q in range(n))
                best = max(best, length - new_len)
    return best


@pytest.mark.parametrize("seed", range(6))
def test_depth_one_is_a_true_3opt_local_optimum(seed: int, monkeypatch: pytest.MonkeyPatch) -> None:
    """With every node a candidate (K = n - 1 and the first-level breadth n), the LK step of depth 1
    (one 3-opt move, no chain) plus 2-opt and Or-opt leaves no improving 2-opt or 3-opt move."""
    n = 11
    xy = points(n, 40 + seed)
    monkeypatch.setattr(core, "LK_BREADTH", n)
    start = np.random.default_rng(seed).permutation(n)
    tour = optimise_points(xy, start, neighbours=n - 1, lk_depth=1)
    assert is_permutation(tour, n)
    assert tour_length_xy(xy, tour) <= tour_length_xy(xy, start)
    assert best_3opt_gain(dist(xy), tour) < 1e-7


def test_the_3opt_kinds_are_found_from_a_tour_one_move_away() -> None:
    """Each reconnection of three segments (the four pure 3-opt ones, reversals included), applied to
    an optimal tour of points on a circle, is undone by the depth-1 LK step alone (no Or-opt)."""
    n = 24
    ang = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    xy = np.c_[np.cos(ang), np.sin(ang)] * 500.0 + 500.0
    opt = tour_length_xy(xy, np.arange(n))
    base = list(range(n))
    a, b, c = base[3:9], base[9:16], base[16:] + base[:3]
    for x, y in ((a[::-1], b[::-1]), (b, a), (b, a[::-1]), (b[::-1], a)):
        start = np.array(c + x + y)
        assert tour_length_xy(xy, start) > opt + 1.0
        out = optimise_points(xy, start, neighbours=8, lk_depth=1, or_opt=True)
        assert tour_length_xy(xy, out) == pytest.approx(opt, rel=1e-12)


@pytest.mark.parametrize("n", [8, 9, 17, 60, 240])
def test_lk_and_bridge_give_permutations_never_longer(n: int) -> None:
    xy = points(n, n)
    start = np.random.default_rng(n).permutation(n)
    runs = ((1, "segment", 0), (25, "segment", 0), (25, "bridge", 20 * n), (3, "bridge", 5 * n))
    for depth, kick, kicks in runs:
        tour = optimise_points(xy, start, max_kicks=kicks, seed=1, accept=0.3, lk_depth=depth, kick=kick)
        assert is_permutation(tour, n)
        assert tour_length_xy(xy, tour) <= tour_length_xy(xy, start) + 1e-9
    plain = optimise_points(xy, start)
    deep = optimise_points(xy, start, lk_depth=25)
    assert is_permutation(deep, n)
    if n >= 60:
        assert tour_length_xy(xy, deep) < tour_length_xy(xy, plain)     # stronger than 2-opt + Or-opt


@pytest.mark.parametrize("seed", range(3))
def test_lk_with_bridge_kicks_reaches_the_brute_force_optimum(seed: int) -> None:
    xy = points(9, 70 + seed)
    cost = dist(xy)
    opt = min(sum(cost[p[k], p[(k + 1) % 9]] for k in range(9)) for p in
              ((0, *q) for q in itertools.permutations(range(1, 9))))
    tour = optimise_points(xy, max_kicks=300, seed=seed, accept=0.3, lk_depth=25, kick="bridge")
    assert tour_length_xy(xy, tour) == pytest.approx(opt, rel=1e-12)


def test_fixed_edge_same_seed_and_time_limit() -> None:
    xy = points(400, 9)
    xy[7] = xy[200] + 900.0                                  # a far-away pair held together
    runs = [optimise_points(xy, max_kicks=3000, seed=5, accept=0.3, fixed_edge=(7, 200), lk_depth=25,
                            kick="bridge", time_limit_s=limit) for limit in (None, None, 1e6)]
    for tour in runs:
        assert is_permutation(tour, 400)
        i = int(np.flatnonzero(tour == 7)[0])
        assert 200 in (tour[(i + 1) % 400], tour[i - 1])
    assert np.array_equal(runs[0], runs[1]) and np.array_equal(runs[0], runs[2])
    other = optimise_points(xy, max_kicks=3000, seed=6, accept=0.3, fixed_edge=(7, 200), lk_depth=25,
                            kick="bridge")
    assert is_permutation(other, 400)
    t = time.perf_counter()
    optimise_points(points(3000, 6), max_kicks=10**7, seed=0, lk_depth=25, kick="bridge", time_limit_s=0.3)
    assert time.perf_counter() - t < 5.0                      # stopped by the limit, not 10^7 kicks


def test_open_path_with_lk_keeps_its_ends() -> None:
    n = 80
    rng = np.random.default_rng(3)
    problem = Problem(np.array([1000.0, 1000.0]), rng.uniform(0, 2000, (n, 2)), np.full(n, 1e4),
                      np.zeros(n), start=np.array([10.0, 20.0]))
    sol = solve(problem, "ils", seed=2, lk=True)
    assert sorted(sol.route.tolist()) == list(range(n))
    again = solve(problem, "ils", seed=2, lk=True)
    assert np.array_equal(sol.route, again.route)
    plain = solve(problem, "ils", seed=2, lk=False)
    assert sorted(plain.route.tolist()) == list(range(n))
    assert problem.length_m(sol.route) <= problem.length_m(plain.route) + 1e-6


def test_first_tour_uses_lk_from_tour_lk_from_nodes() -> None:
    assert rules.TOUR_LK_FROM == 8
    assert rules.default_lk(8, tour=True) and not rules.default_lk(7, tour=True)
    assert not rules.default_lk(100) and rules.default_lk(100, tour=True)
    assert rules.default_stall(100, lk=True) == 150
    assert rules.default_stall(100, lk=False) == 300
    assert rules.default_stall(1000, lk=True) > rules.default_kicks(1000, lk=True)


def test_first_tour_search_leaves_a_deep_local_optimum() -> None:
    """An instance (uniform, N = 100) where 2-opt + Or-opt with segment swaps and its stall rule (300
    kicks) stops 3.6 % above the best tour known (LKH-3, 5 runs): the LK step with double bridges does not."""
    n = 100
    rng = np.random.default_rng(np.random.SeedSequence([n, 34]))
    problem = Problem(np.array([1000.0, 1000.0]), rng.uniform(0, 2000, (n, 2)), np.full(n, 1e4), np.zeros(n))
    old = solve(problem, "ils", seed=0, lk=False)
    new = solve(problem, "ils", seed=0)
    assert problem.length_m(new.route) < problem.length_m(old.route) - 1.0


def test_ils_switches_to_lk_from_lk_from_nodes() -> None:
    assert rules.LK_FROM == 500
    assert not rules.default_lk(499) and rules.default_lk(500)
    assert rules.default_kicks(498) == rules.KICKS_PER_NODE * 498
    assert rules.default_kicks(499) == 12 * 499         # random-walk kicks from 500 to 1500 nodes
    assert rules.default_kicks(1000) == 9000            # no LK window up to 1100 nodes: 9 kicks per node
    assert rules.default_kicks(1200) == 14_400
    assert rules.default_kicks(1499) == round(rules.lk_kicks_per_node(1499) * 1499) > 10 * 1499
    assert rules.default_kicks(10_000) == 80_000        # the two-level list from 2000 nodes (test_two_level)
    assert rules.default_kicks(100, lk=True) == 500
    assert rules._lk_options(None, 499) == {}
    assert rules._lk_options(None, 500)["greedy_tail"] == rules.GREEDY_TAIL == 0.3
    # blocks of 50 up to 1000 hotspots (the tours of the fifth round), growing to 100 at 10,000
    assert rules._lk_options(None, 1001)["kick_block"] == 50 == core.KICK_BLOCK
    assert [rules.lk_kick_block(m) for m in (500, 1001, 5001, 10_001, 100_001)] == [50, 50, 81, 100, 100]


def test_walk_kicks_from_lk_from_to_walk_to_nodes() -> None:
    assert [rules.lk_kick(m) for m in (100, 499, 500, 1001, 1500, 1501, 10_001)] == \
        ["bridge", "bridge", "walk", "walk", "walk", "bridge", "bridge"]
    assert rules._lk_options(None, 1001)["kick"] == "walk"
    assert rules._lk_options(None, 1999)["kick"] == "bridge"
    assert rules._lk_options(None, 2001)["kick"] == "walk"           # on the two-level list (test_two_level)
    assert rules.lk_kicks_per_node(99) == 5.0 and rules.lk_kicks_per_node(1998) > 11.2   # twice, > WALK_TO
    assert rules.lk_kicks_per_node(1998) == rules.BRIDGE_FACTOR_BEYOND_WALK * 5.0 * (1998 / 1000) ** 0.18
    assert rules.lk_kicks_per_node(10_000) == 8.0
    assert rules.lk_kicks_per_node(499) == rules.WALK_KICKS_PER_NODE == 12.0
    assert rules.lk_kicks_per_node(750) == 10.5 and rules.lk_kicks_per_node(1000) == 9.0
    assert rules.lk_kicks_per_node(1099) == rules.WHOLE_TOUR_KICKS_PER_NODE == 9.0
    assert rules.lk_kicks_per_node(1100) == rules.lk_kicks_per_node(1499) == 12.0


def test_no_lk_window_with_walk_kicks_up_to_whole_tour_to_nodes() -> None:
    assert [rules.lk_window(m) for m in (100, 499, 500, 1001, 1100, 1101, 1500, 10_001)] == \
        [None, None, 0, 0, 0, None, None, None]
    assert rules._lk_options(None, 1001)["lk_window"] == 0
    assert rules._lk_options(None, 2001)["lk_window"] is None
    assert rules._lk_options(True, 101)["lk_window"] is None


def test_lk_without_window_gives_valid_repeatable_tours_and_keeps_a_fixed_edge() -> None:
    """``lk_window=0``: non-closing moves anywhere in the tour; a permutation, never longer than the
    windowed local search's start, the same for the same seed, the fixed edge kept; a window that
    covers the tour is the same search as none."""
    xy = points(700, 4)
    xy[3] = xy[500] + 800.0
    opts = dict(max_kicks=700, accept=0.3, lk_depth=25, kick="walk", greedy_tail=0.3, fixed_edge=(3, 500))
    a, b = (optimise_points(xy, seed=2, lk_window=0, **opts) for _ in range(2))
    assert is_permutation(a, 700) and np.array_equal(a, b)
    i = int(np.flatnonzero(a == 3)[0])
    assert 500 in (a[(i + 1) % 700], a[i - 1])
    start = optimise_points(xy, fixed_edge=(3, 500))
    assert tour_length_xy(xy, a) <= tour_length_xy(xy, start) + 1e-9
    assert np.array_equal(a, optimise_points(xy, seed=2, lk_window=350, **opts))
    assert not np.array_equal(a, optimise_points(xy, seed=2, lk_window=20, **opts))
    with pytest.raises(SolverError, match="lk_window"):
        optimise_points(xy, lk_window=-1)


def test_walk_kick_gives_valid_repeatable_tours_and_keeps_a_fixed_edge() -> None:
    """The random-walk double bridge: a permutation never longer than the local optimum it starts
    from, the same for the same seed, another for another seed; a fixed edge stays."""
    xy = points(600, 5)
    run = dict(max_kicks=1500, accept=0.3, lk_depth=25, kick="walk", greedy_tail=0.3)
    start = optimise_points(xy, None, lk_depth=25)
    a = optimise_points(xy, start, seed=3, **run)
    assert is_permutation(a, 600) and tour_length_xy(xy, a) < tour_length_xy(xy, start) - 1e-6
    assert np.array_equal(optimise_points(xy, start, seed=3, **run), a)
    assert not np.array_equal(optimise_points(xy, start, seed=4, **run), a)
    u, v = int(start[10]), int(start[11])
    fixed = optimise_points(xy, start, seed=3, fixed_edge=(u, v), **run)
    i = int(np.flatnonzero(fixed == u)[0])
    assert v in (fixed[(i + 1) % 600], fixed[i - 1])


def test_kick_block_sets_the_largest_block_of_a_kick() -> None:
    """kick_block=None is the default block (:data:`KICK_BLOCK`, the same tour); another block gives
    another walk, a valid tour never longer than the start, the same for the same seed."""
    xy = points(600, 21)
    start = np.arange(600)
    run = dict(max_kicks=1200, seed=2, accept=0.3, lk_depth=25, kick="bridge", greedy_tail=0.3)
    default = optimise_points(xy, start, **run)
    assert np.array_equal(optimise_points(xy, start, kick_block=core.KICK_BLOCK, **run), default)
    big = optimise_points(xy, start, kick_block=120, **run)
    assert is_permutation(big, 600) and not np.array_equal(big, default)
    assert tour_length_xy(xy, big) <= tour_length_xy(xy, start)
    assert np.array_equal(optimise_points(xy, start, kick_block=120, **run), big)
    one = optimise_points(xy, start, kick_block=1, max_kicks=300, seed=1, kick="segment")
    assert is_permutation(one, 600)
    for bad in (0, -3, 2.5, True, "50"):
        with pytest.raises(SolverError, match="kick_block"):
            optimise_points(xy, kick_block=bad)


def test_bad_options() -> None:
    xy = points(20, 0)
    for bad in (-1, True, 2.5):
        with pytest.raises(SolverError, match="lk_depth"):
            optimise_points(xy, lk_depth=bad)
    with pytest.raises(SolverError, match="kick"):
        optimise_points(xy, kick="triple")
    problem = Problem(np.array([1000.0, 1000.0]), xy * 2.0, np.full(20, 1e4), np.zeros(20))
    with pytest.raises(SolverError, match="lk"):
        solve(problem, "ils", lk="yes")


def test_interpreted_lk_matches_the_compiled() -> None:
    code = """
import json, numpy as np
from uavai.routing import optimise_points
xy = np.random.default_rng(8).uniform(0, 1000, (40, 2))
tour = optimise_points(xy, None, max_kicks=150, seed=3, accept=0.3, lk_depth=25, kick="bridge")
print(json.dumps(tour.tolist()))
"""
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).parents[2] / "src"), UAVAI_KERNELS="interpret")
    out = subprocess.run([sys.executable, "-W", "error", "-c", code], capture_output=True, text=True, env=env,
                         check=True)
    xy = np.random.default_rng(8).uniform(0, 1000, (40, 2))
    tour = optimise_points(xy, None, max_kicks=150, seed=3, accept=0.3, lk_depth=25, kick="bridge")
    assert json.loads(out.stdout.strip().splitlines()[-1]) == tour.tolist()


@pytest.mark.parametrize("kick", ["bridge", "segment"])
def test_greedy_tail_is_acceptance_zero_on_the_last_kicks(kick: str) -> None:
    """greedy_tail = 1: every kick accepts only tours that are not longer, the run of accept = 0; 0: the
    run without it; between, the tail counts kicks over the time limit's chunks (the same tour)."""
    xy = points(300, 12)
    run = dict(max_kicks=900, seed=4, lk_depth=25, kick=kick)
    greedy = optimise_points(xy, accept=0.0, **run)
    assert np.array_equal(optimise_points(xy, accept=0.3, greedy_tail=1.0, **run), greedy)
    walk = optimise_points(xy, accept=0.3, **run)
    assert np.array_equal(optimise_points(xy, accept=0.3, greedy_tail=0.0, **run), walk)
    tail = optimise_points(xy, accept=0.3, greedy_tail=0.4, **run)
    assert is_permutation(tail, 300)
    if kick == "bridge":                                      # here the tail changes the tour
        assert not np.array_equal(tail, walk) and not np.array_equal(tail, greedy)
    assert np.array_equal(optimise_points(xy, accept=0.3, greedy_tail=0.4, time_limit_s=1e6, **run), tail)
    start = np.arange(300)
    assert tour_length_xy(xy, optimise_points(xy, start, accept=0.3, greedy_tail=0.4, **run)) <= \
        tour_length_xy(xy, start)


def test_greedy_tail_bad_values() -> None:
    for bad in (-0.1, 1.5, float("nan")):
        with pytest.raises(SolverError, match="greedy_tail"):
            optimise_points(points(20, 0), greedy_tail=bad)
