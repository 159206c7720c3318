"""The two-level list tour (kernels.two_level) against a plain array tour, and the local search on it
(kernels.lk_two_level): the same cycle after random flips, succ / pred / between, validity of the
searched tours, local optimality, repeatability for a seed, undo of rejected kicks."""

from __future__ import annotations

import numpy as np
import pytest

from uavai.routing import optimise_points, tour_length_xy
from uavai.routing.kernels import lk_two_level as lk2
from uavai.routing.kernels import local_search as core
from uavai.routing.kernels import two_level as tl


def cycle(tour: np.ndarray) -> tuple[int, ...]:
    """The cycle of a tour in one canonical form: from node 0, towards its smaller neighbour."""
    t = np.roll(np.asarray(tour), -int(np.flatnonzero(np.asarray(tour) == 0)[0]))
    if t[-1] < t[1]:
        t = np.r_[t[:1], t[1:][::-1]]
    return tuple(int(v) for v in t)


def listed(nd: np.ndarray, sg: np.ndarray) -> np.ndarray:
    out = np.empty(len(nd), dtype=np.int64)
    tl.to_array(nd, sg, 0, out)
    return out


def check_structure(nd: np.ndarray, sg: np.ndarray) -> None:
    """Every invariant of the list: segment sizes and ranks, the links inside and between segments,
    succ and pred inverse of each other over one full turn."""
    n = len(nd)
    seen = 0
    for s in range(len(sg)):
        v, r, prev = sg[s, tl.FIRST], 0, -1
        lo = nd[v, tl.RANK]
        while v >= 0:
            assert nd[v, tl.SEG] == s and nd[v, tl.RANK] - lo == r and nd[v, tl.PREV] == prev
            prev, v, r = v, nd[v, tl.NEXT], r + 1
        assert prev == sg[s, tl.LAST] and r == sg[s, tl.SIZE] and r > 0
        seen += r
        assert sg[sg[s, tl.SNEXT], tl.SPREV] == s
        assert sg[sg[s, tl.SNEXT], tl.SRANK] == (sg[s, tl.SRANK] + 1) % len(sg)
    assert seen == n
    tour = listed(nd, sg)
    assert sorted(tour.tolist()) == list(range(n))
    for i in range(n):
        assert tl.pred(nd, sg, tour[(i + 1) % n]) == tour[i]
        assert tl.key(nd, sg, tour[i]) != tl.key(nd, sg, tour[(i + 1) % n])


def array_flip(tour: list[int], b: int, d: int) -> list[int]:
    """The tour with its path b..d (tour order) reversed."""
    i = tour.index(b)
    t = tour[i:] + tour[:i]
    j = t.index(d)
    return t[:j + 1][::-1] + t[j + 1:]


@pytest.mark.parametrize("n,group,seed", [(4, 2, 0), (7, 2, 1), (30, 5, 2), (101, 10, 3), (400, 20, 4),
                                          (64, 64, 5)])
