"""Iterated local search for prize collecting under a completion-time budget (paper eq. 2; docs/optimizer.md,
"The prize-collecting step"), compiled with numba.

The state is an open path origin -> hotspots -> depot over the extended nodes of
:func:`uavai.routing.prize.step.extended_points` (0 the depot, 1..N the hotspots, N + 1 the origin: the start,
or the depot again for a closed tour). Cost = alpha * km + beta * (prizes skipped): eq. 2 up to a constant.
Distances: the (N + 2)^2 matrix of :func:`uavai.routing.prize.step.extended_dist_m` (the caller bounds N).

Local search, until no move improves (each accepted move lowers the cost and keeps the budget):

- 2-opt and Or-opt (segments of 1-3 hotspots, both orientations) on the order: shorter, cheaper, and
  budget freed for more hotspots;
- drop: the visited non-required hotspot whose removal lowers the cost most;
- add: the skipped hotspot at its cheapest edge that lowers the cost most per second of budget used;
- swap: a visited non-required hotspot out, a skipped one in at its cheapest edge of the path without
  it, the exchange that lowers the cost most.

Iterated: ``iterations`` ruin-and-recreate rounds from the current path, three kinds in turn: remove a
run of 1..``max_ruin`` consecutive visited non-required hotspots; remove as many chosen at random; or put
a random skipped hotspot and up to 3 of the skipped ones nearest to it in and drop back to the budget
(:func:`_cluster_in`). Then the local search with a random add criterion (``_GAMMAS``, ``_NOISE``); the
new path becomes the current one when it costs no more than the current one or at most ``_ACCEPT`` x
the best cost more than the best (the margin falls to 0 over the rounds), and after ``restart`` rounds
without a new best the best path is the current one again. Splitmix64 random numbers from ``seed``: the
same seed gives the same path.
"""

from __future__ import annotations

import time

import numpy as np

from uavai.jit import njit
from uavai.routing.kernels.tour_arrays import _keep_three, _next_random

_EPS = 1e-9
_GAMMAS = np.array([0.0, 0.5, 1.0, 1.0, 1.5])
"""Exponents g of the add criterion profit / (seconds used)^g, one drawn per round (0: the largest
profit first; 1: the most profit per second of the budget)."""
_NOISE = 0.4
"""Each round's add scores are multiplied by a factor uniform in 1 +- _NOISE / 2 per hotspot."""
_ACCEPT = 0.01
"""A round's path becomes the current one when it costs at most _ACCEPT x the best cost more than the
best (the margin falls linearly to 0 over the rounds), or no more than the current one."""


@njit(cache=True, inline="always")
def _d(dist, i, j) -> float:
    return dist[i, j]


@njit(cache=True)
def _randint(state, m: int) -> int:
    return int(_next_random(state) % np.uint64(m))


@njit(cache=True)
def _recreate_criterion(state, noise) -> float:
    """A round's add criterion: the exponent g drawn from ``_GAMMAS`` and each hotspot's jitter of
    its add score (``noise``, in place), in that order from ``state``."""
    gamma = _GAMMAS[_randint(state, len(_GAMMAS))]
    for v in range(len(noise)):
        noise[v] = 1.0 + _NOISE * (_randint(state, 1 << 20) / (1 << 20) - 0.5)
    return gamma


@njit(cache=True)
def _accept_round(cur, cand, cand_len, c, length, cur_cost, best_path, best_len, best_cost, stall,
                  restart, threshold) -> tuple:
    """A round's end (module docstring): the new path ``cand`` (cost ``c``) becomes the current one when
    it costs no more than it or at most ``threshold`` more than the best; a new best is kept; after
    ``restart`` rounds without one the best is the current path again. Returns (length, cur_cost,
    best_cost, stall)."""
    if c <= cur_cost + _EPS or c <= best_cost + threshold:
        for qq in range(cand_len):
            cur[qq] = cand[qq]
        length, cur_cost = cand_len, c
    if c < best_cost - _EPS:
        for qq in range(cand_len):
            best_path[qq] = cand[qq]
        best_len[0] = cand_len
        best_cost = c
        stall = 0
    else:
        stall += 1
        if stall >= restart:
            length = best_len[0]
            for qq in range(length):
                cur[qq] = best_path[qq]
            cur_cost = best_cost
            stall = 0
    return length, cur_cost, best_cost, stall


