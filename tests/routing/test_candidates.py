"""Alpha-nearness candidates: alpha values against brute-force 1-trees, determinism, use in the ILS."""

from __future__ import annotations

import numpy as np
import pytest

from uavai.errors import SolverError
from uavai.routing import optimise_points, tour_length_xy
from uavai.routing.kernels.candidates import alpha_candidates, sparse_graph
from uavai.routing.kernels.local_search import neighbour_lists_xy, search_candidates


def _mst_length(c: np.ndarray, nodes: list[int], forced: tuple[int, int] | None = None) -> float:
    """Kruskal over every pair of ``nodes`` (a forced edge first)."""
    root = {v: v for v in nodes}

    def find(v: int) -> int:
        while root[v] != v:
            v = root[v]
        return v

    total = 0.0
    if forced is not None:
        root[find(forced[0])] = find(forced[1])
        total += c[forced]
    for w, i, j in sorted((c[i, j], i, j) for a, i in enumerate(nodes) for j in nodes[a + 1:]):
        ri, rj = find(i), find(j)
        if ri != rj:
            root[ri] = rj
            total += w
    return total


def _brute_alpha(xy: np.ndarray, pi: np.ndarray, s: int) -> tuple[np.ndarray, float]:
    """alpha(i, j) = (the minimum 1-tree containing (i, j)) - (the minimum 1-tree), by enumeration."""
    n = len(xy)
    c = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1)) + pi[:, None] + pi[None]
    others = [v for v in range(n) if v != s]
    cheapest = sorted(c[s, j] for j in others)
    tree = _mst_length(c, others)
    base = tree + cheapest[0] + cheapest[1]
    alpha = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            if s in (i, j):
                o = j if i == s else i
                rest = min(c[s, q] for q in others if q != o)
                alpha[i, j] = tree + c[s, o] + rest - base
            else:
                alpha[i, j] = _mst_length(c, others, (i, j)) + cheapest[0] + cheapest[1] - base
    return alpha, base - 2.0 * pi.sum()


@pytest.mark.parametrize("seed,special,iterations", [(0, 0, 0), (1, 3, 0), (2, 0, 30), (3, 5, 30)])
def test_alpha_values_match_brute_force(seed: int, special: int, iterations: int) -> None:
    n = 9
    xy = np.random.default_rng(seed).uniform(0, 100, (n, 2))
    res = alpha_candidates(xy, neighbour_lists_xy(xy, n - 1), k=n - 1, special=special,
                           iterations=iterations)
    alpha, bound = _brute_alpha(xy, res.pi, special)
    assert res.bound == pytest.approx(bound, abs=1e-9)
    for i in range(n):
        assert sorted(res.cand[i]) == [j for j in range(n) if j != i]
        np.testing.assert_allclose(res.alpha[i], alpha[i, res.cand[i]], atol=1e-9)
        assert np.all(np.diff(res.alpha[i]) >= 0)               # alpha-nearest first
    if iterations == 0:
        assert not res.pi.any()
    else:
        assert res.pi.any()
    # tree edges (alpha 0) are exactly the 1-tree's n edges, each seen from both ends
    assert int((alpha[~np.eye(n, dtype=bool)] < 1e-9).sum()) >= 2 * n


def test_ascent_raises_the_bound_and_keeps_alpha_small_lists_sound() -> None:
    rng = np.random.default_rng(4)
    xy = rng.uniform(0, 2000, (300, 2))
    near = neighbour_lists_xy(xy, 30)
    plain = alpha_candidates(xy, near, iterations=0)
    res = alpha_candidates(xy, near)
    assert plain.bound < res.bound < tour_length_xy(xy, optimise_points(xy, None, max_kicks=3000))
    assert res.cand.shape == (300, 5) and res.alpha.min() >= -1e-9
    assert np.all(res.cand != np.arange(300)[:, None])
    again = alpha_candidates(xy, near)
    assert np.array_equal(res.cand, again.cand) and np.array_equal(res.pi, again.pi)
    # every tree neighbour (alpha 0) is among the candidates when a node has at most 5 of them
    assert (res.alpha[:, 0] < 1e-9).all()