def test_random_flips_give_the_array_tours_cycle(n: int, group: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    tour = rng.permutation(n).astype(np.int64)
    nd, sg, flag = tl.build(tour, group)
    assert np.array_equal(listed(nd, sg), np.roll(tour, -int(np.flatnonzero(tour == 0)[0])))
    check_structure(nd, sg)
    for it in range(300):
        b, d = (int(v) for v in rng.choice(n, 2))
        ref = array_flip(listed(nd, sg).tolist(), b, d)       # the path b..d in the list's tour order
        tl.flip(nd, sg, flag, b, d)
        assert cycle(listed(nd, sg)) == cycle(ref)
        if it % 25 == 0:
            check_structure(nd, sg)
        if flag[0]:
            before = listed(nd, sg)
            tl.rebuild(nd, sg, flag)
            assert np.array_equal(listed(nd, sg), before)
    check_structure(nd, sg)


def test_succ_pred_between_match_the_array() -> None:
    rng = np.random.default_rng(7)
    n = 200
    nd, sg, flag = tl.build(rng.permutation(n).astype(np.int64), 14)
    for _ in range(100):
        b, d = (int(v) for v in rng.choice(n, 2, replace=False))
        tl.flip(nd, sg, flag, b, d)
    t = listed(nd, sg).tolist()
    pos = {v: i for i, v in enumerate(t)}
    for _ in range(2000):
        a, b, c = (int(v) for v in rng.choice(n, 3))
        assert tl.succ(nd, sg, a) == t[(pos[a] + 1) % n]
        assert tl.pred(nd, sg, a) == t[pos[a] - 1]
        on_path = (pos[b] - pos[a]) % n <= (pos[c] - pos[a]) % n
        assert tl.between(nd, sg, a, b, c) == on_path
        assert tl.between_dr(nd, sg, c, b, a, -1) == on_path


def test_move2_is_the_array_2opt_move() -> None:
    rng = np.random.default_rng(8)
    n = 150
    nd, sg, flag = tl.build(np.arange(n, dtype=np.int64), 12)
    for _ in range(300):
        t = listed(nd, sg).tolist()
        i, j = sorted(int(v) for v in rng.choice(n, 2, replace=False))
        if j == i + 1 or (i == 0 and j == n - 1):
            continue
        a, a2, b, b2 = t[i], t[i + 1], t[j], t[(j + 1) % n]
        if rng.random() < 0.5:                      # the same move, named against the tour order
            a, a2, b, b2 = b2, b, a2, a
        tl.move2(nd, sg, flag, a, a2, b, b2)
        edges = {frozenset((t[k], t[(k + 1) % n])) for k in range(n)}
        edges -= {frozenset((a, a2)), frozenset((b, b2))}
        edges |= {frozenset((a, b)), frozenset((a2, b2))}
        new = listed(nd, sg).tolist()
        assert {frozenset((new[k], new[(k + 1) % n])) for k in range(n)} == edges


def run(xy: np.ndarray, seed: int, kicks: int, kick: int = lk2.KICK_WALK, fixed=(-1, -1)) -> np.ndarray:
    n = len(xy)
    neigh = core.neighbour_lists_xy(xy, 10)
    tour = core._greedy(core._NO_COST, xy, neigh, -1, -1)
    if fixed[0] >= 0:
        fixed = (int(tour[0]), int(tour[1]))
    dn = core._cand_dist(core._NO_COST, xy, neigh)
    lko = np.array([25, core.LK_BREADTH, 0], dtype=np.int64)
    out = lk2.search(core._NO_COST, xy, neigh, dn, tour, fixed[0], fixed[1], lko=lko, max_kicks=kicks,
                     stall_kicks=0, seed=seed, accept=0.3, deadline=None, kick=kick, block=50,
                     greedy_tail=0.3)
    if fixed[0] >= 0:
        i = int(np.flatnonzero(out == fixed[0])[0])
        assert fixed[1] in (out[(i + 1) % n], out[i - 1])
    return out


@pytest.mark.parametrize("kick", [lk2.KICK_BLOCK, lk2.KICK_WALK])
def test_search_valid_repeatable_and_no_worse(kick: int) -> None:
    xy = np.random.default_rng(3).uniform(0, 1000, (600, 2))
    greedy = core._greedy(core._NO_COST, xy, core.neighbour_lists_xy(xy, 10), -1, -1)
    a = run(xy, 5, 600, kick)
    assert sorted(a.tolist()) == list(range(len(xy)))
    assert np.array_equal(a, run(xy, 5, 600, kick))
    assert not np.array_equal(a, run(xy, 6, 600, kick))
    descent = run(xy, 5, 0, kick)
    assert tour_length_xy(xy, a) < tour_length_xy(xy, descent) < tour_length_xy(xy, greedy)
    run(xy, 5, 300, kick, fixed=(0, 0))


def test_descent_is_2opt_and_oropt_optimal() -> None:
    """No improving 2-opt move among all pairs of edges with a candidate endpoint, and no improving
    move of one node, after the descent on the list (the same moves as the array tour's search)."""
    xy = np.random.default_rng(11).uniform(0, 1000, (300, 2))
    t = run(xy, 0, 0)
    n = len(t)
    d = np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1))
    nxt = np.roll(t, -1)
    length = d[t, nxt]
    neigh = core.neighbour_lists_xy(xy, 10)
    pos = np.empty(n, dtype=np.int64)
    pos[t] = np.arange(n)
    for i in range(n):
        a, a2 = t[i], nxt[i]
        for c in neigh[a]:
            j = pos[c]
            c2 = nxt[j]
            if c in (a, a2) or c2 == a:
                continue
            assert length[i] + length[j] - d[a, c] - d[a2, c2] <= 1e-7
    for i in range(n):                          # Or-opt of one node to any edge next to a candidate
        p, v, q = t[i - 1], t[i], t[(i + 1) % n]
        g0 = d[p, v] + d[v, q] - d[p, q]
        for c in neigh[v]:
            j = pos[c]
            for e in ((t[j], t[(j + 1) % n]), (t[j - 1], t[j])):
                if v in e:
                    continue
                assert g0 - (d[e[0], v] + d[v, e[1]] - d[e[0], e[1]]) <= 1e-7


