"""Prize collecting under a completion-time budget at large N (paper eq. 2; docs/optimizer.md, "The
prize-collecting step", "At scale"), compiled with numba, on neighbour lists instead of full scans.

The same search as :mod:`uavai.routing.prize.search` (an open path origin -> hotspots -> depot over the
extended nodes of :func:`uavai.routing.prize.step.extended_points`: 0 the depot, 1..N the hotspots, N + 1 the
origin; cost = alpha * km + beta * (prizes skipped)), but every move looks only at the K nearest nodes
of a node (k-d tree, :func:`neighbour_lists`) and distances come from the points: no (N + 2)^2 matrix,
a move costs about N K instead of N^2.

Local search, until no move improves (each accepted move lowers the cost and keeps the budget):

- drop: the visited non-required hotspot whose removal lowers the cost most (a scan of the path);
- add: the skipped hotspot with the most profit per second of budget used (``gamma``, jittered by
  ``noise``), at its cheapest edge among the edges next to its visited neighbours;
- swap: a visited non-required hotspot v out and a skipped neighbour u of v in (in v's place or at
  u's cheapest neighbour edge not next to v), the exchange that lowers the cost most;
- 2-opt and Or-opt (segments of 1-3 hotspots, both orientations) with the neighbour lists and a queue
  of the nodes whose edges changed (don't-look bits): shorter, and budget freed for more hotspots.

Iterated: ``iterations`` ruin-and-recreate rounds, three kinds in turn: remove a run of 1..``max_ruin``
consecutive visited non-required hotspots; remove a random visited hotspot and up to ``max_ruin`` - 1
of its visited neighbours (a local region); or put a random skipped hotspot and up to 3 of its skipped
neighbours in and drop back to the budget (least prize per second saved, the newcomers last). The
acceptance, restarts and random numbers (splitmix64 from ``seed``) are those of
:mod:`uavai.routing.prize.search`: the same seed gives the same path.
"""

from __future__ import annotations

import time

import numpy as np

from uavai.jit import njit
from uavai.routing.kernels.tour_arrays import _keep_three
from uavai.routing.prize.search import _ACCEPT, _accept_round, _randint, _recreate_criterion

_EPS = 1e-9
NEIGHBOURS = 12
"""K: the nearest nodes each node's moves consider (the depot and the origin included)."""


@njit(cache=True, inline="always")
def _d(pts, i, j) -> float:
    """Euclidean from points (M, 2), or read from a table (M, M + 1) of flights around no-fly zones."""
    if pts.shape[1] != 2:
        return pts[i, j]
    dx = pts[i, 0] - pts[j, 0]
    dy = pts[i, 1] - pts[j, 1]
    return np.sqrt(dx * dx + dy * dy)


@njit(cache=True)
def _length(pts, path, length) -> float:
    s = 0.0
    for t in range(length - 1):
        s += _d(pts, path[t], path[t + 1])
    return s


@njit(cache=True)
def _cost(pts, prize, path, length, alpha, beta, total) -> float:
    served = 0.0
    for k in range(1, length - 1):
        served += prize[path[k]]
    return alpha * _length(pts, path, length) / 1000.0 + beta * (total - served)


@njit(cache=True)
def _slack(pts, service, budget, speed, path, length) -> float:
    t_used = _length(pts, path, length) / speed
    for k in range(1, length - 1):
        t_used += service[path[k]]
    return budget - t_used


@njit(cache=True)
def _reindex(path, pos, lo, hi) -> None:
    for k in range(lo, hi + 1):
        pos[path[k]] = k


@njit(cache=True)
def _insert_at(path, pos, length, t, v) -> None:
    """v between path[t] and path[t + 1]."""
    for k in range(length, t + 1, -1):
        path[k] = path[k - 1]
    path[t + 1] = v
    _reindex(path, pos, t + 1, length)


@njit(cache=True)
def _remove_at(path, pos, length, s) -> None:
    pos[path[s]] = -1
    for k in range(s, length - 1):
        path[k] = path[k + 1]
    _reindex(path, pos, s, length - 2)


@njit(cache=True)
def _push(queue, queued, qn, v) -> int:
    if not queued[v]:
        queued[v] = True
        queue[qn] = v
        qn += 1
    return qn