def test_disconnected_sparse_graph_still_spans() -> None:
    # two far clusters with 3 nearest points each: the sparse graph has two components
    rng = np.random.default_rng(5)
    xy = np.vstack([rng.uniform(0, 10, (12, 2)), rng.uniform(0, 10, (12, 2)) + 1e4])
    near = neighbour_lists_xy(xy, 3)
    start, adj = sparse_graph(xy, near, nearest=3, quadrant=0)
    assert not (np.isin(adj[start[0]:start[12]], np.arange(12, 24))).any()
    res = alpha_candidates(xy, near, k=4)
    assert res.cand.shape == (24, 4) and np.isfinite(res.alpha).all() and np.isfinite(res.bound)
    assert res.bound > 1e4 * np.sqrt(2.0) - 20.0     # the 1-tree crosses between the clusters


def test_search_candidates_are_nearest_first_and_bad_input() -> None:
    xy = np.random.default_rng(6).uniform(0, 1000, (50, 2))
    cand = search_candidates(xy, neighbour_lists_xy(xy, 30))
    d = np.hypot(*(xy[cand] - xy[:, None, :]).transpose(2, 0, 1))
    assert np.all(np.diff(d, axis=1) >= 0)
    with pytest.raises(SolverError):
        alpha_candidates(xy[:2], neighbour_lists_xy(xy[:2], 1))
    with pytest.raises(SolverError):
        alpha_candidates(xy, neighbour_lists_xy(xy, 5), special=50)
    with pytest.raises(SolverError):
        optimise_points(xy, candidates="delaunay")


@pytest.mark.parametrize("seed", [0, 1])
def test_ils_with_alpha_candidates_never_longer_and_repeatable(seed: int) -> None:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, 1000, (120, 2))
    start = rng.permutation(120)
    out = optimise_points(xy, start, max_kicks=300, seed=seed, candidates="alpha", or3opt=True)
    assert sorted(out) == list(range(120))
    assert tour_length_xy(xy, out) <= tour_length_xy(xy, start)
    again = optimise_points(xy, start, max_kicks=300, seed=seed, candidates="alpha", or3opt=True)
    assert np.array_equal(out, again)
    fixed = optimise_points(xy, None, max_kicks=100, seed=seed, candidates="alpha", fixed_edge=(3, 7))
    i = int(np.flatnonzero(fixed == 3)[0])
    assert 7 in (fixed[(i + 1) % 120], fixed[i - 1])


def test_interpreted_candidates_and_search_match_the_compiled() -> None:
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    code = """
import json, numpy as np
from uavai.routing.kernels.candidates import alpha_candidates
from uavai.routing import optimise_points
from uavai.routing.kernels.local_search import neighbour_lists_xy
xy = np.random.default_rng(8).uniform(0, 1000, (40, 2))
res = alpha_candidates(xy, neighbour_lists_xy(xy, 30))
tour = optimise_points(xy, None, max_kicks=200, seed=3, candidates="alpha")
print(json.dumps({"cand": res.cand.tolist(), "bound": res.bound, "tour": tour.tolist()}))
"""
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).parents[2] / "src"), UAVAI_KERNELS="interpret")
    out = subprocess.run([sys.executable, "-W", "error", "-c", code], capture_output=True, text=True, env=env,
                         check=True)
    interpreted = json.loads(out.stdout.strip().splitlines()[-1])
    xy = np.random.default_rng(8).uniform(0, 1000, (40, 2))
    res = alpha_candidates(xy, neighbour_lists_xy(xy, 30))
    tour = optimise_points(xy, None, max_kicks=200, seed=3, candidates="alpha")
    assert interpreted["cand"] == res.cand.tolist()
    assert interpreted["bound"] == pytest.approx(res.bound, rel=1e-12)
    assert interpreted["tour"] == tour.tolist()
