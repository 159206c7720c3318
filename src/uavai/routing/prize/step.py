"""The prize-collecting step shared by the heuristic solvers (paper eq. 2; docs/model.md §2).

A TSP tour over every hotspot is the starting point; then, in turn:

1. budget: while the completion time exceeds ``budget_s``, drop the non-required hotspot with the
   lowest prize per second saved (R_j / (detour_j / v + tau_j)), the "worst prize/detour ratio";
2. drop: while some non-required hotspot has alpha * detour_km > beta * R_j, drop the one where the
   difference (the gain in eq. 2) is largest;
3. add: while some skipped hotspot has beta * R_j > alpha * (cheapest insertion detour, km) and fits
   the budget, insert the most profitable one at its cheapest edge; then swap: while exchanging a
   visited non-required hotspot for a skipped one (at its cheapest edge) lowers eq. 2 within the
   budget, take the best exchange, and add again;
4. when anything changed, the route is re-optimised by the caller's ``reoptimise`` and the step
   repeats (at most ``max_rounds`` times);
5. with ``perturbations`` > 0 under a budget: the compiled iterated search of
   :mod:`uavai.routing.prize.search` (drop / add / swap with 2-opt and Or-opt in between, that many
   ruin-and-recreate rounds; from :data:`LARGE_FROM` hotspots :mod:`uavai.routing.prize.large`, the
   same search on neighbour lists), then the caller's ``polish``;
6. the result is never worse on eq. 2 than the empty route (when no hotspot is required) or than the
   starting tour over every hotspot (when that fits the budget): one-at-a-time drops cannot give up a
   far-away cluster of low prizes whose members each cost little detour.

The moves run compiled (:mod:`uavai.routing.prize.moves`) or, when the kernels are interpreted
(:mod:`uavai.jit`, a small one-off command), vectorised with NumPy: the same routes either way.
Every accepted change lowers the eq. 2 objective, so the step terminates; ``detour_j`` is
c(prev, j) + c(j, next) - c(prev, next) on the route's open path origin -> route -> depot.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from uavai.errors import SolverError
from uavai.routing.prize import moves as prize_moves
from uavai.routing.prize.large import search_route_large
from uavai.routing.prize.search import search_route
from uavai.routing.problem import Problem, is_table, not_in, objective, within_budget

_EPS = 1e-12


def extended_dist_m(problem: Problem) -> np.ndarray:
    """(N + 2)^2 distances: node 0 the depot, 1..N the hotspots, N + 1 the origin (start or depot)."""
    n = problem.n
    d = np.empty((n + 2, n + 2))
    d[: n + 1, : n + 1] = problem.dist_m
    origin = problem.dist_m[0] if problem.start_dist_m is None else problem.start_dist_m
    d[n + 1, : n + 1] = origin
    d[: n + 1, n + 1] = origin
    d[n + 1, n + 1] = 0.0
    return d


def extended_points(problem: Problem) -> np.ndarray:
    """(N + 2, 2) points of the nodes of :func:`extended_dist_m`: depot, hotspots, origin; around no-fly
    zones (``problem.airspace``) instead the node *table*, :func:`extended_table`: the kernels that
    compute distances from the points (the prize moves, the large prize search, the ILS) read them
    from it (:func:`is_table`)."""
    if problem.airspace is not None:
        return extended_table(problem)
    origin = problem.depot if problem.start is None else problem.start
    return np.vstack([problem.depot[None, :], problem.centres, origin[None, :]])


def extended_table(problem: Problem) -> np.ndarray:
    """(N + 2, N + 3): :func:`extended_dist_m` and one spare zero column, so that a table never has the
    two columns of points (also at N = 0): the kernels tell the two apart by that shape alone."""
    n = problem.n
    t = np.zeros((n + 2, n + 3))
    t[:, : n + 2] = extended_dist_m(problem)
    return t


def _required_mask(problem: Problem) -> np.ndarray:
    mask = np.zeros(problem.n, dtype=bool)
    if problem.required is not None and len(problem.required):
        mask[np.asarray(problem.required, dtype=np.int64)] = True
    return mask


# ---- the moves: vectorised (NumPy; run when the kernels are interpreted, uavai.jit) ---------------

def _dist(pts: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Euclidean distances between the nodes i and j (broadcast), as in :attr:`Problem.dist_m`; read
    from a table (:func:`is_table`) around no-fly zones."""
    if is_table(pts):
        return pts[i, j]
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