@njit(cache=True)
def _best_edge(pts, nbr, path, pos, length, u, skip_s) -> tuple:
    """u's cheapest insertion edge (t: between path[t] and path[t + 1]) among the edges next to its
    visited neighbours, not edge skip_s - 1 nor skip_s (pass -5 for none); and the second and third
    cheapest, for the swap. Returns (c1, t1, c2, t2, c3, t3), inf / -1 when none."""
    c1 = c2 = c3 = np.inf
    t1 = t2 = t3 = -1
    for k in range(nbr.shape[1]):
        c = nbr[u, k]
        j = pos[c]
        if j < 0:
            continue
        for side in range(2):
            t = j - 1 + side                       # edge (path[t], path[t + 1]) with c at one end
            if t < 0 or t > length - 2 or t == t1 or t == t2 or t == t3:
                continue
            if t == skip_s - 1 or t == skip_s:
                continue
            a, b = path[t], path[t + 1]
            x = _d(pts, a, u) + _d(pts, u, b) - _d(pts, a, b)
            c1, t1, c2, t2, c3, t3 = _keep_three(x, t, c1, t1, c2, t2, c3, t3)
    return c1, t1, c2, t2, c3, t3


@njit(cache=True)
def _prize_move(pts, nbr, prize, service, req, budget, alpha, beta, speed, path, pos, length, noise, gamma,
                queue, queued, qn, moved, cheap_t, cheap_c) -> int:
    """One drop, else one add, else one swap (the best of its kind); the changed nodes go on the queue
    (count in ``moved[0]``). Returns the new length, or -1 when none lowers the cost within the budget."""
    n = len(prize)
    km = alpha / 1000.0
    slack = budget - (_length(pts, path, length) / speed)
    for k in range(1, length - 1):
        slack -= service[path[k]]
    best = _EPS
    best_s = -1
    for s in range(1, length - 1):
        v = path[s]
        if req[v]:
            continue
        det = _d(pts, path[s - 1], v) + _d(pts, v, path[s + 1]) - _d(pts, path[s - 1], path[s + 1])
        g = km * det - beta * prize[v]
        if g > best:
            best, best_s = g, s
    if best_s >= 0:
        qn = _push(queue, queued, qn, path[best_s - 1])
        qn = _push(queue, queued, qn, path[best_s + 1])
        _remove_at(path, pos, length, best_s)
        moved[0] = qn
        return length - 1
    best_ratio = 0.0
    best_v = -1
    best_t = -1
    for v in range(1, n - 1):
        if pos[v] >= 0:
            continue
        c1, t1, c2, t2, c3, t3 = _best_edge(pts, nbr, path, pos, length, v, -5)
        cheap_t[v, 0], cheap_t[v, 1], cheap_t[v, 2] = t1, t2, t3      # for the swap below
        cheap_c[v, 0], cheap_c[v, 1], cheap_c[v, 2] = c1, c2, c3
        if t1 < 0:
            continue
        extra = c1 / speed + service[v]
        profit = beta * prize[v] - km * c1
        if profit > _EPS and extra <= slack:
            ratio = noise[v] * profit / max(extra, 1e-12) ** gamma
            if ratio > best_ratio:
                best_ratio, best_v, best_t = ratio, v, t1
    if best_v >= 0:
        _insert_at(path, pos, length, best_t, best_v)
        qn = _push(queue, queued, qn, best_v)
        qn = _push(queue, queued, qn, path[best_t])
        qn = _push(queue, queued, qn, path[best_t + 2])
        moved[0] = qn
        return length + 1
    best = _EPS
    best_s = -1
    best_u = -1
    best_edge = -1                                  # edge of the path without v; -2: in v's place
    for s in range(1, length - 1):
        v = path[s]
        if req[v]:
            continue
        p, q = path[s - 1], path[s + 1]
        dpq = _d(pts, p, q)
        det = _d(pts, p, v) + _d(pts, v, q) - dpq
        for k in range(nbr.shape[1]):
            u = nbr[v, k]
            if u == 0 or u == n - 1 or pos[u] >= 0:
                continue
            d_prize = beta * (prize[u] - prize[v])
            if d_prize + km * det <= _EPS:          # even a free insertion would not pay
                continue
            add = _d(pts, p, u) + _d(pts, u, q) - dpq
            edge = -2
            for c in range(3):                      # u's cheapest edge not next to v (of its top 3)
                t = cheap_t[u, c]
                if t >= 0 and t != s - 1 and t != s:
                    if cheap_c[u, c] < add:
                        add, edge = cheap_c[u, c], t
                    break
            d_len = add - det
            g = d_prize - km * d_len
            if g > best and d_len / speed + service[u] - service[v] <= slack:
                best, best_s, best_u, best_edge = g, s, u, edge
    if best_s >= 0:
        qn = _push(queue, queued, qn, path[best_s - 1])
        qn = _push(queue, queued, qn, path[best_s + 1])
        if best_edge == -2:
            pos[path[best_s]] = -1
            path[best_s] = best_u
            pos[best_u] = best_s
        else:
            _remove_at(path, pos, length, best_s)
            t = best_edge if best_edge < best_s else best_edge - 1
            _insert_at(path, pos, length - 1, t, best_u)
            qn = _push(queue, queued, qn, path[t])
            qn = _push(queue, queued, qn, path[t + 2])
        qn = _push(queue, queued, qn, best_u)
        moved[0] = qn
        return length
    return -1


