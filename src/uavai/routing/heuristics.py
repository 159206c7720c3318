"""Heuristic TSPWP solvers: the paper's ``two-opt`` and our iterated local search ``ils``.

Both build a tour over every hotspot (closed from the depot, or the open path start -> ... -> depot
when ``Problem.start`` is set) with :mod:`uavai.routing.local_search`, then run the prize-collecting
step of :mod:`uavai.routing.prize` (drop / re-add hotspots, budget), re-optimising the tour of the
visited hotspots after every change.
"""

from __future__ import annotations

import time

import numpy as np

from uavai.errors import SolverError
from uavai.routing.local_search import improve_path, improve_tour, nearest_neighbour_tour
from uavai.routing.prize import extended_dist_m, prize_collect
from uavai.routing.tspwp import Problem

ACCEPT = 0.3
"""ILS acceptance: a kicked tour longer by at most 0.3 mean edge lengths becomes the current tour
(measured better than 'only when not longer' from N = 200 up; docs/optimizer.md)."""


def default_kicks(n: int) -> int:
    """ILS iteration budget for ``n`` hotspots (tuned with benchmarks/optimizer.py, docs/optimizer.md)."""
    return 100 * n


def reorder(d: np.ndarray, route: np.ndarray, n: int, *, kicks: int, seed: int, neighbours: int,
            or_opt: bool, has_start: bool, accept: float = 0.0) -> np.ndarray:
    """Re-order the hotspots of ``route`` by local search on the extended distances ``d``.

    Closed tour depot -> route -> depot, or with a start the path start -> route -> depot with both
    ends fixed. Node ids in ``d``: 0 depot, 1..n hotspots, n + 1 the start.
    """
    route = np.asarray(route, dtype=np.int64)
    if len(route) < 2:
        return route
    if has_start:
        nodes = np.concatenate([[n + 1], route + 1, [0]])
        sub = np.ascontiguousarray(d[np.ix_(nodes, nodes)])
        out = improve_path(sub, np.arange(len(nodes)), max_kicks=kicks, seed=seed,
                           neighbours=neighbours, or_opt=or_opt, accept=accept)
        return nodes[out[1:-1]] - 1
    nodes = np.concatenate([[0], route + 1])
    sub = np.ascontiguousarray(d[np.ix_(nodes, nodes)])
    out = improve_tour(sub, np.arange(len(nodes)), max_kicks=kicks, seed=seed,
                       neighbours=neighbours, or_opt=or_opt, accept=accept)
    out = np.roll(out, -int(np.flatnonzero(out == 0)[0]))
    return nodes[out[1:]] - 1


def nearest_neighbour_route(problem: Problem) -> np.ndarray:
    """Every hotspot, in nearest-neighbour order from the start (or the depot)."""
    if problem.n == 0:
        return np.zeros(0, dtype=np.int64)
    d = extended_dist_m(problem)
    origin = problem.n + 1
    tour = nearest_neighbour_tour(d[1:, 1:], first=origin - 1)        # hotspots + origin, no depot
    return tour[tour != origin - 1]


def _solve(problem: Problem, *, kicks: int, seed: int, neighbours: int, or_opt: bool,
           time_limit_s: float | None = None, accept: float = 0.0) -> np.ndarray:
    n = problem.n
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    d = extended_dist_m(problem)
    has_start = problem.start is not None
    route = nearest_neighbour_route(problem)
    deadline = None if time_limit_s is None else time.perf_counter() + time_limit_s
    if deadline is None:
        route = reorder(d, route, n, kicks=kicks, seed=seed, neighbours=neighbours, or_opt=or_opt,
                       has_start=has_start, accept=accept)
    else:
        # chunks of kicks until the iteration budget or the time limit: then not repeatable exactly
        chunk = max(1, min(kicks, 2 * n))
        done = 0
        seeds = np.random.SeedSequence(seed)
        while True:
            step = min(chunk, kicks - done)
            sub_seed = int(seeds.spawn(1)[0].generate_state(1, np.uint64)[0])
            route = reorder(d, route, n, kicks=step, seed=sub_seed, neighbours=neighbours,
                           or_opt=or_opt, has_start=has_start, accept=accept)
            done += step
            if done >= kicks or time.perf_counter() >= deadline:
                break

    def reoptimise(r: np.ndarray) -> np.ndarray:
        # past the time limit, the prize-collecting step re-optimises by local search only (no kicks)
        late = deadline is not None and time.perf_counter() >= deadline
        return reorder(d, r, n, kicks=0 if late else kicks // 4, seed=seed, neighbours=neighbours,
                      or_opt=or_opt, has_start=has_start, accept=accept)

    return prize_collect(problem, route, reoptimise)


def solve_two_opt(problem: Problem, seed: int = 0) -> np.ndarray:
    """The paper's optimizer: nearest-neighbour start, 2-opt to a local optimum, prize collecting.

    Plain 2-opt (every pair of edges is a candidate), no perturbation: deterministic, ``seed`` unused.
    """
    del seed
    return _solve(problem, kicks=0, seed=0, neighbours=problem.n + 1, or_opt=False)


def solve_ils(problem: Problem, seed: int = 0, *, kicks: int | None = None, neighbours: int = 10,
              time_limit_s: float | None = None, accept: float = ACCEPT) -> np.ndarray:
    """Iterated local search: 2-opt + Or-opt with K nearest neighbours, ``kicks`` double-bridge
    perturbations (default :func:`default_kicks`), then prize collecting. ``accept``: a kicked tour
    longer by at most this many mean edge lengths still becomes the current tour (default 0.3).

    Stops after ``kicks`` iterations (same seed, same route); ``time_limit_s`` may stop it earlier,
    and then the route depends on the machine's speed.
    """
    kicks = default_kicks(problem.n) if kicks is None else int(kicks)
    if kicks < 0:
        raise SolverError(f"ils: expected kicks >= 0, got {kicks}")
    if neighbours < 1:
        raise SolverError(f"ils: expected neighbours >= 1, got {neighbours}")
    if not accept >= 0:
        raise SolverError(f"ils: expected accept >= 0, got {accept}")
    if time_limit_s is not None and not time_limit_s > 0:
        raise SolverError(f"ils: expected time_limit_s > 0, got {time_limit_s}")
    return _solve(problem, kicks=kicks, seed=seed, neighbours=neighbours, or_opt=True,
                  time_limit_s=time_limit_s, accept=float(accept))