@njit(cache=True)
def _length(dist, path, length) -> float:
    s = 0.0
    for t in range(length - 1):
        s += _d(dist, path[t], path[t + 1])
    return s


@njit(cache=True)
def _two_opt(dist, path, length) -> float:
    """First-improvement 2-opt passes on the inner order (ends fixed) until none; returns the gain (m)."""
    gain = 0.0
    improved = True
    while improved:
        improved = False
        for i in range(length - 3):
            a, a2 = path[i], path[i + 1]
            dab = _d(dist, a, a2)
            for j in range(i + 2, length - 1):
                b, b2 = path[j], path[j + 1]
                delta = _d(dist, a, b) + _d(dist, a2, b2) - dab - _d(dist, b, b2)
                if delta < -_EPS:
                    lo, hi = i + 1, j
                    while lo < hi:
                        path[lo], path[hi] = path[hi], path[lo]
                        lo += 1
                        hi -= 1
                    gain -= delta
                    improved = True
                    a2 = path[i + 1]
                    dab = _d(dist, a, a2)
    return gain


@njit(cache=True)
def _or_opt(dist, path, length, buf) -> float:
    """First-improvement Or-opt: a segment of 1-3 inner nodes moved to another edge, either orientation."""
    gain = 0.0
    improved = True
    while improved:
        improved = False
        for seg in range(1, 4):
            for s in range(1, length - seg):
                e = s + seg - 1                      # segment path[s..e], e <= length - 2
                p, q = path[s - 1], path[e + 1]
                u, w = path[s], path[e]
                removed = _d(dist, p, u) + _d(dist, w, q) - _d(dist, p, q)
                best = _EPS
                best_t = -1
                best_rev = False
                for t in range(length - 1):          # edge (path[t], path[t + 1]) outside the segment
                    if t >= s - 1 and t <= e:
                        continue
                    x, y = path[t], path[t + 1]
                    dxy = _d(dist, x, y)
                    fwd = removed - (_d(dist, x, u) + _d(dist, w, y) - dxy)
                    rev = removed - (_d(dist, x, w) + _d(dist, u, y) - dxy)
                    if fwd > best:
                        best, best_t, best_rev = fwd, t, False
                    if rev > best:
                        best, best_t, best_rev = rev, t, True
                if best_t >= 0:
                    for k in range(seg):
                        buf[k] = path[e - k] if best_rev else path[s + k]
                    if best_t < s:                   # shift path[best_t + 1 .. s - 1] right by seg
                        for k in range(s - 1, best_t, -1):
                            path[k + seg] = path[k]
                        for k in range(seg):
                            path[best_t + 1 + k] = buf[k]
                    else:                            # shift path[e + 1 .. best_t] left by seg
                        for k in range(e + 1, best_t + 1):
                            path[k - seg] = path[k]
                        for k in range(seg):
                            path[best_t - seg + 1 + k] = buf[k]
                    gain += best
                    improved = True
    return gain


@njit(cache=True)
def _insert_at(path, length, t, v) -> None:
    for k in range(length, t + 1, -1):
        path[k] = path[k - 1]
    path[t + 1] = v


@njit(cache=True)
def _remove_at(path, length, s) -> None:
    for k in range(s, length - 1):
        path[k] = path[k + 1]


