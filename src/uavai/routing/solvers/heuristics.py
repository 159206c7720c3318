"""Heuristic TSPWP solvers: the paper's ``two-opt`` and our iterated local search ``ils``.

Both build a tour over every hotspot (closed from the depot, or the open path start -> ... -> depot
when ``Problem.start`` is set) with :mod:`uavai.routing.kernels.local_search`, then run the prize-collecting
step of :mod:`uavai.routing.prize.step` (drop / re-add hotspots, budget), re-optimising the tour of the
visited hotspots after every change. ``two-opt`` works on the (N + 2)^2 distance matrix (plain 2-opt
looks at every pair of edges); ``ils`` works from the coordinates (k-d tree candidate lists,
distances computed in the kernel) and never builds a matrix.
"""

from __future__ import annotations

import time

import numpy as np

from uavai.errors import RouteError, SolverError
from uavai.routing.kernels.local_search import CANDIDATES, nearest_neighbour_tour
from uavai.routing.prize.step import extended_dist_m, extended_points, prize_collect, prize_rounds
from uavai.routing.problem import Problem, not_in, take_nodes, validate_route
from uavai.routing.tsp.tour import (
    default_kicks,
    default_lk,
    default_stall,
    first_tour,
    reorder,
    reorder_points,
)

ACCEPT = 0.3
"""ILS acceptance: a kicked tour longer by at most 0.3 mean edge lengths becomes the current tour
(measured better than 'only when not longer' from N = 200 up; docs/optimizer.md)."""


def nearest_neighbour_route(problem: Problem) -> np.ndarray:
    """Every hotspot, in nearest-neighbour order from the start (or the depot)."""
    if problem.n == 0:
        return np.zeros(0, dtype=np.int64)
    d = extended_dist_m(problem)
    origin = problem.n + 1
    tour = nearest_neighbour_tour(d[1:, 1:], first=origin - 1)        # hotspots + origin, no depot
    return tour[tour != origin - 1]


def _solve_points(problem: Problem, *, kicks: int, stall: int, seed: int, neighbours: int,
                  time_limit_s: float | None, accept: float, candidates: str | None,
                  initial: np.ndarray | None = None, rounds: int | None = None,
                  lk: bool | None = None, tour_search: tuple[int, int, bool] | None = None) -> np.ndarray:
    """``ils``: greedy-edge tour, ILS with the stall rule, prize collecting (all from coordinates).
    With ``initial`` (a route): that route re-ordered by the ILS instead of a tour over every hotspot.
    ``tour_search``: (kicks, stall, lk) of the first tour over every hotspot (default: those of the
    re-orders, ``kicks``, ``stall``, ``lk``)."""
    n = problem.n
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    deadline = None if time_limit_s is None else time.perf_counter() + time_limit_s
    pts = extended_points(problem)
    has_start = problem.start is not None
    m = n + 2 if has_start else n + 1
    if initial is not None:
        route = reorder_points(pts, initial, n, kicks=kicks, stall=stall, seed=seed, has_start=has_start,
                               accept=accept, deadline=deadline, candidates=candidates, lk=lk)
    else:
        t_kicks, t_stall, t_lk = (kicks, stall, lk) if tour_search is None else tour_search
        tour = first_tour(take_nodes(pts, np.arange(m)), kicks=t_kicks, stall=t_stall, seed=seed,
                          accept=accept, lk=t_lk, fixed_edge=(n + 1, 0) if has_start else None,
                          neighbours=neighbours, time_limit_s=time_limit_s, candidates=candidates)
        tour = np.roll(tour, -int(np.flatnonzero(tour == 0)[0]))
        if has_start:
            if tour[1] != n + 1:
                tour[1:] = tour[1:][::-1]
            route = tour[2:] - 1                        # start -> ... -> depot
        else:
            route = tour[1:] - 1

    def reoptimise(r: np.ndarray) -> np.ndarray:
        return reorder_points(pts, r, n, kicks=kicks // 4, stall=stall, seed=seed, has_start=has_start,
                              accept=accept, deadline=deadline, candidates=candidates, lk=lk)

    def polish(r: np.ndarray) -> np.ndarray:
        return reorder_points(pts, r, n, kicks=0, stall=0, seed=seed, has_start=has_start,
                              accept=accept, deadline=deadline, candidates=candidates, lk=lk)

    if rounds is None:      # the prize search's rounds under a budget: prize_rounds(n), fewer if fewer kicks
        full = default_kicks(n, lk)
        rounds = prize_rounds(n) * min(kicks, full) // max(full, 1)
    return prize_collect(problem, route, reoptimise, polish=polish, perturbations=rounds,
                         deadline=deadline, seed=seed)


def _solve(problem: Problem, *, kicks: int, seed: int, neighbours: int, or_opt: bool,
           accept: float = 0.0) -> np.ndarray:
    n = problem.n
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    d = extended_dist_m(problem)
    has_start = problem.start is not None
    route = nearest_neighbour_route(problem)
    route = reorder(d, route, n, kicks=kicks, seed=seed, neighbours=neighbours, or_opt=or_opt,
                    has_start=has_start, accept=accept)

    def reoptimise(r: np.ndarray) -> np.ndarray:
        return reorder(d, r, n, kicks=kicks // 4, seed=seed, neighbours=neighbours, or_opt=or_opt,
                       has_start=has_start, accept=accept)

    return prize_collect(problem, route, reoptimise)


