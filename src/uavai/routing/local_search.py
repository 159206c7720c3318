"""Iterated local search for the symmetric TSP on any cost matrix (numba).

The core used by the ``two-opt`` and ``ils`` solvers and reusable by planners:

``improve_tour(cost, tour, *, max_kicks=0, seed=0, fixed_edge=None, neighbours=10, or_opt=True,
accept=0.0) -> tour``
    ``cost`` float64[n, n] symmetric, ``tour`` int64[n] a permutation of 0..n-1 (a closed tour).
    Local search to a local optimum of 2-opt + Or-opt (segments of 1-3 nodes moved, either
    orientation) over the ``neighbours`` nearest nodes of each node, with don't-look bits kept as a
    queue of active nodes. Then ``max_kicks`` perturbations, each a segment double-bridge near a random
    position (two adjacent short blocks swapped) followed by local search from the touched nodes only;
    a kick is kept when the tour is not longer (or longer by at most ``accept`` mean edge lengths),
    else undone; the best tour seen is returned. ``max_kicks=0`` means local search only.
    Deterministic for a seed (own splitmix64 generator, no global state). ``fixed_edge=(a, b)`` is an
    edge that is in the input tour and that no move removes.

``improve_path(cost, path, *, max_kicks=0, seed=0, ...) -> path``
    The same for an open path whose endpoints ``path[0]`` and ``path[-1]`` stay fixed: solved as the
    closed tour with the edge (path[-1], path[0]) fixed.

Both return a new int64 array, never longer than the input under ``cost``. Cost of one call: the
neighbour lists, O(n^2) (argpartition), then O(n K) per local-search sweep; at n = 100 local search
alone takes well under a millisecond once numba has compiled (cached on disk after the first run).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from uavai.errors import SolverError

__all__ = ["improve_path", "improve_tour", "nearest_neighbour_tour", "neighbour_lists", "tour_length"]

_EPS = 1e-10


# --------------------------------------------------------------------------------------------- helpers
@njit(cache=True)
def _next_random(state: np.ndarray) -> np.uint64:
    """splitmix64: advance ``state[0]`` and return 64 random bits."""
    state[0] += np.uint64(0x9E3779B97F4A7C15)
    z = state[0]
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@njit(cache=True)
def _randint(state: np.ndarray, m: int) -> int:
    """Uniform integer in [0, m)."""
    return int((_next_random(state) >> np.uint64(11)) % np.uint64(m))


@njit(cache=True)
def _is_fixed(u: int, v: int, fa: int, fb: int) -> bool:
    return (u == fa and v == fb) or (u == fb and v == fa)


@njit(cache=True)
def _tour_length(cost: np.ndarray, tour: np.ndarray) -> float:
    n = len(tour)
    total = 0.0
    for i in range(n):
        total += cost[tour[i], tour[(i + 1) % n]]
    return total


@njit(cache=True)
def _reverse(tour: np.ndarray, pos: np.ndarray, i: int, j: int) -> None:
    """Reverse the cyclic stretch of positions i..j (or its complement, whichever is shorter).

    Both give the same cycle; only the orientation of the array differs.
    """
    n = len(tour)
    inner = (j - i) % n + 1
    if 2 * inner > n:
        i, j = (j + 1) % n, (i - 1) % n
        inner = n - inner
    for _ in range(inner // 2):
        a = tour[i]
        b = tour[j]
        tour[i] = b
        pos[b] = i
        tour[j] = a
        pos[a] = j
        i = (i + 1) % n
        j = (j - 1) % n


@njit(cache=True)
def _move2(tour: np.ndarray, pos: np.ndarray, a: int, a2: int, b: int, b2: int) -> None:
    """2-opt move: remove edges (a, a2), (b, b2), add (a, b), (a2, b2).

    Requires the same orientation for both edges: a2 = succ(a) and b2 = succ(b), or both preds.
    """
    n = len(tour)
    if tour[(pos[a] + 1) % n] == a2:
        _reverse(tour, pos, pos[a2], pos[b])
    else:
        _reverse(tour, pos, pos[a], pos[b2])


@njit(cache=True)
def _move_segment(tour: np.ndarray, pos: np.ndarray, s1: int, seg_len: int, x: int, rev: bool) -> None:
    """Or-opt move: the forward segment of ``seg_len`` nodes starting at ``s1`` goes between ``x`` and
    succ(x) (``x`` outside the segment), reversed when ``rev``. Shifts the shorter side of the tour."""
    n = len(tour)
    i = pos[s1]
    seg = np.empty(3, dtype=np.int64)
    for k in range(seg_len):
        seg[k] = tour[(i + k) % n]
    if rev:
        for k in range(seg_len // 2):
            t = seg[k]
            seg[k] = seg[seg_len - 1 - k]
            seg[seg_len - 1 - k] = t
    m1 = (pos[x] - (i + seg_len)) % n + 1          # nodes from succ(segment end) to x
    m2 = n - seg_len - m1                            # nodes from succ(x) to pred(segment start)
    if m1 <= m2:
        for k in range(m1):
            v = tour[(i + seg_len + k) % n]
            dst = (i + k) % n
            tour[dst] = v
            pos[v] = dst
        for k in range(seg_len):
            dst = (i + m1 + k) % n
            tour[dst] = seg[k]
            pos[seg[k]] = dst
    else:
        j = (pos[x] + 1) % n
        for k in range(m2 - 1, -1, -1):
            v = tour[(j + k) % n]
            dst = (j + k + seg_len) % n
            tour[dst] = v
            pos[v] = dst
        for k in range(seg_len):
            dst = (j + k) % n
            tour[dst] = seg[k]
            pos[seg[k]] = dst


@njit(cache=True)
def _push(queue: np.ndarray, inq: np.ndarray, head_tail: np.ndarray, v: int) -> None:
    """Append ``v`` to the circular queue of active nodes unless it is already there."""
    if inq[v]:
        return
    n = len(queue)
    queue[head_tail[1] % n] = v
    head_tail[1] += 1
    inq[v] = True


# ------------------------------------------------------------------------------------- local search
@njit(cache=True)
def _improve_node(cost, neigh, tour, pos, a, fa, fb, or_opt, queue, inq, ht) -> float:
    """Apply the first improving 2-opt or Or-opt move around node ``a``; return its gain (0 if none)."""
    n = len(tour)
    k_near = neigh.shape[1]
    for direction in range(2):
        # ---- 2-opt: new edge (a, c) replaces (a, a2); (c, c2) replaced by (a2, c2)
        if direction == 0:
            a2 = tour[(pos[a] + 1) % n]
        else:
            a2 = tour[(pos[a] - 1) % n]
        if not _is_fixed(a, a2, fa, fb):
            d1 = cost[a, a2]
            for kk in range(k_near):
                c = neigh[a, kk]
                g1 = d1 - cost[a, c]
                if g1 <= _EPS:
                    break
                if direction == 0:
                    c2 = tour[(pos[c] + 1) % n]
                else:
                    c2 = tour[(pos[c] - 1) % n]
                if c == a2 or c2 == a or _is_fixed(c, c2, fa, fb):
                    continue
                gain = g1 + cost[c, c2] - cost[a2, c2]
                if gain > _EPS:
                    _move2(tour, pos, a, a2, c, c2)
                    _push(queue, inq, ht, a)
                    _push(queue, inq, ht, a2)
                    _push(queue, inq, ht, c)
                    _push(queue, inq, ht, c2)
                    return gain
        if not or_opt or n < 8:
            continue
        # ---- Or-opt: the segment a..e (seg_len nodes in this direction) moves next to a neighbour c
        for seg_len in range(1, 4):
            if direction == 0:
                p = tour[(pos[a] - 1) % n]
                e = tour[(pos[a] + seg_len - 1) % n]
                nx = tour[(pos[a] + seg_len) % n]
                s1 = a
            else:
                p = tour[(pos[a] + 1) % n]
                e = tour[(pos[a] - seg_len + 1) % n]
                nx = tour[(pos[a] - seg_len) % n]
                s1 = e
            if _is_fixed(p, a, fa, fb) or _is_fixed(e, nx, fa, fb):
                continue
            g0 = cost[p, a] + cost[e, nx] - cost[p, nx]
            if g0 <= _EPS:
                continue
            i0 = pos[s1]
            for kk in range(k_near):
                c = neigh[a, kk]
                g1 = g0 - cost[a, c]
                if g1 <= _EPS:
                    break
                if (pos[c] - i0) % n < seg_len:
                    continue                                  # c inside the segment
                for side in range(2):
                    if side == 0:
                        c2 = tour[(pos[c] + 1) % n]
                    else:
                        c2 = tour[(pos[c] - 1) % n]
                    if (pos[c2] - i0) % n < seg_len or _is_fixed(c, c2, fa, fb):
                        continue
                    gain = g1 + cost[c, c2] - cost[e, c2]
                    if gain > _EPS:
                        # (x, y) with y = succ(x); a next to c, e next to c2
                        if side == 0:
                            x = c
                            rev = a != s1                     # a must come first after x
                        else:
                            x = c2
                            rev = a == s1                     # e first after x, a last
                        _move_segment(tour, pos, s1, seg_len, x, rev)
                        _push(queue, inq, ht, a)
                        _push(queue, inq, ht, e)
                        _push(queue, inq, ht, p)
                        _push(queue, inq, ht, nx)
                        _push(queue, inq, ht, c)
                        _push(queue, inq, ht, c2)
                        return gain
    return 0.0


@njit(cache=True)
def _local_search(cost, neigh, tour, pos, fa, fb, or_opt, queue, inq, ht) -> float:
    """Run until the queue of active nodes is empty; return the total gain."""
    n = len(tour)
    total = 0.0
    while ht[0] < ht[1]:
        a = queue[ht[0] % n]
        ht[0] += 1
        inq[a] = False
        while True:
            g = _improve_node(cost, neigh, tour, pos, a, fa, fb, or_opt, queue, inq, ht)
            if g <= 0.0:
                break
            total += g
    return total


@njit(cache=True)
def _double_bridge(cost, tour, pos, state, fa, fb, max_block, queue, inq, ht) -> float:
    """Swap two adjacent short blocks B, C after a random position: A B C D -> A C B D.

    Queues the six endpoints of the changed edges and returns the length change (inf when the cut
    would remove the fixed edge: then nothing changes).
    """
    n = len(tour)
    i = _randint(state, n)
    l1 = 1 + _randint(state, max_block)
    l2 = 1 + _randint(state, max_block)
    a_end = tour[i]
    b_start = tour[(i + 1) % n]
    b_end = tour[(i + l1) % n]
    c_start = tour[(i + l1 + 1) % n]
    c_end = tour[(i + l1 + l2) % n]
    d_start = tour[(i + l1 + l2 + 1) % n]
    if (_is_fixed(a_end, b_start, fa, fb) or _is_fixed(b_end, c_start, fa, fb)
            or _is_fixed(c_end, d_start, fa, fb)):
        return np.inf
    delta = (cost[a_end, c_start] + cost[c_end, b_start] + cost[b_end, d_start]
             - cost[a_end, b_start] - cost[b_end, c_start] - cost[c_end, d_start])
    buf = np.empty(l1 + l2, dtype=np.int64)
    for k in range(l2):
        buf[k] = tour[(i + l1 + 1 + k) % n]
    for k in range(l1):
        buf[l2 + k] = tour[(i + 1 + k) % n]
    for k in range(l1 + l2):
        dst = (i + 1 + k) % n
        tour[dst] = buf[k]
        pos[buf[k]] = dst
    for v in (a_end, b_start, b_end, c_start, c_end, d_start):
        _push(queue, inq, ht, v)
    return delta


@njit(cache=True)
def _ils(cost, neigh, tour, fa, fb, or_opt, max_kicks, state, accept) -> np.ndarray:
    """Local search, then ``max_kicks`` kicks each followed by local search.

    A kicked tour replaces the current one when it is longer by at most ``accept`` times the mean
    edge length of the best tour (0: only when not longer); the best tour seen is returned.
    """
    n = len(tour)
    tour = tour.copy()
    pos = np.empty(n, dtype=np.int64)
    for i in range(n):
        pos[tour[i]] = i
    queue = np.empty(n, dtype=np.int64)
    inq = np.zeros(n, dtype=np.bool_)
    ht = np.zeros(2, dtype=np.int64)
    while True:                       # sweeps over every node until one finds nothing: a reversal
        for i in range(n):            # can make a move feasible at nodes whose bits are off
            _push(queue, inq, ht, tour[i])
        if _local_search(cost, neigh, tour, pos, fa, fb, or_opt, queue, inq, ht) <= 0.0:
            break
    if n < 8 or max_kicks <= 0:
        return tour
    max_block = min(50, (n - 2) // 3)
    cur = tour.copy()
    cur_pos = pos.copy()
    best = tour.copy()
    cur_len = _tour_length(cost, tour)
    best_len = cur_len
    for _ in range(max_kicks):
        delta = _double_bridge(cost, tour, pos, state, fa, fb, max_block, queue, inq, ht)
        if delta == np.inf:
            continue
        delta -= _local_search(cost, neigh, tour, pos, fa, fb, or_opt, queue, inq, ht)
        if delta <= 0.0 or delta <= accept * best_len / n:
            cur[:] = tour
            cur_pos[:] = pos
            cur_len += delta
            if cur_len < best_len - 1e-9 * abs(best_len):
                best[:] = tour
                best_len = cur_len
        else:
            tour[:] = cur
            pos[:] = cur_pos
    return best


# ------------------------------------------------------------------------------------- public API
def neighbour_lists(cost: np.ndarray, k: int) -> np.ndarray:
    """int64[n, k']: the k' = min(k, n - 1) nearest other nodes of every node, nearest first."""
    n = len(cost)
    k = min(k, n - 1)
    if k <= 0:
        return np.zeros((n, 0), dtype=np.int64)
    masked = cost.copy()
    np.fill_diagonal(masked, np.inf)
    if k < n - 1:
        part = np.argpartition(masked, k - 1, axis=1)[:, :k]
    else:
        part = np.tile(np.arange(n), (n, 1))[~np.eye(n, dtype=bool)].reshape(n, n - 1)
    order = np.argsort(np.take_along_axis(masked, part, axis=1), axis=1, kind="stable")
    return np.ascontiguousarray(np.take_along_axis(part, order, axis=1), dtype=np.int64)


def tour_length(cost: np.ndarray, tour: np.ndarray) -> float:
    """Length of the closed tour under ``cost``."""
    tour = np.asarray(tour, dtype=np.int64)
    if len(tour) < 2:
        return 0.0
    return float(cost[tour, np.roll(tour, -1)].sum())


@njit(cache=True)
def _nearest_neighbour(cost: np.ndarray, first: int) -> np.ndarray:
    n = len(cost)
    tour = np.empty(n, dtype=np.int64)
    used = np.zeros(n, dtype=np.bool_)
    tour[0] = first
    used[first] = True
    for i in range(1, n):
        cur = tour[i - 1]
        best, best_d = -1, np.inf
        for j in range(n):
            if not used[j] and cost[cur, j] < best_d:
                best, best_d = j, cost[cur, j]
        tour[i] = best
        used[best] = True
    return tour


def nearest_neighbour_tour(cost: np.ndarray, first: int = 0) -> np.ndarray:
    """Nearest-neighbour tour from node ``first`` (ties to the lower index)."""
    cost = _check_cost(cost)
    return _nearest_neighbour(cost, int(first))


def _check_cost(cost: np.ndarray) -> np.ndarray:
    cost = np.ascontiguousarray(cost, dtype=np.float64)
    if cost.ndim != 2 or cost.shape[0] != cost.shape[1]:
        raise SolverError(f"local search: expected a square cost matrix, got shape {cost.shape}")
    if not np.isfinite(cost).all():
        raise SolverError("local search: cost matrix has NaN or infinite entries")
    return cost


def _check_tour(tour: np.ndarray, n: int) -> np.ndarray:
    tour = np.ascontiguousarray(tour, dtype=np.int64)
    if tour.shape != (n,) or not np.array_equal(np.sort(tour), np.arange(n)):
        raise SolverError(f"local search: tour must be a permutation of 0..{n - 1}")
    return tour


def improve_tour(cost: np.ndarray, tour: np.ndarray, *, max_kicks: int = 0, seed: int = 0,
                 fixed_edge: tuple[int, int] | None = None, neighbours: int = 10,
                 or_opt: bool = True, accept: float = 0.0) -> np.ndarray:
    """Improve a closed tour: 2-opt + Or-opt local search, then ``max_kicks`` double-bridge kicks.

    ``improve_tour(cost: float64[n, n], tour: int64[n], *, max_kicks=0, seed=0, fixed_edge=None,
    neighbours=10, or_opt=True, accept=0.0) -> int64[n]``

    Parameters
    ----------
    cost : symmetric (n, n) matrix of finite costs (any unit).
    tour : permutation of 0..n-1, the closed tour to start from.
    max_kicks : number of perturbations; 0 means local search only.
    seed : seed of the kick generator; the same seed gives the same tour.
    fixed_edge : (a, b), an edge of ``tour`` that no move removes (for open paths).
    neighbours : K, the candidate list size per node (``n - 1`` with ``or_opt=False`` is plain 2-opt
        to a true 2-opt local optimum).
    or_opt : also move segments of 1-3 nodes.
    accept : a kicked tour becomes the current one when it is longer by at most ``accept`` mean edge
        lengths (0: only when not longer); the best tour seen is returned either way.

    Raises
    ------
    SolverError : bad shapes, a tour that is not a permutation, a fixed edge not in the tour.
    """
    cost = _check_cost(cost)
    n = len(cost)
    tour = _check_tour(tour, n)
    if max_kicks < 0:
        raise SolverError(f"local search: expected max_kicks >= 0, got {max_kicks}")
    if not accept >= 0.0:
        raise SolverError(f"local search: expected accept >= 0, got {accept}")
    if neighbours < 1:
        raise SolverError(f"local search: expected neighbours >= 1, got {neighbours}")
    if n <= 3:
        return tour.copy()
    fa, fb = -1, -1
    if fixed_edge is not None:
        fa, fb = int(fixed_edge[0]), int(fixed_edge[1])
        i = int(np.flatnonzero(tour == fa)[0]) if 0 <= fa < n else -1
        if i < 0 or not (0 <= fb < n) or fb not in (tour[(i + 1) % n], tour[i - 1]):
            raise SolverError(f"local search: fixed edge ({fa}, {fb}) is not an edge of the tour")
    neigh = neighbour_lists(cost, neighbours)
    state = np.array([np.uint64(seed & 0xFFFFFFFFFFFFFFFF)], dtype=np.uint64)
    return _ils(cost, neigh, tour, fa, fb, bool(or_opt), int(max_kicks), state, float(accept))


def improve_path(cost: np.ndarray, path: np.ndarray, *, max_kicks: int = 0, seed: int = 0,
                 neighbours: int = 10, or_opt: bool = True, accept: float = 0.0) -> np.ndarray:
    """Improve an open path over all n nodes with fixed endpoints ``path[0]`` and ``path[-1]``.

    ``improve_path(cost: float64[n, n], path: int64[n], *, max_kicks=0, seed=0, neighbours=10,
    or_opt=True, accept=0.0) -> int64[n]``: same search as :func:`improve_tour` on the closed tour
    with the edge (path[-1], path[0]) fixed; the result starts at path[0] and ends at path[-1].
    """
    cost = _check_cost(cost)
    n = len(cost)
    path = _check_tour(path, n)
    if n <= 3:
        return path.copy()
    s, t = int(path[0]), int(path[-1])
    tour = improve_tour(cost, path, max_kicks=max_kicks, seed=seed, fixed_edge=(t, s),
                        neighbours=neighbours, or_opt=or_opt, accept=accept)
    tour = np.roll(tour, -int(np.flatnonzero(tour == s)[0]))
    if tour[-1] != t:
        tour[1:] = tour[1:][::-1]
    return tour