@njit(cache=True)
def _prize_move(dist, prize, service, req, budget, alpha, beta, speed, path, length, inr, cheap_t,
                cheap_c, noise, gamma) -> int:
    """One drop, else one add, else one swap (the best of its kind); returns the new length, or -1
    when none lowers the cost within the budget."""
    n = len(prize)
    km = alpha / 1000.0
    t_used = _length(dist, path, length) / speed
    for k in range(1, length - 1):
        t_used += service[path[k]]
    slack = budget - t_used
    # drop: the best cost-lowering removal
    best = _EPS
    best_s = -1
    for s in range(1, length - 1):
        v = path[s]
        if req[v]:
            continue
        det = _d(dist, path[s - 1], v) + _d(dist, v, path[s + 1]) - _d(dist, path[s - 1], path[s + 1])
        g = km * det - beta * prize[v]
        if g > best:
            best, best_s = g, s
    if best_s >= 0:
        inr[path[best_s]] = False
        _remove_at(path, length, best_s)
        return length - 1
    # add: per skipped hotspot its three cheapest edges (for the swap too); the best ratio that fits
    best_ratio = 0.0
    best_v = -1
    best_t = -1
    m = 0
    for v in range(1, n - 1):
        if inr[v]:
            continue
        c1 = c2 = c3 = np.inf
        t1 = t2 = t3 = -1
        for t in range(length - 1):
            a, b = path[t], path[t + 1]
            c = _d(dist, a, v) + _d(dist, v, b) - _d(dist, a, b)
            c1, t1, c2, t2, c3, t3 = _keep_three(c, t, c1, t1, c2, t2, c3, t3)
        cheap_t[m, 0], cheap_t[m, 1], cheap_t[m, 2], cheap_t[m, 3] = v, t1, t2, t3
        cheap_c[m, 0], cheap_c[m, 1], cheap_c[m, 2] = c1, c2, c3
        m += 1
        extra = c1 / speed + service[v]
        profit = beta * prize[v] - km * c1
        if profit > _EPS and extra <= slack + _EPS:
            ratio = noise[v] * profit / max(extra, 1e-12) ** gamma
            if ratio > best_ratio:
                best_ratio, best_v, best_t = ratio, v, t1
    if best_v >= 0:
        _insert_at(path, length, best_t, best_v)
        inr[best_v] = True
        return length + 1
    # swap: v (at s) out, u in at its cheapest edge of the path without v
    best = _EPS
    best_s = -1
    best_u = -1
    best_edge = -1                                       # edge of the path without v; -2: merged
    for s in range(1, length - 1):
        v = path[s]
        if req[v]:
            continue
        p, q = path[s - 1], path[s + 1]
        dpq = _d(dist, p, q)
        det = _d(dist, p, v) + _d(dist, v, q) - dpq
        for r in range(m):
            u = cheap_t[r, 0]
            d_prize = beta * (prize[u] - prize[v])
            if d_prize + km * det <= _EPS:              # even a free insertion would not pay
                continue
            add = np.inf
            edge = -1
            for c in range(1, 4):
                t = cheap_t[r, c]
                if t >= 0 and t != s - 1 and t != s:
                    add = cheap_c[r, c - 1]
                    edge = t
                    break
            merged = _d(dist, p, u) + _d(dist, u, q) - dpq
            if merged < add:
                add = merged
                edge = -2
            d_len = add - det
            g = d_prize - km * d_len
            if g > best and d_len / speed + service[u] - service[v] <= slack + _EPS:
                best, best_s, best_u, best_edge = g, s, u, edge
    if best_s >= 0:
        inr[path[best_s]] = False
        if best_edge == -2:
            path[best_s] = best_u
        else:
            _remove_at(path, length, best_s)
            t = best_edge if best_edge < best_s else best_edge - 1
            _insert_at(path, length - 1, t, best_u)
        inr[best_u] = True
        return length
    return -1


@njit(cache=True)
def _local_search(dist, prize, service, req, budget, alpha, beta, speed, path, length, inr, buf, cheap_t,
                  cheap_c, noise, gamma) -> int:
    """Drop / add / swap moves until none, then 2-opt and Or-opt on the order; again while the order
    moves shorten the path (budget freed). Returns the new length."""
    while True:
        while True:
            new = _prize_move(dist, prize, service, req, budget, alpha, beta, speed, path, length, inr,
                              cheap_t, cheap_c, noise, gamma)
            if new < 0:
                break
            length = new
        gain = _two_opt(dist, path, length) + _or_opt(dist, path, length, buf)
        if gain <= _EPS:
            return length