@njit(cache=True)
def _reverse(path, pos, lo, hi) -> None:
    a, b = lo, hi
    while a < b:
        path[a], path[b] = path[b], path[a]
        a += 1
        b -= 1
    _reindex(path, pos, lo, hi)


@njit(cache=True)
def _two_opt_node(pts, nbr, path, pos, length, a, queue, queued, qn, moved) -> float:
    """The first improving 2-opt move that makes an edge (a, c) with a neighbour c; returns its gain."""
    i = pos[a]
    for k in range(nbr.shape[1]):
        c = nbr[a, k]
        j = pos[c]
        if j < 0:
            continue
        dac = _d(pts, a, c)
        if i <= length - 2 and j <= length - 2 and j != i:     # successors: (a, a2), (c, c2)
            a2, c2 = path[i + 1], path[j + 1]
            if c != a2:
                delta = dac + _d(pts, a2, c2) - _d(pts, a, a2) - _d(pts, c, c2)
                if delta < -_EPS:
                    if i < j:
                        _reverse(path, pos, i + 1, j)
                    else:
                        _reverse(path, pos, j + 1, i)
                    for x in (a, a2, c, c2):
                        qn = _push(queue, queued, qn, x)
                    moved[0] = qn
                    return -delta
        if i >= 1 and j >= 1 and j != i:                       # predecessors: (a1, a), (c1, c)
            a1, c1 = path[i - 1], path[j - 1]
            if c != a1:
                delta = dac + _d(pts, a1, c1) - _d(pts, a1, a) - _d(pts, c1, c)
                if delta < -_EPS:
                    if i < j:
                        _reverse(path, pos, i, j - 1)
                    else:
                        _reverse(path, pos, j, i - 1)
                    for x in (a, a1, c, c1):
                        qn = _push(queue, queued, qn, x)
                    moved[0] = qn
                    return -delta
    return 0.0