def _fit_budget_vectorised(problem: Problem, pts: np.ndarray, route: np.ndarray,
                           required: np.ndarray) -> np.ndarray:
    budget = problem.weights.budget_s
    if budget is None:
        return route
    while _time_s(problem, pts, route) > budget + 1e-9:
        free = ~required[route]
        if not free.any():
            raise SolverError("no route visits every required hotspot within the budget "
                              f"({budget:g} s)")
        saved_s = _detours(pts, _path(route, problem.n)) / problem.speed_mps + problem.service_s[route]
        ratio = np.where(free, problem.prize_mbps[route] / np.maximum(saved_s, _EPS), np.inf)
        route = np.delete(route, int(np.argmin(ratio)))
    return route


def _drop_vectorised(problem: Problem, pts: np.ndarray, route: np.ndarray,
                     required: np.ndarray) -> np.ndarray:
    w = problem.weights
    while len(route):
        gain = (w.alpha * _detours(pts, _path(route, problem.n)) / 1000.0
                - w.beta * problem.prize_mbps[route])
        gain[required[route]] = -np.inf
        k = int(np.argmax(gain))
        if gain[k] <= _EPS:
            break
        route = np.delete(route, k)
    return route


_BLOCK = 1 << 22
"""Entries of one block of the (skipped x edges) insertion table in :func:`_add` (bounds its memory)."""