@njit(cache=True)
def _cluster_in(dist, prize, service, req, budget, speed, path, length, inr, state, mark, score) -> int:
    """Perturbation: a random skipped hotspot and up to 3 of the skipped ones nearest to it go in, each
    at its cheapest edge; then, while over the budget, the visited hotspot with the least prize per
    second saved goes out (the newcomers last). Returns the new length."""
    n = len(prize)
    m = 0
    for v in range(1, n - 1):
        if not inr[v]:
            mark[m] = v
            m += 1
    if m == 0:
        return length
    u = mark[_randint(state, m)]
    k = 1 + _randint(state, 4)
    for v in range(n):
        score[v] = np.inf
    for j in range(m):
        score[mark[j]] = dist[u, mark[j]]
    newcomers = np.zeros(n, dtype=np.bool_)
    for _ in range(min(k, m)):
        v = -1
        best = np.inf
        for w in range(1, n - 1):
            if score[w] < best:
                best, v = score[w], w
        score[v] = np.inf
        c_best = np.inf
        t_best = 0
        for t in range(length - 1):
            c = dist[path[t], v] + dist[v, path[t + 1]] - dist[path[t], path[t + 1]]
            if c < c_best:
                c_best, t_best = c, t
        _insert_at(path, length, t_best, v)
        length += 1
        inr[v] = True
        newcomers[v] = True
    for v in range(n):
        score[v] = 1.0
    while True:
        t_used = _length(dist, path, length) / speed
        for j in range(1, length - 1):
            t_used += service[path[j]]
        if t_used <= budget + _EPS:
            return length
        worst = np.inf
        worst_s = -1
        for late in range(2):
            for s in range(1, length - 1):
                v = path[s]
                if req[v] or (newcomers[v] and late == 0):
                    continue
                saved = (dist[path[s - 1], v] + dist[v, path[s + 1]] - dist[path[s - 1], path[s + 1]]) / speed
                ratio = prize[v] / max(saved + service[v], 1e-12)
                if ratio < worst:
                    worst, worst_s = ratio, s
            if worst_s >= 0:
                break
        if worst_s < 0:
            return length                                  # only required hotspots: cannot happen
        inr[path[worst_s]] = False
        _remove_at(path, length, worst_s)
        length -= 1


@njit(cache=True)
def _cost(dist, prize, path, length, alpha, beta, total) -> float:
    served = 0.0
    for k in range(1, length - 1):
        served += prize[path[k]]
    return alpha * _length(dist, path, length) / 1000.0 + beta * (total - served)