@njit(cache=True)
def _or_opt_node(pts, nbr, path, pos, length, a, buf, queue, queued, qn, moved) -> float:
    """The first improving Or-opt move of a segment of 1-3 inner nodes that starts or ends at a, to
    an edge next to a neighbour of the segment's ends, either orientation; returns its gain."""
    i = pos[a]
    if i < 1 or i > length - 2:
        return 0.0
    for seg in range(1, 4):
        for first in range(2):                     # a first in the segment, or a last
            s = i if first == 0 else i - seg + 1
            e = s + seg - 1
            if s < 1 or e > length - 2:
                continue
            p, q = path[s - 1], path[e + 1]
            u, w = path[s], path[e]
            removed = _d(pts, p, u) + _d(pts, w, q) - _d(pts, p, q)
            if removed <= _EPS:
                continue
            for end in range(2):
                x0 = u if end == 0 else w
                for k in range(nbr.shape[1]):
                    c = nbr[x0, k]
                    j = pos[c]
                    if j < 0:
                        continue
                    for side in range(2):
                        t = j - 1 + side           # edge (path[t], path[t + 1])
                        if t < 0 or t > length - 2 or (t >= s - 1 and t <= e):
                            continue
                        x, y = path[t], path[t + 1]
                        dxy = _d(pts, x, y)
                        fwd = removed - (_d(pts, x, u) + _d(pts, w, y) - dxy)
                        rev = removed - (_d(pts, x, w) + _d(pts, u, y) - dxy)
                        if fwd > _EPS or rev > _EPS:
                            rv = rev > fwd
                            for m in range(seg):
                                buf[m] = path[e - m] if rv else path[s + m]
                            if t < s:              # shift path[t + 1 .. s - 1] right by seg
                                for m in range(s - 1, t, -1):
                                    path[m + seg] = path[m]
                                for m in range(seg):
                                    path[t + 1 + m] = buf[m]
                                _reindex(path, pos, t + 1, e)
                            else:                  # shift path[e + 1 .. t] left by seg
                                for m in range(e + 1, t + 1):
                                    path[m - seg] = path[m]
                                for m in range(seg):
                                    path[t - seg + 1 + m] = buf[m]
                                _reindex(path, pos, s, t)
                            for z in (p, q, u, w, x, y):
                                qn = _push(queue, queued, qn, z)
                            moved[0] = qn
                            return max(fwd, rev)
    return 0.0


@njit(cache=True)
def _order_search(pts, nbr, path, pos, length, buf, queue, queued, qn) -> float:
    """2-opt and Or-opt from the queued nodes until the queue is empty; returns the gain (m)."""
    gain = 0.0
    moved = np.zeros(1, dtype=np.int64)
    head = 0
    while head < qn:
        a = queue[head]
        head += 1
        queued[a] = False
        if head > len(queue) // 2:                 # compact the queue
            for k in range(head, qn):
                queue[k - head] = queue[k]
            qn -= head
            head = 0
        if pos[a] < 0:
            continue
        moved[0] = qn
        g = _two_opt_node(pts, nbr, path, pos, length, a, queue, queued, qn, moved)
        if g <= 0.0:
            g = _or_opt_node(pts, nbr, path, pos, length, a, buf, queue, queued, qn, moved)
        if g > 0.0:
            gain += g
            qn = moved[0]
            qn = _push(queue, queued, qn, a)
    return gain


@njit(cache=True)
def _local_search(pts, nbr, prize, service, req, budget, alpha, beta, speed, path, pos, length, buf, queue,
                  queued, qn, noise, gamma, cheap_t, cheap_c) -> int:
    """Prize moves until none, then 2-opt and Or-opt from the changed nodes; again while the order
    moves shorten the path. Returns the new length."""
    moved = np.zeros(1, dtype=np.int64)
    while True:
        while True:
            moved[0] = qn
            new = _prize_move(pts, nbr, prize, service, req, budget, alpha, beta, speed, path, pos, length,
                              noise, gamma, queue, queued, qn, moved, cheap_t, cheap_c)
            if new < 0:
                break
            length = new
            qn = moved[0]
        gain = _order_search(pts, nbr, path, pos, length, buf, queue, queued, qn)
        qn = 0
        if gain <= _EPS:
            return length


