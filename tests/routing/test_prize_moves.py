"""The compiled greedy moves of the prize-collecting step (uavai.routing.prize_moves) give the same
routes as the vectorised NumPy moves they replaced (kept here as the reference, verbatim), move by move
and over whole prize_collect runs, with and without a budget, a start and required hotspots."""

from __future__ import annotations

import numpy as np
import pytest

from uavai.errors import SolverError
from uavai.params import TSPWPParams
from uavai.routing import prize
from uavai.routing.prize_moves import pairwise_sum
from uavai.routing.tspwp import Problem

EPS = 1e-12
BLOCK = 1 << 22


# ---- the reference: the vectorised moves as they were --------------------------------------------

def _dist(pts: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Euclidean distances between the nodes i and j (broadcast), as in :attr:`Problem.dist_m`."""
    diff = pts[i] - pts[j]
    return np.sqrt(np.einsum("...k,...k->...", diff, diff))


def _path(route: np.ndarray, n: int) -> np.ndarray:
    return np.concatenate([[n + 1], route + 1, [0]])


def _detours(pts: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Detour (m) of every inner node of ``path``."""
    prev, cur, nxt = path[:-2], path[1:-1], path[2:]
    return _dist(pts, prev, cur) + _dist(pts, cur, nxt) - _dist(pts, prev, nxt)


def _time_s(problem: Problem, pts: np.ndarray, route: np.ndarray) -> float:
    path = _path(route, problem.n)
    return (float(_dist(pts, path[:-1], path[1:]).sum()) / problem.speed_mps
            + float(problem.service_s[route].sum()))


def _fit_budget(problem: Problem, pts: np.ndarray, route: np.ndarray, required: np.ndarray) -> np.ndarray:
    budget = problem.weights.budget_s
    if budget is None:
        return route
    while _time_s(problem, pts, route) > budget + 1e-9:
        free = ~required[route]
        if not free.any():
            raise SolverError("no route visits every required hotspot within the budget "
                              f"({budget:g} s)")
        saved_s = _detours(pts, _path(route, problem.n)) / problem.speed_mps + problem.service_s[route]
        ratio = np.where(free, problem.prize_mbps[route] / np.maximum(saved_s, EPS), np.inf)
        route = np.delete(route, int(np.argmin(ratio)))
    return route


def _drop(problem: Problem, pts: np.ndarray, route: np.ndarray, required: np.ndarray) -> np.ndarray:
    w = problem.weights
    while len(route):
        gain = (w.alpha * _detours(pts, _path(route, problem.n)) / 1000.0
                - w.beta * problem.prize_mbps[route])
        gain[required[route]] = -np.inf
        k = int(np.argmax(gain))
        if gain[k] <= EPS:
            break
        route = np.delete(route, k)
    return route




def _add(problem: Problem, pts: np.ndarray, route: np.ndarray) -> np.ndarray:
    w = problem.weights
    budget = problem.weights.budget_s
    n = problem.n
    while True:
        skipped = np.setdiff1d(np.arange(n), route)
        if skipped.size == 0:
            return route
        path = _path(route, n)
        a, b = path[:-1], path[1:]
        ab = _dist(pts, a, b)
        slack = None if budget is None else budget - _time_s(problem, pts, route)
        edge = np.empty(len(skipped), dtype=np.int64)
        best = np.empty(len(skipped))
        rows = max(1, BLOCK // len(a))
        for lo in range(0, len(skipped), rows):
            part = skipped[lo:lo + rows]
            v = part[:, None] + 1
            ins = _dist(pts, v, a[None, :]) + _dist(pts, v, b[None, :]) - ab[None, :]   # metres
            if slack is not None:
                extra = ins / problem.speed_mps + problem.service_s[part][:, None]
                ins = np.where(extra <= slack + 1e-9, ins, np.inf)
            edge[lo:lo + rows] = np.argmin(ins, axis=1)
            best[lo:lo + rows] = ins[np.arange(len(part)), edge[lo:lo + rows]]
        profit = w.beta * problem.prize_mbps[skipped] - w.alpha * best / 1000.0
        if slack is None:
            k = int(np.argmax(profit))
        else:                       # under a budget: the most profit per second of the budget used
            used = best / problem.speed_mps + problem.service_s[skipped]
            ratio = np.full(len(profit), -np.inf)
            np.divide(profit, np.maximum(used, EPS), out=ratio, where=profit > EPS)
            k = int(np.argmax(ratio))
        if not profit[k] > EPS:
            return route
        route = np.insert(route, int(edge[k]), skipped[k])


def _swap(problem: Problem, pts: np.ndarray, route: np.ndarray, required: np.ndarray) -> np.ndarray:
    """Best improving exchanges: a visited non-required hotspot v out, a skipped one u in at its
    cheapest edge of the route without v, while one lowers eq. 2 and fits the budget (the R part and
    the detours exact for the current order)."""
    w = problem.weights
    budget = w.budget_s
    n = problem.n
    speed = problem.speed_mps
    while len(route):
        skipped = np.setdiff1d(np.arange(n), route)
        out = np.flatnonzero(~required[route])
        if skipped.size == 0 or out.size == 0 or len(skipped) * len(route) > BLOCK:
            return route
        path = _path(route, n)
        a, b = path[:-1], path[1:]
        v = skipped[:, None] + 1
        ins = _dist(pts, v, a[None, :]) + _dist(pts, v, b[None, :]) - _dist(pts, a, b)[None, :]  # (S, E)
        # cheapest edge of the route without hotspot k: every edge but k's two (k, k + 1), or the
        # merged edge (path[k], path[k + 2]); the three cheapest edges per u cover the exclusions
        order = np.argsort(ins, axis=1, kind="stable")[:, :3]
        cheap = np.take_along_axis(ins, order, axis=1)
        det = _detours(pts, path)                                                 # (R,)
        k = out
        prev, nxt = path[k], path[k + 2]
        merged = (_dist(pts, v, prev[None, :]) + _dist(pts, v, nxt[None, :])
                  - _dist(pts, prev, nxt)[None, :])                                  # (S, K)
        best_other = np.full((len(skipped), len(k)), np.inf)
        for c in range(order.shape[1]):
            e = order[:, c][:, None]
            ok = (e != k[None, :]) & (e != k[None, :] + 1) & np.isinf(best_other)
            best_other = np.where(ok, cheap[:, c][:, None], best_other)
        add_m = np.minimum(best_other, merged)
        d_len = add_m - det[k][None, :]
        d_obj = w.alpha * d_len / 1000.0 - w.beta * (problem.prize_mbps[skipped][:, None]
                                                     - problem.prize_mbps[route[k]][None, :])
        if budget is not None:
            slack = budget - _time_s(problem, pts, route)
            extra = d_len / speed + problem.service_s[skipped][:, None] - problem.service_s[route[k]][None, :]
            d_obj = np.where(extra <= slack + 1e-9, d_obj, np.inf)
        i, j = np.unravel_index(int(np.argmin(d_obj)), d_obj.shape)
        if not d_obj[i, j] < -EPS:
            return route
        kk = int(k[j])
        rest = np.delete(route, kk)
        rpath = _path(rest, n)
        ra, rb = rpath[:-1], rpath[1:]
        u = int(skipped[i])
        cost_u = _dist(pts, np.full(len(ra), u + 1), ra) + _dist(pts, np.full(len(ra), u + 1), rb) \
            - _dist(pts, ra, rb)
        route = np.insert(rest, int(np.argmin(cost_u)), u)
    return route


def reference_collect(problem: Problem, route: np.ndarray, max_rounds: int = 10) -> np.ndarray:
    """prize_collect's rounds (no re-optimiser, no search) on the reference moves."""
    pts = prize.extended_points(problem)
    required = prize._required_mask(problem)
    route = np.asarray(route, dtype=np.int64)
    for _ in range(max_rounds):
        new = _add(problem, pts, _drop(problem, pts, _fit_budget(problem, pts, route, required), required))
        new = _add(problem, pts, _swap(problem, pts, new, required))
        changed = not np.array_equal(new, route)
        route = new
        if not changed:
            break
    return route


# ---- the cases -----------------------------------------------------------------------------------

def _case(seed: int) -> tuple[Problem, np.ndarray]:
    rng = np.random.default_rng(np.random.SeedSequence([515, seed]))
    n = int(rng.integers(1, 45))
    centres = rng.uniform(0, 3000, (n, 2))
    rates = rng.uniform(5, 120, n) * (10.0 ** rng.uniform(-1, 1, n))
    service = rng.uniform(10, 400, n)
    start = rng.uniform(0, 3000, 2) if rng.random() < 0.5 else None
    required = np.sort(rng.choice(n, size=int(rng.integers(0, min(n, 3) + 1)), replace=False))
    kind = rng.integers(3)
    weights = TSPWPParams()
    if kind:        # a budget from a fraction of the time of the tour over every hotspot
        budget = float(rng.uniform(0.05, 1.2)) * (float(service.sum()) + 4 * 3000 * n ** 0.5 / 10)
        weights = TSPWPParams(budget_s=budget)
    alpha = float(rng.choice([0.5, 0.9, 0.99, 0.999]))
    weights = TSPWPParams(alpha=alpha, beta=1.0 - alpha, budget_s=weights.budget_s)
    problem = Problem([1500.0, 1500.0], centres, rates, service, 10.0, weights,
                      required=required if len(required) and rng.random() < 0.4 else None, start=start)
    route = rng.permutation(n)[: int(rng.integers(0, n + 1))]
    if problem.required is not None:
        route = np.concatenate([route, np.setdiff1d(problem.required, route)])
    return problem, route.astype(np.int64)


def test_pairwise_sum_is_numpys_sum() -> None:
    rng = np.random.default_rng(1)
    for n in [*range(0, 300), 511, 1000, 1029, 4097]:
        x = rng.uniform(0, 1000, n) * 10.0 ** rng.uniform(-4, 4, n)
        assert pairwise_sum(x, 0, n) == x.sum()


@pytest.mark.parametrize("block", range(4))
def test_moves_and_rounds_equal_the_vectorised_ones(block: int) -> None:
    checked = {"budget": 0, "changed": 0, "raised": 0}
    for seed in range(block * 150, (block + 1) * 150):
        problem, route = _case(seed)
        pts = prize.extended_points(problem)
        req = prize._required_mask(problem)
        try:
            expect = _fit_budget(problem, pts, route, req)
        except SolverError:
            with pytest.raises(SolverError, match="within the budget"):
                prize._fit_budget(problem, pts, route, req)
            checked["raised"] += 1
            continue
        got = prize._fit_budget(problem, pts, route, req)
        assert np.array_equal(got, expect), seed
        for ours, ref in [(prize._drop, _drop), (prize._swap, _swap)]:
            assert np.array_equal(ours(problem, pts, expect, req), ref(problem, pts, expect, req)), seed
        assert np.array_equal(prize._add(problem, pts, expect), _add(problem, pts, expect)), seed
        rounds = reference_collect(problem, route)
        ours = prize.prize_collect(problem, route)
        assert np.array_equal(ours, prize._no_worse_than_the_extremes(problem, rounds, route, req)), seed
        checked["budget"] += problem.weights.budget_s is not None
        checked["changed"] += not np.array_equal(rounds, route)
    assert checked["budget"] > 50 and checked["changed"] > 50      # the cases exercise the moves