@njit(cache=True)
def prize_ils(dist, prize, service, req, budget, alpha, beta, speed, path0, iterations, max_ruin, restart,
              state, best_path, best_len, it0, total_rounds) -> int:
    """Local search from ``path0``, then ``iterations`` ruin-and-recreate rounds (module docstring).

    ``best_path`` / ``best_len[0]``: the best path so far (in and out: a caller may run the rounds in
    chunks, passing the same arrays and ``state``); returns the rounds run.
    """
    n = len(prize)
    total = 0.0
    for v in range(n):
        total += prize[v]
    cur = np.empty(n, dtype=np.int64)
    cand = np.empty(n, dtype=np.int64)
    inr = np.zeros(n, dtype=np.bool_)
    buf = np.empty(3, dtype=np.int64)
    cheap_t = np.empty((n, 4), dtype=np.int64)
    cheap_c = np.empty((n, 3))
    free = np.empty(n, dtype=np.int64)
    length = len(path0)
    for qq in range(length):
        cur[qq] = path0[qq]
    for k in range(1, length - 1):
        inr[cur[k]] = True
    noise = np.ones(n)
    length = _local_search(dist, prize, service, req, budget, alpha, beta, speed, cur, length, inr, buf,
                           cheap_t, cheap_c, noise, 1.0)
    cur_cost = _cost(dist, prize, cur, length, alpha, beta, total)
    if best_len[0] == 0 or cur_cost < _cost(dist, prize, best_path, best_len[0], alpha, beta, total) - _EPS:
        for qq in range(length):
            best_path[qq] = cur[qq]
        best_len[0] = length
    best_cost = _cost(dist, prize, best_path, best_len[0], alpha, beta, total)
    stall = 0
    for it in range(iterations):
        cand_len = length
        for qq in range(length):
            cand[qq] = cur[qq]
        for v in range(n):
            inr[v] = False
        for k in range(1, cand_len - 1):
            inr[cand[k]] = True
        nf = 0
        for k in range(1, cand_len - 1):
            if not req[cand[k]]:
                free[nf] = k
                nf += 1
        kind = it % 3
        if kind == 2:                                      # a skipped cluster in, then back to the budget
            cand_len = _cluster_in(dist, prize, service, req, budget, speed, cand, cand_len, inr, state,
                                   free, noise)
        elif nf > 0:
            r = 1 + _randint(state, min(max_ruin, nf))
            if kind == 0:                                 # a run of consecutive free hotspots
                first = _randint(state, nf)
                drop = 0
                k = free[first]
                while drop < r and k < cand_len - 1:
                    if not req[cand[k]]:
                        inr[cand[k]] = False
                        _remove_at(cand, cand_len, k)
                        cand_len -= 1
                        drop += 1
                    else:
                        k += 1
            else:                                          # as many at random
                for _ in range(r):
                    nf = 0
                    for k in range(1, cand_len - 1):
                        if not req[cand[k]]:
                            free[nf] = k
                            nf += 1
                    if nf == 0:
                        break
                    k = free[_randint(state, nf)]
                    inr[cand[k]] = False
                    _remove_at(cand, cand_len, k)
                    cand_len -= 1
        gamma = _recreate_criterion(state, noise)            # recreate: a random add criterion
        cand_len = _local_search(dist, prize, service, req, budget, alpha, beta, speed, cand, cand_len, inr,
                                 buf, cheap_t, cheap_c, noise, gamma)
        c = _cost(dist, prize, cand, cand_len, alpha, beta, total)
        threshold = _ACCEPT * best_cost * max(0.0, 1.0 - (it0 + it) / max(total_rounds, 1))
        length, cur_cost, best_cost, stall = _accept_round(cur, cand, cand_len, c, length, cur_cost,
                                                           best_path, best_len, best_cost, stall, restart,
                                                           threshold)
    return iterations


def search_route(dist: np.ndarray, prize: np.ndarray, service: np.ndarray, required: np.ndarray,
                 budget: float, alpha: float, beta: float, speed: float, route: np.ndarray, *,
                 iterations: int, seed: int = 0, max_ruin: int = 10, restart: int = 100,
                 deadline: float | None = None) -> np.ndarray:
    """The best route (hotspot indices) found by :func:`prize_ils` from ``route``.

    ``dist``: the (N + 2)^2 extended distances; ``prize``, ``service``, ``required``: per hotspot (N,);
    ``budget``: seconds (``inf``: none). ``deadline`` (a ``time.perf_counter`` value) stops the rounds at
    the first chunk of 50 after it; then the route depends on the machine's speed.
    """
    n = len(prize)
    ext_prize = np.zeros(n + 2)
    ext_prize[1:n + 1] = prize
    ext_service = np.zeros(n + 2)
    ext_service[1:n + 1] = service
    ext_req = np.zeros(n + 2, dtype=np.bool_)
    ext_req[1:n + 1] = required
    path = np.concatenate([[n + 1], np.asarray(route, dtype=np.int64) + 1, [0]]).astype(np.int64)
    state = np.array([np.uint64(seed & 0xFFFFFFFFFFFFFFFF)], dtype=np.uint64)
    best = np.empty(n + 2, dtype=np.int64)
    best_len = np.zeros(1, dtype=np.int64)
    dist = np.ascontiguousarray(dist, dtype=np.float64)
    args = (dist, ext_prize, ext_service, ext_req, float(budget), float(alpha), float(beta), float(speed))
    if deadline is None:
        prize_ils(*args, path, int(iterations), int(max_ruin), int(restart), state, best, best_len, 0,
                  int(iterations))
    else:
        done = 0
        while True:
            chunk = min(50, iterations - done)
            prize_ils(*args, path, chunk, int(max_ruin), int(restart), state, best, best_len, done,
                      int(iterations))
            done += chunk
            if done >= iterations or time.perf_counter() >= deadline:
                break
            path = best[:best_len[0]].copy()
    return best[1:best_len[0] - 1] - 1