def solve_two_opt(problem: Problem, seed: int = 0) -> np.ndarray:
    """The paper's optimizer: nearest-neighbour start, 2-opt to a local optimum, prize collecting.

    Plain 2-opt (every pair of edges is a candidate), no perturbation: deterministic, ``seed`` unused.
    """
    del seed
    return _solve(problem, kicks=0, seed=0, neighbours=problem.n + 1, or_opt=False)


def solve_ils(problem: Problem, seed: int = 0, *, kicks: int | None = None, neighbours: int = 10,
              time_limit_s: float | None = None, accept: float = ACCEPT,
              stall: int | None = None, candidates: str | None = None,
              initial: np.ndarray | None = None, rounds: int | None = None,
              lk: bool | None = None) -> np.ndarray:
    """Iterated local search from the coordinates: greedy-edge start, 2-opt + Or-opt with the
    K = ``neighbours`` nearest points (k-d tree) and segment-swap kicks (from :data:`LK_FROM` nodes:
    the LK step with a sequential 3-opt basis move and double-bridge kicks), then prize collecting.

    Stops after ``stall`` kicks in a row without a shorter tour (default :func:`default_stall`) or
    after ``kicks`` kicks (default :func:`default_kicks`): same seed, same route. ``time_limit_s``
    may stop it earlier (checked between chunks of kicks), and then the route depends on the
    machine's speed. ``accept``: a kicked tour longer by at most this many mean edge lengths still
    becomes the current tour (default 0.3). ``candidates``: the search's candidate lists, ``"nearest"``
    (the K nearest points) or ``"alpha"`` (the 5 alpha-nearest, :mod:`uavai.routing.kernels.candidates`);
    default :func:`default_candidates` of the tour's size. ``lk``: the LK step with a sequential
    3-opt basis move and double-bridge kicks instead of Or-3opt and segment swaps (default
    :func:`default_lk` of the tour's size: from :data:`LK_FROM` nodes).

    Warm start: ``initial``, a route (distinct hotspot indices, any subset, in order; e.g. the rest of
    a mission's route when replanning) is re-ordered by the same ILS and the prize-collecting step
    starts from it, instead of from a tour over every hotspot; hotspots it leaves out can still be
    added, and the required ones it leaves out are appended to it before the ILS. ``rounds``: the
    prize search's ruin-and-recreate rounds under a budget (default
    :func:`uavai.routing.prize.step.prize_rounds`, scaled down with ``kicks`` below its default).
    """
    if lk is not None and not isinstance(lk, (bool, np.bool_)):
        raise SolverError(f"ils: expected lk true, false or None, got {lk!r}")
    m = problem.n + 2 if problem.start is not None else problem.n + 1
    t_lk = default_lk(m, tour=True) if lk is None else bool(lk)       # the first tour's search
    lk = default_lk(m) if lk is None else bool(lk)                    # the re-orders' and a warm start's
    t_kicks = default_kicks(problem.n, t_lk) if kicks is None else int(kicks)
    t_stall = default_stall(problem.n, t_lk) if stall is None else int(stall)
    kicks = default_kicks(problem.n, lk) if kicks is None else int(kicks)
    stall = default_stall(problem.n, lk) if stall is None else int(stall)
    if kicks < 0:
        raise SolverError(f"ils: expected kicks >= 0, got {kicks}")
    if stall < 0:
        raise SolverError(f"ils: expected stall >= 0, got {stall}")
    if neighbours < 1:
        raise SolverError(f"ils: expected neighbours >= 1, got {neighbours}")
    if not accept >= 0:
        raise SolverError(f"ils: expected accept >= 0, got {accept}")
    if time_limit_s is not None and not time_limit_s > 0:
        raise SolverError(f"ils: expected time_limit_s > 0, got {time_limit_s}")
    if candidates is not None and candidates not in CANDIDATES:
        raise SolverError(f"ils: expected candidates in {', '.join(CANDIDATES)}, got {candidates!r}")
    if rounds is not None and (isinstance(rounds, bool) or not isinstance(rounds, int | np.integer)
                               or rounds < 0):
        raise SolverError(f"ils: expected rounds >= 0 (an integer), got {rounds!r}")
    if initial is not None:
        try:
            initial = validate_route(initial, problem.n)
        except RouteError as exc:
            raise SolverError(f"ils: initial {exc}") from None
        if problem.required is not None:        # required hotspots left out: appended, then re-ordered
            missing = not_in(problem.n, initial, problem.required)
            initial = np.concatenate([initial, missing.astype(np.int64)])
    return _solve_points(problem, kicks=kicks, stall=stall, seed=seed, neighbours=neighbours,
                         time_limit_s=time_limit_s, accept=float(accept), candidates=candidates,
                         initial=initial, rounds=None if rounds is None else int(rounds), lk=lk,
                         tour_search=(t_kicks, t_stall, t_lk))
