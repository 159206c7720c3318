"""Exact TSPWP by Held-Karp dynamic programming, prize collecting included (docs/model.md §2).

For every subset S of hotspots, the DP gives the shortest closed tour depot -> S -> depot; the best
route is the subset (and its order) of least eq. 2 objective among those that hold every required
hotspot and fit the completion-time budget. O(2^N N^2) time (a numba kernel): limited to N <= 12. With
``Problem.start`` the paths begin at the start instead of the depot (open path start -> S -> depot).
"""

from __future__ import annotations

import numpy as np

from uavai.errors import SolverError
from uavai.routing.kernels.held_karp import held_karp, unwind
from uavai.routing.problem import Problem

MAX_EXACT = 12


def solve_exact(problem: Problem, seed: int = 0) -> np.ndarray:
    """Optimal route of eq. 2 (ties broken towards the smaller subset index, deterministically)."""
    del seed  # exact: no randomness
    n = problem.n
    if n > MAX_EXACT:
        raise SolverError(f"exact: at most {MAX_EXACT} hotspots, got {n}; use another solver")
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    start = problem.start_dist_m
    cost, parent = held_karp(problem.dist_m, None if start is None else start[1:])
    size = 1 << n
    back = cost + problem.dist_m[1:, 0][None, :]
    last = np.argmin(back, axis=1)
    tour_m = back[np.arange(size), last]
    tour_m[0] = 0.0 if start is None else float(start[0])
    masks = np.arange(size)
    bits = ((masks[:, None] >> np.arange(n)[None, :]) & 1).astype(float)
    prize = bits @ problem.prize_mbps
    service = bits @ problem.service_s
    w = problem.weights
    obj = w.alpha * tour_m / 1000.0 - w.beta * prize
    ok = np.ones(size, dtype=bool)
    if problem.required is not None and len(problem.required):
        req = int(np.bitwise_or.reduce(1 << np.asarray(problem.required, dtype=np.int64)))
        ok &= (masks & req) == req
    if w.budget_s is not None:
        ok &= tour_m / problem.speed_mps + service <= w.budget_s + 1e-9
    if not ok.any():
        raise SolverError("exact: no route visits every required hotspot within the budget")
    obj = np.where(ok, obj, np.inf)
    return unwind(int(np.argmin(obj)), last, parent)
