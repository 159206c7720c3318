"""Exact fleet TSPWP for small cases: least makespan over every partition of the hotspots (docs/fleet.md).

For each UAV k, Held-Karp (:func:`uavai.routing.kernels.held_karp.held_karp`) gives the shortest closed tour
depot_k -> S -> depot_k of every subset S, hence its completion time T_k(S) = tour / v + hover(S).
A DP over subsets then splits the hotspots among the UAVs:
F_k(M) = min over S subset of M of max(F_{k-1}(M \\ S), T_k(S)), ties broken by the total distance.
O(K 3^N) after the K Held-Karp tables: N <= 10, K <= 3 (a few tens of milliseconds).
"""

from __future__ import annotations

import numpy as np

from uavai.errors import SolverError
from uavai.jit import njit
from uavai.routing.fleet.problem import FleetProblem
from uavai.routing.kernels.held_karp import held_karp, unwind

MAX_EXACT_N = 10
MAX_EXACT_K = 3
_REL = 1e-12


def _subset_tours(fp: FleetProblem, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """For UAV k: tour length (2^N,), completion time (2^N,), last hotspot and Held-Karp parents."""
    p = fp.uav_problem(k)
    n = p.n
    cost, parent = held_karp(p.dist_m)
    back = cost + p.dist_m[1:, 0][None, :]
    last = np.argmin(back, axis=1)
    size = 1 << n
    tour = back[np.arange(size), last]
    tour[0] = 0.0
    masks = np.arange(size)
    bits = ((masks[:, None] >> np.arange(n)[None, :]) & 1).astype(float)
    times = tour / p.speed_mps + bits @ p.service_s
    return tour, times, last, parent


@njit(cache=True)
def _partition(times: np.ndarray, tours: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """DP over subsets: choice[k, M] = the subset of M that UAV k serves in the best split of M over
    UAVs 0..k (least makespan, then least total distance). Returns (choice, [makespan, distance])."""
    kk, size = times.shape
    f_ms = times[0].copy()
    f_d = tours[0].copy()
    choice = np.zeros((kk, size), dtype=np.int64)
    for m in range(size):
        choice[0, m] = m
    for k in range(1, kk):
        g_ms = np.empty(size)
        g_d = np.empty(size)
        for m in range(size):
            best_ms = f_ms[m]                       # UAV k serves nothing
            best_d = f_d[m]
            best_s = 0
            s = m
            while s > 0:
                ms = max(f_ms[m ^ s], times[k, s])
                d = f_d[m ^ s] + tours[k, s]
                tol = _REL * max(1.0, best_ms)
                if ms < best_ms - tol or (ms <= best_ms + tol and d < best_d - tol):
                    best_ms, best_d, best_s = ms, d, s
                s = (s - 1) & m
            g_ms[m] = best_ms
            g_d[m] = best_d
            choice[k, m] = best_s
        f_ms, f_d = g_ms, g_d
    out = np.empty(2)
    out[0] = f_ms[size - 1]
    out[1] = f_d[size - 1]
    return choice, out


def solve_fleet_exact(fp: FleetProblem, seed: int = 0) -> list[np.ndarray]:
    """Routes of least makespan serving every hotspot (ties: least total distance; deterministic)."""
    del seed                                                                    # exact: no randomness
    if fp.n > MAX_EXACT_N or fp.k > MAX_EXACT_K:
        raise SolverError(f"exact fleet solver: at most {MAX_EXACT_N} hotspots and {MAX_EXACT_K} UAVs, "
                          f"got {fp.n} and {fp.k}; use another solver")
    if fp.n == 0:
        return [np.zeros(0, dtype=np.int64) for _ in range(fp.k)]
    tables = [_subset_tours(fp, k) for k in range(fp.k)]
    choice, _ = _partition(np.stack([t[1] for t in tables]), np.stack([t[0] for t in tables]))
    routes: list[np.ndarray] = [np.zeros(0, dtype=np.int64)] * fp.k
    mask = (1 << fp.n) - 1
    for k in range(fp.k - 1, -1, -1):
        s = int(choice[k, mask])
        routes[k] = unwind(s, tables[k][2], tables[k][3])
        mask ^= s
    return routes
