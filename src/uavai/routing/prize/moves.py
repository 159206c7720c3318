"""The greedy moves of the prize-collecting step, compiled (:func:`uavai.routing.prize.step.prize_collect`).

Budget, drop, add and swap (docs/model.md §2; the rules are in :mod:`uavai.routing.prize.step`) on the
open path origin -> route -> depot, nodes numbered as :func:`uavai.routing.prize.step.extended_points`
(0 the depot, 1..N the hotspots, N + 1 the origin). Each kernel takes the hotspot indices of a route
and returns the new route; they do the same floating-point operations in the same order as NumPy
would on the whole arrays (distances sqrt(dx dx + dy dy), NumPy's pairwise summation of a route's
legs and service times, first index on ties), so the routes are the same as those of the vectorised
version they replace, only without its hundreds of small array operations per move.
"""

from __future__ import annotations

import math

import numpy as np

from uavai.jit import interpreting, njit

#: Whether these kernels are compiled (else :mod:`uavai.routing.prize.step` runs its vectorised moves: the
#: interpreter is much faster on whole arrays than on these loops).
COMPILED = not interpreting()
EPS = 1e-12
#: Slack of every budget comparison (s), as in :func:`uavai.routing.problem.within_budget`.
BUDGET_TOL = 1e-9
#: No swap is tried when (skipped hotspots) x (route length) exceeds this (the vectorised version's
#: memory bound; kept so that the routes stay the same).
SWAP_MAX_PAIRS = 1 << 22


@njit(cache=True, inline="always")
def _d(pts: np.ndarray, i: int, j: int) -> float:
    """Distance of nodes i, j: Euclidean from points (M, 2), or read from a table (M, M + 1) of
    flights around no-fly zones (:func:`uavai.routing.prize.step.extended_table`)."""
    if pts.shape[1] != 2:
        return pts[i, j]
    dx = pts[i, 0] - pts[j, 0]
    dy = pts[i, 1] - pts[j, 1]
    return math.sqrt(dx * dx + dy * dy)


@njit(cache=True)
def _block_sum(a: np.ndarray, lo: int, n: int) -> float:
    """NumPy's sum of at most 128 float64: in order below 8, else 8 partial sums, then the rest."""
    if n < 8:
        res = 0.0
        for t in range(n):
            res += a[lo + t]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    t = 8
    stop = n - n % 8
    while t < stop:
        r0 += a[lo + t]
        r1 += a[lo + t + 1]
        r2 += a[lo + t + 2]
        r3 += a[lo + t + 3]
        r4 += a[lo + t + 4]
        r5 += a[lo + t + 5]
        r6 += a[lo + t + 6]
        r7 += a[lo + t + 7]
        t += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while t < n:
        res += a[lo + t]
        t += 1
    return res


@njit(cache=True)
def pairwise_sum(a: np.ndarray, lo: int, n: int) -> float:
    """``a[lo:lo + n].sum()`` as NumPy adds float64: pairwise, halves (a multiple of 8 on the left)
    down to blocks of at most 128 (:func:`_block_sum`). The halving runs on an explicit stack (numba's
    cache cannot hold a recursive kernel)."""
    if n <= 128:
        return _block_sum(a, lo, n)
    los = np.empty(64, dtype=np.int64)
    ns = np.empty(64, dtype=np.int64)
    stage = np.zeros(64, dtype=np.int64)      # 0: not split yet, 1: left half pending, 2: right half
    left = np.empty(64)
    top = 0
    los[0], ns[0] = lo, n
    val = 0.0
    have = False                             # val is the sum of the frame above ``top``
    while True:
        k = ns[top]
        half = k // 2
        half -= half % 8
        if not have:
            if k <= 128:
                val = _block_sum(a, los[top], k)
                have = True
                top -= 1
                if top < 0:
                    return val
                continue
            stage[top] = 1
            top += 1
            los[top], ns[top], stage[top] = los[top - 1], half, 0
        elif stage[top] == 1:
            left[top] = val
            stage[top] = 2
            have = False
            top += 1
            los[top], ns[top], stage[top] = los[top - 1] + half, k - half, 0
        else:
            val = left[top] + val
            top -= 1
            if top < 0:
                return val


@njit(cache=True)
def _path(route: np.ndarray, m: int, n: int) -> np.ndarray:
    path = np.empty(m + 2, dtype=np.int64)
    path[0] = n + 1
    for t in range(m):
        path[t + 1] = route[t] + 1
    path[m + 1] = 0
    return path