@njit(cache=True)
def _cluster_in(pts, nbr, prize, service, req, budget, speed, path, pos, length, state, mark, newcomers,
                queue, queued, qn, moved) -> int:
    """A random skipped hotspot and up to 3 of its skipped neighbours in, each at its cheapest
    neighbour edge; then back to the budget by least prize per second saved (the newcomers last)."""
    n = len(prize)
    m = 0
    for v in range(1, n - 1):
        if pos[v] < 0:
            mark[m] = v
            m += 1
    if m == 0:
        moved[0] = qn
        return length
    u = mark[_randint(state, m)]
    k = 1 + _randint(state, 4)
    cands = [u]
    for j in range(nbr.shape[1]):
        w = nbr[u, j]
        if len(cands) >= k:
            break
        if w != 0 and w != n - 1 and pos[w] < 0:
            cands.append(w)
    for v in cands:
        _, t1, _, _, _, _ = _best_edge(pts, nbr, path, pos, length, v, -5)
        if t1 < 0:
            continue
        _insert_at(path, pos, length, t1, v)
        length += 1
        newcomers[v] = True
        qn = _push(queue, queued, qn, v)
        qn = _push(queue, queued, qn, path[t1])
        qn = _push(queue, queued, qn, path[t1 + 2])
    while _slack(pts, service, budget, speed, path, length) < 0.0:
        worst = np.inf
        worst_s = -1
        for late in range(2):
            for s in range(1, length - 1):
                v = path[s]
                if req[v] or (newcomers[v] and late == 0):
                    continue
                saved = (_d(pts, path[s - 1], v) + _d(pts, v, path[s + 1])
                         - _d(pts, path[s - 1], path[s + 1])) / speed
                ratio = prize[v] / max(saved + service[v], 1e-12)
                if ratio < worst:
                    worst, worst_s = ratio, s
            if worst_s >= 0:
                break
        if worst_s < 0:
            break                                  # only required hotspots: cannot happen
        qn = _push(queue, queued, qn, path[worst_s - 1])
        qn = _push(queue, queued, qn, path[worst_s + 1])
        _remove_at(path, pos, length, worst_s)
        length -= 1
    for v in cands:
        newcomers[v] = False
    moved[0] = qn
    return length


@njit(cache=True)
def prize_ils_large(pts, nbr, prize, service, req, budget, alpha, beta, speed, path0, iterations, max_ruin,
                    restart, state, best_path, best_len, it0, total_rounds, accept) -> int:
    """Local search from ``path0``, then ``iterations`` ruin-and-recreate rounds (module docstring).
    ``best_path`` / ``best_len[0]``: the best path so far (in and out, for runs in chunks)."""
    n = len(prize)
    total = 0.0
    for v in range(n):
        total += prize[v]
    cur = np.empty(n, dtype=np.int64)
    cand = np.empty(n, dtype=np.int64)
    pos = np.full(n, -1, dtype=np.int64)
    buf = np.empty(3, dtype=np.int64)
    queue = np.empty(4 * n + 16, dtype=np.int64)
    queued = np.zeros(n, dtype=np.bool_)
    free = np.empty(n, dtype=np.int64)
    newcomers = np.zeros(n, dtype=np.bool_)
    moved = np.zeros(1, dtype=np.int64)
    cheap_t = np.full((n, 3), -1, dtype=np.int64)
    cheap_c = np.full((n, 3), np.inf)
    length = len(path0)
    for qq in range(length):
        cur[qq] = path0[qq]
    qn = 0
    for k in range(length):
        pos[cur[k]] = k
        qn = _push(queue, queued, qn, cur[k])
    noise = np.ones(n)
    length = _local_search(pts, nbr, prize, service, req, budget, alpha, beta, speed, cur, pos, length, buf,
                           queue, queued, qn, noise, 1.0, cheap_t, cheap_c)
    cur_cost = _cost(pts, prize, cur, length, alpha, beta, total)
    if best_len[0] == 0 or cur_cost < _cost(pts, prize, best_path, best_len[0], alpha, beta, total) - _EPS:
        for qq in range(length):
            best_path[qq] = cur[qq]
        best_len[0] = length
    best_cost = _cost(pts, prize, best_path, best_len[0], alpha, beta, total)
    stall = 0
    for it in range(iterations):
        cand_len = length
        for qq in range(length):
            cand[qq] = cur[qq]
        for v in range(n):
            pos[v] = -1
        for k in range(cand_len):
            pos[cand[k]] = k
        qn = 0
        nf = 0
        for k in range(1, cand_len - 1):
            if not req[cand[k]]:
                free[nf] = k
                nf += 1
        kind = it % 3
        if kind == 2:                              # a skipped cluster in, then back to the budget
            cand_len = _cluster_in(pts, nbr, prize, service, req, budget, speed, cand, pos, cand_len, state,
                                   free, newcomers, queue, queued, qn, moved)
            qn = moved[0]
        elif nf > 0:
            r = 1 + _randint(state, min(max_ruin, nf))
            if kind == 0:                          # a run of consecutive free hotspots
                k = free[_randint(state, nf)]
                drop = 0
                while drop < r and k < cand_len - 1:
                    if not req[cand[k]]:
                        qn = _push(queue, queued, qn, cand[k - 1])
                        qn = _push(queue, queued, qn, cand[k + 1])
                        _remove_at(cand, pos, cand_len, k)
                        cand_len -= 1
                        drop += 1
                    else:
                        k += 1
            else:                                  # a local region: a hotspot and its visited neighbours
                v0 = cand[free[_randint(state, nf)]]
                drop = 0
                for j in range(-1, nbr.shape[1]):
                    if drop >= r:
                        break
                    v = v0 if j < 0 else nbr[v0, j]
                    s = pos[v]
                    if s < 1 or s > cand_len - 2 or req[v]:
                        continue
                    qn = _push(queue, queued, qn, cand[s - 1])
                    qn = _push(queue, queued, qn, cand[s + 1])
                    _remove_at(cand, pos, cand_len, s)
                    cand_len -= 1
                    drop += 1
        gamma = _recreate_criterion(state, noise)
        cand_len = _local_search(pts, nbr, prize, service, req, budget, alpha, beta, speed, cand, pos,
                                 cand_len, buf, queue, queued, qn, noise, gamma, cheap_t, cheap_c)
        c = _cost(pts, prize, cand, cand_len, alpha, beta, total)
        threshold = accept * best_cost * max(0.0, 1.0 - (it0 + it) / max(total_rounds, 1))
        length, cur_cost, best_cost, stall = _accept_round(cur, cand, cand_len, c, length, cur_cost,
                                                           best_path, best_len, best_cost, stall, restart,
                                                           threshold)
    return iterations