def _add_vectorised(problem: Problem, pts: np.ndarray, route: np.ndarray) -> np.ndarray:
    w = problem.weights
    budget = problem.weights.budget_s
    n = problem.n
    while True:
        skipped = not_in(n, route)
        if skipped.size == 0:
            return route
        path = _path(route, n)
        a, b = path[:-1], path[1:]
        ab = _dist(pts, a, b)
        slack = None if budget is None else budget - _time_s(problem, pts, route)
        edge = np.empty(len(skipped), dtype=np.int64)
        best = np.empty(len(skipped))
        rows = max(1, _BLOCK // len(a))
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
            np.divide(profit, np.maximum(used, _EPS), out=ratio, where=profit > _EPS)
            k = int(np.argmax(ratio))
        if not profit[k] > _EPS:
            return route
        route = np.insert(route, int(edge[k]), skipped[k])


def _swap_vectorised(problem: Problem, pts: np.ndarray, route: np.ndarray,
                     required: np.ndarray) -> np.ndarray:
    """Best improving exchanges: a visited non-required hotspot v out, a skipped one u in at its
    cheapest edge of the route without v, while one lowers eq. 2 and fits the budget (the R part and
    the detours exact for the current order)."""
    w = problem.weights
    budget = w.budget_s
    n = problem.n
    speed = problem.speed_mps
    while len(route):
        skipped = not_in(n, route)
        out = np.flatnonzero(~required[route])
        if skipped.size == 0 or out.size == 0 or len(skipped) * len(route) > _BLOCK:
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
        if not d_obj[i, j] < -_EPS:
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


# ---- the moves: compiled (uavai.routing.prize.moves, the same routes) ---------------------------

def _ints(route: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(route, dtype=np.int64)


def _arrays(problem: Problem) -> tuple[np.ndarray, np.ndarray, float, bool]:
    """(prize, service times, budget (0 without), whether there is one) for the compiled moves."""
    budget = problem.weights.budget_s
    return (np.ascontiguousarray(problem.prize_mbps, dtype=np.float64),
            np.ascontiguousarray(problem.service_s, dtype=np.float64),
            0.0 if budget is None else float(budget), budget is not None)


def _fit_budget(problem: Problem, pts: np.ndarray, route: np.ndarray, required: np.ndarray) -> np.ndarray:
    if not prize_moves.COMPILED:
        return _fit_budget_vectorised(problem, pts, route, required)
    """Step 1 (compiled: :func:`uavai.routing.prize.moves.fit_budget`)."""
    prize, service, budget, has_budget = _arrays(problem)
    if not has_budget:
        return route
    out, ok = prize_moves.fit_budget(pts, _ints(route), required, prize, service, budget,
                                     float(problem.speed_mps))
    if not ok:
        raise SolverError("no route visits every required hotspot within the budget "
                          f"({problem.weights.budget_s:g} s)")
    return out


def _drop(problem: Problem, pts: np.ndarray, route: np.ndarray, required: np.ndarray) -> np.ndarray:
    if not prize_moves.COMPILED:
        return _drop_vectorised(problem, pts, route, required)
    """Step 2 (compiled: :func:`uavai.routing.prize.moves.drop`)."""
    w = problem.weights
    return prize_moves.drop(pts, _ints(route), required, _arrays(problem)[0], float(w.alpha), float(w.beta),
                            problem.n)


def _add(problem: Problem, pts: np.ndarray, route: np.ndarray) -> np.ndarray:
    if not prize_moves.COMPILED:
        return _add_vectorised(problem, pts, route)
    """Step 3, add (compiled: :func:`uavai.routing.prize.moves.add`)."""
    w = problem.weights
    prize, service, budget, has_budget = _arrays(problem)
    return prize_moves.add(pts, _ints(route), prize, service, budget, has_budget,
                           float(w.alpha), float(w.beta), float(problem.speed_mps))


def _swap(problem: Problem, pts: np.ndarray, route: np.ndarray, required: np.ndarray) -> np.ndarray:
    if not prize_moves.COMPILED:
        return _swap_vectorised(problem, pts, route, required)
    """Step 3, swap (compiled: :func:`uavai.routing.prize.moves.swap`): the R part and the detours
    exact for the current order."""
    w = problem.weights
    prize, service, budget, has_budget = _arrays(problem)
    return prize_moves.swap(pts, _ints(route), required, prize, service, budget, has_budget, float(w.alpha),
                            float(w.beta), float(problem.speed_mps))


def prize_rounds(n: int) -> int:
    """Ruin-and-recreate rounds of the prize search for ``n`` hotspots under a budget. Below
    :data:`LARGE_FROM` (:func:`uavai.routing.prize.search.search_route`): ROUNDS_BASE +
    ROUNDS_PER_HOTSPOT n up to ROUNDS_FULL_N hotspots (tuned with benchmarks/prize.py; docs/optimizer.md;
    more rounds found no better route on three instances of 100 hotspots, 100 N neither), then falling
    as 1 / n^2 (a round's local search costs about n^2). From :data:`LARGE_FROM`
    (:func:`uavai.routing.prize.large.search_route_large`, a round costs about n K):
    LARGE_ROUNDS_PER_HOTSPOT n up to LARGE_ROUNDS_FULL_N hotspots, then falling as 1 / n (about
    the same CPU seconds at any n; at 1000 hotspots more rounds found no better route)."""
    if n >= LARGE_FROM:
        if n <= LARGE_ROUNDS_FULL_N:
            return LARGE_ROUNDS_PER_HOTSPOT * n
        return max(1, LARGE_ROUNDS_PER_HOTSPOT * LARGE_ROUNDS_FULL_N ** 2 // n)
    if n <= ROUNDS_FULL_N:
        return ROUNDS_BASE + ROUNDS_PER_HOTSPOT * n
    top = ROUNDS_BASE + ROUNDS_PER_HOTSPOT * ROUNDS_FULL_N
    return max(1, top * ROUNDS_FULL_N ** 2 // (n * n))


ROUNDS_BASE = 200
ROUNDS_PER_HOTSPOT = 6
ROUNDS_FULL_N = 100
LARGE_FROM = 200
"""From this many hotspots the prize search is :mod:`uavai.routing.prize.large` (neighbour lists, no
(N + 2)^2 matrix); below it :mod:`uavai.routing.prize.search` (full scans on the matrix, about N^2 per
move), whose routes are unchanged."""
LARGE_ROUNDS_PER_HOTSPOT = 10
LARGE_ROUNDS_FULL_N = 500


def _search(problem: Problem, route: np.ndarray, required: np.ndarray,
            polish: Callable[[np.ndarray], np.ndarray] | None,
            reorder: Callable[[np.ndarray], np.ndarray] | None, rounds: int, seed: int,
            deadline: float | None) -> np.ndarray:
    """The compiled iterated search under the budget (:mod:`uavai.routing.prize.search`; from
    :data:`LARGE_FROM` hotspots :mod:`uavai.routing.prize.large`), then the
    caller's ``polish`` (re-order, then add) when it lowers eq. 2 and fits; then ``reorder`` (the
    caller's ILS) on the best route: when its order is shorter, a quarter of the rounds again from it
    (2-opt and Or-opt alone can stop in a longer order, and the budget saved may fit a hotspot more).
    The best route of all."""
    w = problem.weights
    if problem.n >= LARGE_FROM:
        pts = extended_points(problem)

        def search(r: np.ndarray, iterations: int, s: int) -> np.ndarray:
            return search_route_large(pts, problem.prize_mbps, problem.service_s, required, w.budget_s,
                                      w.alpha, w.beta, problem.speed_mps, r, iterations=iterations, seed=s,
                                      deadline=deadline)
    else:
        dist = extended_dist_m(problem)

        def search(r: np.ndarray, iterations: int, s: int) -> np.ndarray:
            return search_route(dist, problem.prize_mbps, problem.service_s, required, w.budget_s, w.alpha,
                                w.beta, problem.speed_mps, r, iterations=iterations, seed=s,
                                deadline=deadline)

    best = search(route, rounds, seed)
    if not (within_budget(problem, best) and objective(problem, best) < objective(problem, route) + _EPS):
        best = route                                            # not expected: the search only improves
    if polish is not None and len(best) > 2:
        cand = _add(problem, extended_points(problem), polish(best))
        if within_budget(problem, cand) and objective(problem, cand) < objective(problem, best) - _EPS:
            best = cand
    if reorder is not None and len(best) > 2:               # a better order frees budget: search again
        cand = reorder(best)
        if problem.length_m(cand) < problem.length_m(best) - 1e-6:
            cand = search(cand, max(rounds // 4, 1), seed + 1)
            if within_budget(problem, cand) and objective(problem, cand) < objective(problem, best) - _EPS:
                best = cand
    return best


def prize_collect(problem: Problem, route: np.ndarray,
                  reoptimise: Callable[[np.ndarray], np.ndarray] | None = None,
                  max_rounds: int = 10, polish: Callable[[np.ndarray], np.ndarray] | None = None,
                  perturbations: int = 0, deadline: float | None = None, seed: int = 0) -> np.ndarray:
    """Budget, drop and add steps on a route (hotspot indices), re-optimising after each change.

    ``reoptimise(route) -> route`` reorders a route over the same hotspots (never longer).
    ``perturbations`` > 0 (under a budget): that many ruin-and-recreate rounds of the compiled
    search (:func:`prize_rounds` is the ``ils`` default), from ``seed``, stopped early by
    ``deadline`` (a ``time.perf_counter`` value).
    Raises SolverError when the required hotspots alone do not fit the budget.
    """
    pts = extended_points(problem)
    required = _required_mask(problem)
    route = np.asarray(route, dtype=np.int64)
    start_route = route
    for _ in range(max_rounds):
        new = _add(problem, pts, _drop(problem, pts, _fit_budget(problem, pts, route, required), required))
        new = _add(problem, pts, _swap(problem, pts, new, required))
        changed = not np.array_equal(new, route)
        route = new
        if not changed:
            break
        if reoptimise is not None and len(route) > 2:
            route = reoptimise(route)
    if perturbations > 0 and problem.weights.budget_s is not None:
        route = _search(problem, route, required, polish or reoptimise, reoptimise, perturbations, seed,
                        deadline)
    return _no_worse_than_the_extremes(problem, route, start_route, required)


def _no_worse_than_the_extremes(problem: Problem, route: np.ndarray, start_route: np.ndarray,
                                required: np.ndarray) -> np.ndarray:
    """The route, unless the empty route (no required hotspot) or the starting tour over every hotspot
    (when it fits the budget) scores better on eq. 2: one-at-a-time drops cannot give up a far-away
    cluster of low prizes whose members each cost little detour."""
    best, best_obj = route, objective(problem, route)
    if not required.any():
        empty = np.zeros(0, dtype=np.int64)
        empty_obj = objective(problem, empty)
        if empty_obj < best_obj - _EPS:
            best, best_obj = empty, empty_obj
    if (len(start_route) == problem.n and not np.array_equal(start_route, best)
            and within_budget(problem, start_route)):       # (the route itself cannot beat itself)
        if objective(problem, start_route) < best_obj - _EPS:
            best = start_route
    return best