def test_search_matches_the_array_tour_in_quality() -> None:
    """At 2000 points the list search (no window, block double bridges) is about as short as the array
    tour's with the same options and kicks (a check of the port, not of the speed)."""
    xy = np.random.default_rng(4).uniform(0, 2000, (2000, 2))
    arr = optimise_points(xy, None, max_kicks=4000, seed=1, accept=0.3, lk_depth=25, kick="bridge",
                          greedy_tail=0.3)
    lst = run(xy, 1, 4000, lk2.KICK_BLOCK)
    ratio = tour_length_xy(xy, lst) / tour_length_xy(xy, arr)
    assert 0.995 < ratio < 1.005


def test_optimise_points_two_level_option() -> None:
    """``optimise_points(tour_list="two-level")``: a valid tour, repeatable, no longer than the array
    tour's descent alone; refused without the LK step or with the segment kick."""
    from uavai.errors import SolverError

    xy = np.random.default_rng(9).uniform(0, 2000, (700, 2))
    opts = {"max_kicks": 700, "seed": 2, "accept": 0.3, "lk_depth": 25, "kick": "walk", "greedy_tail": 0.3}
    a = optimise_points(xy, None, tour_list="two-level", **opts)
    assert sorted(a.tolist()) == list(range(len(xy)))
    assert np.array_equal(a, optimise_points(xy, None, tour_list="two-level", **opts))
    descent = optimise_points(xy, None, lk_depth=25)
    assert tour_length_xy(xy, a) < tour_length_xy(xy, descent)
    path = optimise_points(xy, None, fixed_edge=(3, 5), tour_list="two-level", **opts)
    i = int(np.flatnonzero(path == 3)[0])
    assert 5 in (path[(i + 1) % len(xy)], path[i - 1])
    for bad in ({"tour_list": "linked"}, {"tour_list": "two-level", "lk_depth": 0},
                {"tour_list": "two-level", "kick": "segment"}):
        with pytest.raises(SolverError, match="tour_list"):
            optimise_points(xy, None, **{**opts, **bad})


def test_the_switch_by_size() -> None:
    """``ils``'s options take the two-level list with walk kicks from ``TWO_LEVEL_FROM`` nodes only:
    below it the options (and so the routes) are those of the array tour."""
    from uavai.routing.tsp import tour as rules

    assert rules.TWO_LEVEL_FROM == 2000
    for m in (10, 499, 500, 1000, 1500, 1501, 1999):
        assert "tour_list" not in rules._lk_options(None, m)
    for m in (2000, 10_001):
        opts = rules._lk_options(None, m)
        assert opts["tour_list"] == "two-level" and opts["kick"] == "walk"
    assert "tour_list" not in rules._lk_options(False, 5000)
    for n in (499, 999, 1499, 1998):
        assert rules.default_kicks(n, True) == round(rules.lk_kicks_per_node(n) * n)
    assert rules.default_kicks(1998, True) == round(2 * min(7.5, max(5.0, 5.0 * 1.998 ** 0.18)) * 1998)
    assert rules.default_kicks(1999, True) == 7 * 1999
    assert rules.default_kicks(10_000, True) == 80_000