def neighbour_lists(pts: np.ndarray, k: int = NEIGHBOURS) -> np.ndarray:
    """(M, min(k, M - 1)) the nearest other nodes of every node (k-d tree; ties by index)."""
    from scipy.spatial import cKDTree  # imported here: an exact solve never loads it

    m = len(pts)
    k = max(1, min(k, m - 1))
    if pts.shape[1] != 2:                          # a table of flights around no-fly zones
        from uavai.routing.kernels.local_search import neighbour_lists as table_lists

        return table_lists(np.ascontiguousarray(pts[:, :m]), k)
    _, idx = cKDTree(pts).query(pts, k=k + 1)
    idx = np.asarray(idx, dtype=np.int64).reshape(m, k + 1)
    out = np.empty((m, k), dtype=np.int64)
    for v in range(m):                             # drop v itself (a duplicate point may come first)
        row = idx[v][idx[v] != v]
        out[v] = row[:k]
    return out


def search_route_large(pts: np.ndarray, prize: np.ndarray, service: np.ndarray, required: np.ndarray,
                       budget: float, alpha: float, beta: float, speed: float, route: np.ndarray, *,
                       iterations: int, seed: int = 0, max_ruin: int = 10, restart: int = 100,
                       neighbours: int = NEIGHBOURS, accept: float = _ACCEPT,
                       deadline: float | None = None) -> np.ndarray:
    """The best route (hotspot indices) found by :func:`prize_ils_large` from ``route``.

    ``pts``: the (N + 2, 2) extended points; ``prize``, ``service``, ``required``: per hotspot (N,);
    ``budget``: seconds. ``deadline`` (a ``time.perf_counter`` value) stops the rounds at the first chunk
    of 200 after it; then the route depends on the machine's speed.
    """
    n = len(prize)
    pts = np.ascontiguousarray(pts, dtype=np.float64)
    nbr = neighbour_lists(pts, neighbours)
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
    args = (pts, nbr, ext_prize, ext_service, ext_req, float(budget), float(alpha), float(beta), float(speed))
    done = 0
    while True:
        chunk = iterations - done if deadline is None else min(200, iterations - done)
        prize_ils_large(*args, path, chunk, int(max_ruin), int(restart), state, best, best_len, done,
                        int(iterations), float(accept))
        done += chunk
        if done >= iterations or (deadline is not None and time.perf_counter() >= deadline):
            break
        path = best[:best_len[0]].copy()
    return best[1:best_len[0] - 1] - 1