@njit(cache=True)
def _time_s(pts: np.ndarray, service: np.ndarray, route: np.ndarray, m: int, speed: float) -> float:
    """Completion time (s) of the first ``m`` hotspots of ``route``: legs / v + service times."""
    n = len(service)
    path = _path(route, m, n)
    legs = np.empty(m + 1)
    for t in range(m + 1):
        legs[t] = _d(pts, path[t], path[t + 1])
    serv = np.empty(m)
    for t in range(m):
        serv[t] = service[route[t]]
    return pairwise_sum(legs, 0, m + 1) / speed + pairwise_sum(serv, 0, m)


@njit(cache=True)
def _detour(pts: np.ndarray, path: np.ndarray, t: int) -> float:
    """Detour (m) of inner node ``t`` (0-based among the route's hotspots) of ``path``."""
    a, c, b = path[t], path[t + 1], path[t + 2]
    return _d(pts, a, c) + _d(pts, c, b) - _d(pts, a, b)


@njit(cache=True)
def _delete(route: np.ndarray, m: int, k: int) -> int:
    for t in range(k, m - 1):
        route[t] = route[t + 1]
    return m - 1


@njit(cache=True)
def _skipped(route: np.ndarray, m: int, n: int) -> np.ndarray:
    seen = np.zeros(n, dtype=np.bool_)
    for t in range(m):
        seen[route[t]] = True
    k = 0
    for u in range(n):
        k += not seen[u]
    out = np.empty(k, dtype=np.int64)           # plain loops: no NumPy implementation to load with it
    k = 0
    for u in range(n):
        if not seen[u]:
            out[k] = u
            k += 1
    return out


@njit(cache=True)
def fit_budget(pts: np.ndarray, route: np.ndarray, required: np.ndarray, prize: np.ndarray,
               service: np.ndarray, budget: float, speed: float) -> tuple[np.ndarray, bool]:
    """Budget step: while over ``budget``, drop the non-required hotspot of least prize per second
    saved. (route, False) when only required hotspots are left and it is still over."""
    r = route.copy()
    m = len(r)
    n = len(service)
    while _time_s(pts, service, r, m, speed) > budget + BUDGET_TOL:
        path = _path(r, m, n)
        k = -1
        best = np.inf
        for t in range(m):
            if required[r[t]]:
                continue
            saved = _detour(pts, path, t) / speed + service[r[t]]
            ratio = prize[r[t]] / max(saved, EPS)
            if k < 0 or ratio < best:
                k, best = t, ratio
        if k < 0:
            return r[:m], False
        m = _delete(r, m, k)
    return r[:m], True


@njit(cache=True)
def drop(pts: np.ndarray, route: np.ndarray, required: np.ndarray, prize: np.ndarray, alpha: float,
         beta: float, n: int) -> np.ndarray:
    """Drop step: while some non-required hotspot costs more (alpha x detour km) than it brings
    (beta x R_j), drop the one of largest gain."""
    r = route.copy()
    m = len(r)
    while m > 0:
        path = _path(r, m, n)
        k = 0
        best = -np.inf
        for t in range(m):
            gain = -np.inf
            if not required[r[t]]:
                gain = alpha * _detour(pts, path, t) / 1000.0 - beta * prize[r[t]]
            if t == 0 or gain > best:
                k, best = t, gain
        if best <= EPS:
            break
        m = _delete(r, m, k)
    return r[:m]


