"""Held-Karp dynamic programming over subsets (Held and Karp 1962; compiled, numba): the shortest path
from an origin through every subset of nodes to each of its members, and the route of a subset from
the DP's parents. Used by the exact TSPWP solver (:mod:`uavai.routing.solvers.exact`) and the exact
fleet solver (:mod:`uavai.routing.fleet.exact`).
"""

from __future__ import annotations

import numpy as np

from uavai.jit import njit


@njit(cache=True)
def _held_karp(d0: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The DP of :func:`held_karp` (compiled). For each mask (ascending) and each member j, the best
    predecessor k is the first member in ascending order of least ``cost[mask - j, k] + d[k, j]``,
    as ``np.argmin`` picks it (a NaN, if any, wins as there)."""
    n = d.shape[0]
    size = 1 << n
    cost = np.full((size, n), np.inf)
    parent = np.full((size, n), -1, dtype=np.int64)
    for j in range(n):
        cost[1 << j, j] = d0[j]
    for mask in range(1, size):
        if mask & (mask - 1) == 0:                   # one member: the path starts there
            continue
        for j in range(n):
            if not (mask >> j) & 1:
                continue
            prev = mask ^ (1 << j)
            best = np.inf
            best_k = -1
            for k in range(n):
                if not (mask >> k) & 1:
                    continue
                c = cost[prev, k] + d[k, j]          # k == j: inf, never below a finite path
                if best_k < 0 or (not np.isnan(best) and (np.isnan(c) or c < best)):
                    best = c
                    best_k = k
            cost[mask, j] = best
            parent[mask, j] = best_k
    return cost, parent


def held_karp(dist_m: np.ndarray, first_m: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Shortest paths depot -> subset -> last hotspot (compiled, numba).

    ``dist_m`` is the (N + 1)^2 node matrix with the depot at node 0. Returns ``cost`` (2^N, N):
    length of the best path from the depot through subset ``mask`` ending at hotspot ``j``
    (inf when j is not in the mask), and ``parent`` (2^N, N): the hotspot before ``j`` (-1 first;
    ties: the lowest hotspot index). ``first_m`` (N,), when given, replaces the depot's distances to
    the hotspots: the paths then begin at another origin (the start of an open path).
    """
    dist_m = np.asarray(dist_m, dtype=np.float64)
    d0 = dist_m[0, 1:] if first_m is None else np.asarray(first_m, dtype=np.float64)
    return _held_karp(np.ascontiguousarray(d0), np.ascontiguousarray(dist_m[1:, 1:]))


def unwind(mask: int, last: np.ndarray, parent: np.ndarray) -> np.ndarray:
    """The route of the Held-Karp subset ``mask`` ending at ``last[mask]``, from the parents."""
    route = []
    j = int(last[mask]) if mask else -1
    while mask:
        route.append(j)
        pj = int(parent[mask, j])
        mask ^= 1 << j
        j = pj
    return np.array(route[::-1], dtype=np.int64)
