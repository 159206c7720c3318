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
   :mod:`uavai.routing.prize_search` (drop / add / swap with 2-opt and Or-opt in between, that many
   ruin-and-recreate rounds), then the caller's ``polish``;
6. the result is never worse on eq. 2 than the empty route (when no hotspot is required) or than the
   starting tour over every hotspot (when that fits the budget): one-at-a-time drops cannot give up a
   far-away cluster of low prizes whose members each cost little detour.

Every accepted change lowers the eq. 2 objective, so the step terminates; ``detour_j`` is
c(prev, j) + c(j, next) - c(prev, next) on the route's open path origin -> route -> depot.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from uavai.errors import SolverError
from uavai.routing import prize_moves
from uavai.routing.prize_search import search_route
from uavai.routing.tspwp import Problem, objective, within_budget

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
    """(N + 2, 2) points of the nodes of :func:`extended_dist_m`: depot, hotspots, origin."""
    origin = problem.depot if problem.start is None else problem.start
    return np.vstack([problem.depot[None, :], problem.centres, origin[None, :]])


def _required_mask(problem: Problem) -> np.ndarray:
    mask = np.zeros(problem.n, dtype=bool)
    if problem.required is not None and len(problem.required):
        mask[np.asarray(problem.required, dtype=np.int64)] = True
    return mask


def _ints(route: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(route, dtype=np.int64)


def _arrays(problem: Problem) -> tuple[np.ndarray, np.ndarray, float, bool]:
    """(prize, service times, budget (0 without), whether there is one) for the compiled moves."""
    budget = problem.weights.budget_s
    return (np.ascontiguousarray(problem.prize_mbps, dtype=np.float64),
            np.ascontiguousarray(problem.service_s, dtype=np.float64),
            0.0 if budget is None else float(budget), budget is not None)


def _fit_budget(problem: Problem, pts: np.ndarray, route: np.ndarray, required: np.ndarray) -> np.ndarray:
    """Step 1 (compiled: :func:`uavai.routing.prize_moves.fit_budget`)."""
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
    """Step 2 (compiled: :func:`uavai.routing.prize_moves.drop`)."""
    w = problem.weights
    return prize_moves.drop(pts, _ints(route), required, _arrays(problem)[0], float(w.alpha), float(w.beta),
                            problem.n)


def _add(problem: Problem, pts: np.ndarray, route: np.ndarray) -> np.ndarray:
    """Step 3, add (compiled: :func:`uavai.routing.prize_moves.add`)."""
    w = problem.weights
    prize, service, budget, has_budget = _arrays(problem)
    return prize_moves.add(pts, _ints(route), prize, service, budget, has_budget,
                           float(w.alpha), float(w.beta), float(problem.speed_mps))


def _swap(problem: Problem, pts: np.ndarray, route: np.ndarray, required: np.ndarray) -> np.ndarray:
    """Step 3, swap (compiled: :func:`uavai.routing.prize_moves.swap`): the R part and the detours
    exact for the current order."""
    w = problem.weights
    prize, service, budget, has_budget = _arrays(problem)
    return prize_moves.swap(pts, _ints(route), required, prize, service, budget, has_budget, float(w.alpha),
                            float(w.beta), float(problem.speed_mps))


def prize_rounds(n: int) -> int:
    """Ruin-and-recreate rounds of :func:`uavai.routing.prize_search.search_route` for ``n`` hotspots
    under a budget: ROUNDS_BASE + ROUNDS_PER_HOTSPOT n up to ROUNDS_FULL_N hotspots (tuned with
    benchmarks/prize.py; docs/optimizer.md; more rounds found no better route on three instances of 100
    hotspots, 100 N neither), then falling as 1 / n^2 (a round's local search costs about n^2)."""
    if n <= ROUNDS_FULL_N:
        return ROUNDS_BASE + ROUNDS_PER_HOTSPOT * n
    top = ROUNDS_BASE + ROUNDS_PER_HOTSPOT * ROUNDS_FULL_N
    return max(1, top * ROUNDS_FULL_N ** 2 // (n * n))


ROUNDS_BASE = 200
ROUNDS_PER_HOTSPOT = 6
ROUNDS_FULL_N = 100
SEARCH_MAX_N = 500
"""The compiled search's local search costs about N^2 per move (full 2-opt and Or-opt scans, on the
(N + 2)^2 distances): above this many hotspots it is skipped and the greedy steps alone decide."""


def _search(problem: Problem, route: np.ndarray, required: np.ndarray,
            polish: Callable[[np.ndarray], np.ndarray] | None,
            reorder: Callable[[np.ndarray], np.ndarray] | None, rounds: int, seed: int,
            deadline: float | None) -> np.ndarray:
    """The compiled iterated search under the budget (:mod:`uavai.routing.prize_search`), then the
    caller's ``polish`` (re-order, then add) when it lowers eq. 2 and fits; then ``reorder`` (the
    caller's ILS) on the best route: when its order is shorter, a quarter of the rounds again from it
    (2-opt and Or-opt alone can stop in a longer order, and the budget saved may fit a hotspot more).
    The best route of all."""
    w = problem.weights
    best = search_route(extended_dist_m(problem), problem.prize_mbps, problem.service_s, required,
                        w.budget_s, w.alpha, w.beta, problem.speed_mps, route, iterations=rounds,
                        seed=seed, deadline=deadline)
    if not (within_budget(problem, best) and objective(problem, best) < objective(problem, route) + _EPS):
        best = route                                            # not expected: the search only improves
    if polish is not None and len(best) > 2:
        cand = _add(problem, extended_points(problem), polish(best))
        if within_budget(problem, cand) and objective(problem, cand) < objective(problem, best) - _EPS:
            best = cand
    if reorder is not None and len(best) > 2:               # a better order frees budget: search again
        cand = reorder(best)
        if problem.length_m(cand) < problem.length_m(best) - 1e-6:
            cand = search_route(extended_dist_m(problem), problem.prize_mbps, problem.service_s, required,
                                w.budget_s, w.alpha, w.beta, problem.speed_mps, cand,
                                iterations=max(rounds // 4, 1), seed=seed + 1, deadline=deadline)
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
    if perturbations > 0 and problem.weights.budget_s is not None and problem.n <= SEARCH_MAX_N:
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
        if objective(problem, empty) < best_obj - _EPS:
            best, best_obj = empty, objective(problem, empty)
    if len(start_route) == problem.n and within_budget(problem, start_route):
        if objective(problem, start_route) < best_obj - _EPS:
            best = start_route
    return best