@njit(cache=True)
def add(pts: np.ndarray, route: np.ndarray, prize: np.ndarray, service: np.ndarray, budget: float,
        has_budget: bool, alpha: float, beta: float, speed: float) -> np.ndarray:
    """Add step: while some skipped hotspot brings more than its cheapest insertion costs (and fits the
    budget), insert the most profitable one (under a budget: per second of the budget it uses)."""
    n = len(service)
    r = np.empty(n, dtype=np.int64)
    m = len(route)
    for qq in range(m):
        r[qq] = route[qq]
    while True:
        skipped = _skipped(r, m, n)
        if len(skipped) == 0:
            return r[:m].copy()
        path = _path(r, m, n)
        slack = budget - _time_s(pts, service, r, m, speed) if has_budget else 0.0
        k = 0
        k_edge = 0
        best_key = -np.inf
        best_profit = -np.inf
        for s in range(len(skipped)):
            u = skipped[s]
            v = u + 1
            edge = 0
            cheapest = np.inf
            for e in range(m + 1):
                a, b = path[e], path[e + 1]
                ins = _d(pts, v, a) + _d(pts, v, b) - _d(pts, a, b)
                if has_budget and not (ins / speed + service[u] <= slack + BUDGET_TOL):
                    ins = np.inf
                if e == 0 or ins < cheapest:
                    edge, cheapest = e, ins
            profit = beta * prize[u] - alpha * cheapest / 1000.0
            if has_budget:
                key = -np.inf
                if profit > EPS:
                    key = profit / max(cheapest / speed + service[u], EPS)
            else:
                key = profit
            if s == 0 or key > best_key:
                k, k_edge, best_key, best_profit = s, edge, key, profit
        if not best_profit > EPS:
            return r[:m].copy()
        for t in range(m, k_edge, -1):
            r[t] = r[t - 1]
        r[k_edge] = skipped[k]
        m += 1


@njit(cache=True)
def swap(pts: np.ndarray, route: np.ndarray, required: np.ndarray, prize: np.ndarray,
         service: np.ndarray, budget: float, has_budget: bool, alpha: float, beta: float,
         speed: float) -> np.ndarray:
    """Swap step: while exchanging a visited non-required hotspot for a skipped one (at its cheapest
    edge of the route without the first) lowers eq. 2 within the budget, make the best exchange."""
    n = len(service)
    r = route.copy()
    m = len(r)
    while m > 0:
        skipped = _skipped(r, m, n)
        n_out = 0
        for t in range(m):
            if not required[r[t]]:
                n_out += 1
        if len(skipped) == 0 or n_out == 0 or len(skipped) * m > SWAP_MAX_PAIRS:
            return r
        path = _path(r, m, n)
        det = np.empty(m)
        for t in range(m):
            det[t] = _detour(pts, path, t)
        slack = budget - _time_s(pts, service, r, m, speed) if has_budget else 0.0
        ins = np.empty(m + 1)
        best = np.inf
        bi = -1
        bk = -1
        for s in range(len(skipped)):
            u = skipped[s]
            v = u + 1
            e1 = e2 = e3 = -1                    # the three cheapest edges (first index on ties)
            for e in range(m + 1):
                a, b = path[e], path[e + 1]
                c = _d(pts, v, a) + _d(pts, v, b) - _d(pts, a, b)
                ins[e] = c
                if e1 < 0 or c < ins[e1]:
                    e1, e2, e3 = e, e1, e2
                elif e2 < 0 or c < ins[e2]:
                    e2, e3 = e, e2
                elif e3 < 0 or c < ins[e3]:
                    e3 = e
            for k in range(m):
                if required[r[k]]:
                    continue
                other = np.inf                   # cheapest edge but k's two: one of the three
                for e in (e1, e2, e3):
                    if e >= 0 and e != k and e != k + 1:
                        other = ins[e]
                        break
                prev, nxt = path[k], path[k + 2]
                merged = _d(pts, v, prev) + _d(pts, v, nxt) - _d(pts, prev, nxt)
                d_len = min(other, merged) - det[k]
                d_obj = alpha * d_len / 1000.0 - beta * (prize[u] - prize[r[k]])
                if has_budget and not (d_len / speed + service[u] - service[r[k]] <= slack + BUDGET_TOL):
                    d_obj = np.inf
                if bi < 0 or d_obj < best:
                    best, bi, bk = d_obj, s, k
        if not best < -EPS:
            return r
        u = skipped[bi]
        m = _delete(r, m, bk)
        rest = _path(r, m, n)
        at = 0
        cheapest = np.inf
        for e in range(m + 1):
            a, b = rest[e], rest[e + 1]
            c = _d(pts, u + 1, a) + _d(pts, u + 1, b) - _d(pts, a, b)
            if e == 0 or c < cheapest:
                at, cheapest = e, c
        out = np.empty(m + 1, dtype=np.int64)
        for qq in range(at):
            out[qq] = r[qq]
        out[at] = u
        for qq in range(at, m):
            out[qq + 1] = r[qq]
        r = out
        m += 1
    return r


__all__ = ["add", "drop", "fit_budget", "pairwise_sum", "swap"]
