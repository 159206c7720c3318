"""Iterated local search for the symmetric TSP, on a cost matrix or on points in the plane (numba).

The core used by the ``two-opt`` and ``ils`` solvers and reusable by planners:

``improve_tour(cost, tour, *, max_kicks=0, seed=0, fixed_edge=None, neighbours=10, or_opt=True,
accept=0.0, or3opt=False, stall_kicks=0) -> tour``
    ``cost`` float64[n, n] symmetric, ``tour`` int64[n] a permutation of 0..n-1 (a closed tour).
    Local search to a local optimum of 2-opt + Or-opt (segments of 1-3 nodes moved, either
    orientation; with ``or3opt`` also Or-3opt, the segment swap of sequential 3-opt, any length)
    over the ``neighbours`` nearest nodes of each node, with don't-look bits kept as a queue of
    active nodes. Then ``max_kicks`` perturbations, each a segment double-bridge
    near a random position (two adjacent short blocks swapped) followed by local search from the
    touched nodes only; a kick is kept when the tour is not longer (or longer by at most ``accept``
    mean edge lengths), else undone from a journal of the changed positions; the best tour seen is
    returned. ``max_kicks=0`` means local search only; ``stall_kicks`` > 0 stops once that many kicks
    in a row did not improve the best tour. Deterministic for a seed (own splitmix64 generator, no
    global state). ``fixed_edge=(a, b)`` is an edge that is in the input tour and that no move removes.

    :func:`optimise_points` also takes ``lk_depth`` (an LK step whose basis move is a sequential
    3-opt move evaluated from tour positions, in place of Or-3opt) and ``kick="bridge"`` (a double
    bridge of three adjacent blocks instead of the swap of two) and ``greedy_tail`` (the last fraction
    of the kicks accept only tours that are not longer).

``improve_path(cost, path, *, max_kicks=0, seed=0, ...) -> path``
    The same for an open path whose endpoints ``path[0]`` and ``path[-1]`` stay fixed: solved as the
    closed tour with the edge (path[-1], path[0]) fixed.

``optimise_points(xy, tour=None, *, ...) -> tour``
    The same search on points ``xy`` float64[n, 2] with Euclidean costs computed in the kernel (no
    n x n matrix): k-nearest-neighbour candidate lists from a k-d tree (scipy), a greedy-edge start
    tour when none is given, and an optional time limit checked between chunks of kicks.

All return a new int64 array, never longer than the input. Cost of one call on a matrix: the
neighbour lists, O(n^2) (argpartition), then O(n K) per local-search sweep; on points the lists cost
O(n log n) and the memory is O(n K).
"""

from __future__ import annotations

import time

import numpy as np

from uavai.errors import SolverError
from uavai.jit import borrow, njit
from uavai.routing.kernels.candidates import ALPHA_K, POOL, alpha_candidates
from uavai.routing.kernels.lk import _lk3opt
from uavai.routing.kernels.tour_arrays import (
    _EPS,
    _c,
    _is_fixed,
    _move2,
    _move_segment,
    _push,
    _put,
    _randint,
    _tour_length,
    _wrap,
)

__all__ = ["CANDIDATES", "KICKS", "improve_path", "improve_tour", "nearest_neighbour_tour", "neighbour_lists",
           "neighbour_lists_xy", "optimise_points", "search_candidates", "tour_length", "tour_length_xy"]

CANDIDATES = ("nearest", "alpha")
"""Candidate lists of :func:`optimise_points`: the K nearest points, or the 5 alpha-nearest
(:mod:`uavai.routing.kernels.candidates`)."""

KICKS = ("segment", "bridge", "walk")
"""Kicks of :func:`optimise_points`: two adjacent blocks swapped (A B C D -> A C B D, three edges
change: an Or-3opt move), three adjacent blocks in reverse order (A B C D E -> A D C B E, a
double bridge: four edges change), or a double bridge cut after a random node and the ends of three
random walks of :data:`WALK_STEPS` steps from it on the candidate lists (:func:`_walk_bridge`)."""

WALK_STEPS = 40
"""Steps of each random walk of the ``"walk"`` kick: at N = 1000 and about equal CPU (seeds 0-9), walks
of 20 steps (8 kicks per node) gave tours 0.094 % above the best known (median), 60 steps (5 per node)
0.057 %, 40 steps (6 per node) 0.039 % (docs/optimizer.md, "The random-walk kick")."""

TOUR_LISTS = ("array", "two-level")
"""Tours of :func:`optimise_points`: an array with a position per node, or a two-level doubly linked
list (:mod:`uavai.routing.kernels.two_level`)."""

KICK_BLOCK = 50
"""Blocks of a kick: 1 to 50 nodes each by default (``optimise_points(kick_block=)``; docs/optimizer.md,
ILS settings)."""

LK_BREADTH = 5
"""The LK step (``lk_depth`` > 0) scans the first 5 candidates of t2 at its first level, all K at
deeper levels (docs/optimizer.md, fourth round)."""

LK_WINDOW = 250
"""A non-closing 3-opt move of the LK step is applied only when t3 and t5 lie within 250 tour
positions of t2: its flips stay short on the array tour (docs/optimizer.md, fourth round; the default
of ``optimise_points(lk_window=)``)."""

# ------------------------------------------------------------------------------------- local search
@njit(cache=True)
def _or3opt(cost, xy, neigh, tour, pos, t1, t2, fa, fb, queue, inq, ht, jr, jn) -> float:
    """Or-3opt from the tour edge (t1, t2): the pure sequential 3-opt move (segment swap, no reversal).

    With t2 next to t1 (direction dr), t3 a neighbour of t2, t4 = the node after t3, t5 a neighbour
    of t4 between t2 and t3 and t6 the node after t5, the edges (t1, t2), (t3, t4), (t5, t6) are
    replaced by (t2, t3), (t4, t5), (t6, t1): t1 S1 S2 t4 -> t1 S2 S1 t4 with S1 = t2..t5 and
    S2 = t6..t3 (a segment of any length moved, both orientations kept). Applied as three 2-opt
    flips of the shorter sides. Returns the gain of the first improving move (0 if none).
    """
    n = len(tour)
    k_near = neigh.shape[1]
    if _is_fixed(t1, t2, fa, fb):
        return 0.0
    dr = 1 if tour[(pos[t1] + 1) % n] == t2 else -1
    d12 = _c(cost, xy, t1, t2)
    p2 = pos[t2]
    for k3 in range(k_near):
        t3 = neigh[t2, k3]
        g1 = d12 - _c(cost, xy, t2, t3)
        if g1 <= _EPS:
            break
        if t3 == t1:
            continue
        t4 = tour[(pos[t3] + dr) % n]
        if t4 == t1 or _is_fixed(t3, t4, fa, fb):
            continue
        off3 = ((pos[t3] - p2) * dr) % n
        d34 = _c(cost, xy, t3, t4)
        for k5 in range(k_near):
            t5 = neigh[t4, k5]
            g2 = g1 + d34 - _c(cost, xy, t4, t5)
            if g2 <= _EPS:
                break
            if ((pos[t5] - p2) * dr) % n >= off3:
                continue                                   # t5 must lie in t2 .. pred(t3)
            t6 = tour[(pos[t5] + dr) % n]
            if _is_fixed(t5, t6, fa, fb):
                continue
            gain = g2 + _c(cost, xy, t5, t6) - _c(cost, xy, t6, t1)
            if gain > _EPS:
                _move2(tour, pos, t1, t2, t3, t4, jr, jn)
                _move2(tour, pos, t1, t3, t6, t5, jr, jn)
                _move2(tour, pos, t3, t5, t2, t4, jr, jn)
                for v in (t1, t2, t3, t4, t5, t6):
                    _push(queue, inq, ht, v)
                return gain
    return 0.0


@njit(cache=True)
def _improve_node(cost, xy, neigh, dn, tour, pos, a, fa, fb, or_opt, or3, lko, queue, inq, ht, jr, jn, seg,
                  stk, added, touched) -> float:
    """Apply the first improving 2-opt, Or-3opt (when ``or3``) or Or-opt move around node ``a``;
    return its gain (0 if none)."""
    n = len(tour)
    k_near = neigh.shape[1]
    for direction in range(2):
        if direction == 0:
            a2 = tour[_wrap(pos[a] + 1, n)]
        else:
            a2 = tour[_wrap(pos[a] - 1, n)]
        if not _is_fixed(a, a2, fa, fb):
            # ---- 2-opt: new edge (a, c) replaces (a, a2); (c, c2) replaced by (a2, c2)
            d1 = _c(cost, xy, a, a2)
            for kk in range(k_near):
                c = neigh[a, kk]
                g1 = d1 - _c(cost, xy, a, c)
                if g1 <= _EPS:
                    break
                if direction == 0:
                    c2 = tour[_wrap(pos[c] + 1, n)]
                else:
                    c2 = tour[_wrap(pos[c] - 1, n)]
                if c == a2 or c2 == a or _is_fixed(c, c2, fa, fb):
                    continue
                gain = g1 + _c(cost, xy, c, c2) - _c(cost, xy, a2, c2)
                if gain > _EPS:
                    _move2(tour, pos, a, a2, c, c2, jr, jn)
                    _push(queue, inq, ht, a)
                    _push(queue, inq, ht, a2)
                    _push(queue, inq, ht, c)
                    _push(queue, inq, ht, c2)
                    return gain
        if not or_opt or n < 8:
            continue
        if lko[0] > 0:
            gain = _lk3opt(cost, xy, neigh, dn, tour, pos, a, a2, fa, fb, lko, queue, inq, ht, jr, jn,
                           stk, added, touched)
            if gain > 0.0:
                return gain
        elif or3:
            gain = _or3opt(cost, xy, neigh, tour, pos, a, a2, fa, fb, queue, inq, ht, jr, jn)
            if gain > 0.0:
                return gain
        # ---- Or-opt: the segment a..e (seg_len nodes in this direction) moves next to a neighbour c
        for seg_len in range(1, 4):
            if direction == 0:
                p = tour[_wrap(pos[a] - 1, n)]
                e = tour[_wrap(pos[a] + seg_len - 1, n)]
                nx = tour[_wrap(pos[a] + seg_len, n)]
                s1 = a
            else:
                p = tour[_wrap(pos[a] + 1, n)]
                e = tour[_wrap(pos[a] - seg_len + 1, n)]
                nx = tour[_wrap(pos[a] - seg_len, n)]
                s1 = e
            if _is_fixed(p, a, fa, fb) or _is_fixed(e, nx, fa, fb):
                continue
            g0 = _c(cost, xy, p, a) + _c(cost, xy, e, nx) - _c(cost, xy, p, nx)
            if g0 <= _EPS:
                continue
            i0 = pos[s1]
            for kk in range(k_near):
                c = neigh[a, kk]
                g1 = g0 - _c(cost, xy, a, c)
                if g1 <= _EPS:
                    break
                if _wrap(pos[c] - i0, n) < seg_len:
                    continue                                  # c inside the segment
                for side in range(2):
                    if side == 0:
                        c2 = tour[_wrap(pos[c] + 1, n)]
                    else:
                        c2 = tour[_wrap(pos[c] - 1, n)]
                    if _wrap(pos[c2] - i0, n) < seg_len or _is_fixed(c, c2, fa, fb):
                        continue
                    gain = g1 + _c(cost, xy, c, c2) - _c(cost, xy, e, c2)
                    if gain > _EPS:
                        # (x, y) with y = succ(x); a next to c, e next to c2
                        if side == 0:
                            x = c
                            rev = a != s1                     # a must come first after x
                        else:
                            x = c2
                            rev = a == s1                     # e first after x, a last
                        _move_segment(tour, pos, s1, seg_len, x, rev, seg, jr, jn)
                        _push(queue, inq, ht, a)
                        _push(queue, inq, ht, e)
                        _push(queue, inq, ht, p)
                        _push(queue, inq, ht, nx)
                        _push(queue, inq, ht, c)
                        _push(queue, inq, ht, c2)
                        return gain
    return 0.0


@njit(cache=True)
def _scratch(lko):
    """The scratch arrays of :func:`_local_search_run` (a segment, the LK step's undo stack and its
    touched nodes), allocated once per descent or chunk of kicks."""
    return (np.empty(3, dtype=np.int64), np.empty((3 * max(lko[0], 1), 4), dtype=np.int64),
            np.empty(1 + 4 * max(lko[0], 1), dtype=np.int64))


@njit(cache=True)
def _local_search_run(cost, xy, neigh, dn, tour, pos, fa, fb, or_opt, or3, lko, queue, inq, ht, jr, jn,
                      added, seg, stk, touched) -> float:
    """Run until the queue of active nodes is empty; return the total gain. Every array is borrowed
    (:func:`uavai.jit.borrow`: the kernels it calls count no references); ``seg``, ``stk``, ``touched``
    from :func:`_scratch`."""
    cost, xy, neigh, dn = borrow(cost), borrow(xy), borrow(neigh), borrow(dn)
    tour, pos, lko, queue, inq = borrow(tour), borrow(pos), borrow(lko), borrow(queue), borrow(inq)
    ht, jr, jn, added = borrow(ht), borrow(jr), borrow(jn), borrow(added)
    seg, stk, touched = borrow(seg), borrow(stk), borrow(touched)
    n = len(tour)
    total = 0.0
    while ht[0] < ht[1]:
        a = queue[ht[0] % n]
        ht[0] += 1
        inq[a] = False
        while True:
            g = _improve_node(cost, xy, neigh, dn, tour, pos, a, fa, fb, or_opt, or3, lko, queue, inq, ht,
                              jr, jn, seg, stk, added, touched)
            if g <= 0.0:
                break
            total += g
    return total


@njit(cache=True)
def _reverse_blocks(cost, xy, tour, pos, state, fa, fb, max_block, blocks, queue, inq, ht, jr, jn,
                    buf) -> float:
    """Reverse the order of ``blocks`` adjacent short blocks (1 to ``max_block`` nodes each) after a
    random position, each block keeping its orientation. Two blocks: A B C D -> A C B D, the segment
    swap (three edges change; itself an Or-3opt move). Three: A B C D E -> A D C B E, a double bridge
    (four edges change, a move that no sequential 3-opt move undoes).

    Queues the endpoints of the changed edges and returns the length change (inf when the cut would
    remove the fixed edge: then nothing changes). ``buf``: scratch of ``blocks * max_block`` entries.
    """
    n = len(tour)
    i = _randint(state, n)
    off = np.zeros(blocks + 1, dtype=np.int64)       # block j: positions i + 1 + off[j] .. i + off[j + 1]
    for j in range(blocks):
        off[j + 1] = off[j] + 1 + _randint(state, max_block)
    first = np.empty(blocks, dtype=np.int64)
    last = np.empty(blocks, dtype=np.int64)
    for j in range(blocks):
        first[j] = tour[(i + 1 + off[j]) % n]
        last[j] = tour[(i + off[j + 1]) % n]
    before = tour[i]
    after = tour[(i + off[blocks] + 1) % n]
    if _is_fixed(before, first[0], fa, fb) or _is_fixed(last[blocks - 1], after, fa, fb):
        return np.inf
    for j in range(blocks - 1):
        if _is_fixed(last[j], first[j + 1], fa, fb):
            return np.inf
    # the added edges, then the removed ones, in this order (the same sum, bit for bit, as written out)
    delta = _c(cost, xy, before, first[blocks - 1])
    for j in range(blocks - 1, 0, -1):
        delta += _c(cost, xy, last[j], first[j - 1])
    delta += _c(cost, xy, last[0], after)
    delta -= _c(cost, xy, before, first[0])
    for j in range(blocks - 1):
        delta -= _c(cost, xy, last[j], first[j + 1])
    delta -= _c(cost, xy, last[blocks - 1], after)
    m = 0
    for j in range(blocks - 1, -1, -1):
        for k in range(off[j + 1] - off[j]):
            buf[m] = tour[(i + 1 + off[j] + k) % n]
            m += 1
    for k in range(m):
        _put(tour, pos, (i + 1 + k) % n, buf[k], jr, jn)
    _push(queue, inq, ht, before)
    for j in range(blocks):
        _push(queue, inq, ht, first[j])
        _push(queue, inq, ht, last[j])
    _push(queue, inq, ht, after)
    return delta


@njit(cache=True)
def _walk_bridge(cost, xy, neigh, tour, pos, state, fa, fb, steps, queue, inq, ht, jr, jn, buf) -> float:
    """A double bridge whose four cut edges (x, succ(x)) start at a random node v and at the ends of
    three random walks of ``steps`` steps from v on the candidate lists (the "random-walk kick" of
    Applegate, Cook & Rohe 2003): the new edges join nodes near each other in the plane, however far
    apart they lie in the tour. The tour S0 S1 S2 S3 (cut after each of the four nodes) becomes
    S0 S3 S2 S1: the longest segment stays in place, the other three move (orientations kept).

    Queues the eight endpoints and returns the length change (inf when two cuts coincide or one
    would remove the fixed edge: then nothing changes). ``buf``: scratch of n entries."""
    n = len(tour)
    k = neigh.shape[1]
    v = np.int64(_randint(state, n))
    q = np.empty(4, dtype=np.int64)
    q[0] = pos[v]
    for j in range(1, 4):
        w = v
        for _ in range(steps):
            w = neigh[w, np.int64(_randint(state, k))]
        q[j] = pos[w]
    q.sort()
    for j in range(3):
        if q[j] == q[j + 1]:
            return np.inf
    ln = np.empty(4, dtype=np.int64)               # segment j: positions q[j] + 1 .. q[j + 1] (wrapping)
    for j in range(3):
        ln[j] = q[j + 1] - q[j]
    ln[3] = n - (q[3] - q[0])
    f = 0
    for j in range(1, 4):
        if ln[j] > ln[f]:
            f = j
    # after the kept segment f come the blocks f + 1, f + 2, f + 3 (mod 4); they become reversed in order
    first = np.empty(3, dtype=np.int64)
    last = np.empty(3, dtype=np.int64)
    for j in range(3):
        b = (f + 1 + j) % 4
        first[j] = tour[_wrap(q[b] + 1, n)]
        last[j] = tour[q[(b + 1) % 4]]
    start = q[(f + 1) % 4]
    before = tour[start]
    after = tour[_wrap(q[f] + 1, n)]
    if _is_fixed(before, first[0], fa, fb) or _is_fixed(last[2], after, fa, fb):
        return np.inf
    for j in range(2):
        if _is_fixed(last[j], first[j + 1], fa, fb):
            return np.inf
    delta = _c(cost, xy, before, first[2]) + _c(cost, xy, last[2], first[1]) \
        + _c(cost, xy, last[1], first[0]) + _c(cost, xy, last[0], after)
    delta -= _c(cost, xy, before, first[0]) + _c(cost, xy, last[0], first[1]) \
        + _c(cost, xy, last[1], first[2]) + _c(cost, xy, last[2], after)
    m = 0
    for j in range(2, -1, -1):
        b = (f + 1 + j) % 4
        p = _wrap(q[b] + 1, n)
        for _ in range(ln[b]):
            buf[m] = tour[p]
            m += 1
            p += 1
            if p == n:
                p = 0
    p = _wrap(start + 1, n)
    for kk in range(m):
        _put(tour, pos, p, buf[kk], jr, jn)
        p += 1
        if p == n:
            p = 0
    _push(queue, inq, ht, before)
    for j in range(3):
        _push(queue, inq, ht, first[j])
        _push(queue, inq, ht, last[j])
    _push(queue, inq, ht, after)
    return delta


@njit(cache=True)
def _descend(cost, xy, neigh, dn, tour, pos, fa, fb, or_opt, or3, lko) -> None:
    """Local search from every node, in sweeps until one finds nothing (a reversal can make a move
    feasible at a node whose bit is off; the last sweep makes the tour a true local optimum)."""
    n = len(tour)
    queue = np.empty(n, dtype=np.int64)
    inq = np.zeros(n, dtype=np.bool_)
    ht = np.zeros(2, dtype=np.int64)
    jr = np.empty(0, dtype=np.int64)
    jn = np.zeros(1, dtype=np.int64)
    added = np.zeros((n + 1 if lko[0] > 0 else 1, 3), dtype=np.int64)
    seg, stk, touched = _scratch(lko)
    while True:
        for i in range(n):
            _push(queue, inq, ht, tour[i])
        if _local_search_run(cost, xy, neigh, dn, tour, pos, fa, fb, or_opt, or3, lko, queue, inq, ht,
                             jr, jn, added, seg, stk, touched) <= 0.0:
            break


@njit(cache=True)
def _kicks(cost, xy, neigh, dn, tour, pos, cur, best, fa, fb, or_opt, or3, lko, n_kicks, stall_kicks,
           state, accept, stats, block, kick, accept_kicks) -> None:
    """Up to ``n_kicks`` kicks (blocks of 1..``block`` nodes), each followed by local search from the
    touched nodes (resumable).

    ``tour``/``pos`` hold the current tour (``cur`` a copy of it), ``best`` the best tour seen;
    ``stats`` = [kicks done, kicks since the best improved, current length, best length], updated.
    A kicked tour replaces the current one when it is longer by at most ``accept`` times the mean
    edge length of the best tour (0: only when not longer; from kick number ``accept_kicks`` + 1 on,
    counted over all chunks, only when not longer); else it is undone from the journal of
    changed positions. Stops early once ``stall_kicks`` (> 0) kicks in a row did not improve the best.
    """
    n = len(tour)
    max_block = min(block, (n - 2) // 3) if kick == 0 else min(block, (n - 2) // 4)
    if kick == 2:
        max_block = n // 3 + 1                       # the walk kick's scratch: n entries
    queue = np.empty(n, dtype=np.int64)
    inq = np.zeros(n, dtype=np.bool_)
    ht = np.zeros(2, dtype=np.int64)
    jr = np.empty(max(4096, 4 * n), dtype=np.int64)
    jn = np.zeros(1, dtype=np.int64)
    buf = np.empty(3 * max_block, dtype=np.int64)
    added = np.zeros((n + 1 if lko[0] > 0 else 1, 3), dtype=np.int64)
    seg, stk, touched = _scratch(lko)
    cur_len = stats[2]
    best_len = stats[3]
    for _ in range(n_kicks):
        if stall_kicks > 0 and stats[1] >= stall_kicks:
            break
        stats[0] += 1
        stats[1] += 1
        jn[0] = 0
        if kick == 2:
            delta = _walk_bridge(cost, xy, neigh, tour, pos, state, fa, fb, WALK_STEPS, queue, inq, ht, jr,
                                 jn, buf)
        else:
            delta = _reverse_blocks(cost, xy, tour, pos, state, fa, fb, max_block, 2 if kick == 0 else 3,
                                    queue, inq, ht, jr, jn, buf)
        if delta == np.inf:
            continue
        delta -= _local_search_run(cost, xy, neigh, dn, tour, pos, fa, fb, or_opt, or3, lko, queue, inq, ht,
                                   jr, jn, added, seg, stk, touched)
        full = jn[0] > len(jr)
        if delta <= 0.0 or (stats[0] <= accept_kicks and delta <= accept * best_len / n):
            if full:
                for qq in range(n):
                    cur[qq] = tour[qq]
            else:
                for k in range(jn[0]):
                    cur[jr[k]] = tour[jr[k]]
            cur_len += delta
            if cur_len < best_len - 1e-9 * abs(best_len):
                for qq in range(n):
                    best[qq] = tour[qq]
                best_len = cur_len
                stats[1] = 0
        else:
            if full:
                for i in range(n):
                    tour[i] = cur[i]
                    pos[cur[i]] = i
            else:
                for k in range(jn[0]):
                    p = jr[k]
                    tour[p] = cur[p]
                    pos[cur[p]] = p
    stats[2] = cur_len
    stats[3] = best_len


@njit(cache=True)
def _greedy(cost, xy, neigh, fa, fb) -> np.ndarray:
    """Greedy-edge tour: candidate edges (node, K nearest) shortest first, each taken when both ends
    have degree < 2 and it closes no cycle (the fixed edge first); the fragments are then chained
    by nearest free endpoint."""
    n = len(neigh)
    k = neigh.shape[1]
    m = n * k
    eu = np.empty(m, dtype=np.int64)
    ev = np.empty(m, dtype=np.int64)
    el = np.empty(m)
    for i in range(n):
        for kk in range(k):
            eu[i * k + kk] = i
            ev[i * k + kk] = neigh[i, kk]
            el[i * k + kk] = _c(cost, xy, i, neigh[i, kk])
    order = np.argsort(el, kind="mergesort")
    deg = np.zeros(n, dtype=np.int64)
    adj = np.full((n, 2), -1, dtype=np.int64)
    root = np.arange(n)
    if fa >= 0:
        adj[fa, 0] = fb
        adj[fb, 0] = fa
        deg[fa] = 1
        deg[fb] = 1
        root[fb] = fa
    for q in range(m):
        u = eu[order[q]]
        v = ev[order[q]]
        if deg[u] >= 2 or deg[v] >= 2:
            continue
        ru = u
        while root[ru] != ru:
            root[ru] = root[root[ru]]
            ru = root[ru]
        rv = v
        while root[rv] != rv:
            root[rv] = root[root[rv]]
            rv = root[rv]
        if ru == rv:
            continue
        root[ru] = rv
        adj[u, deg[u]] = v
        adj[v, deg[v]] = u
        deg[u] += 1
        deg[v] += 1
    ends = np.empty(n, dtype=np.int64)
    n_ends = 0
    for i in range(n):
        if deg[i] < 2:
            ends[n_ends] = i
            n_ends += 1
    tour = np.empty(n, dtype=np.int64)
    seen = np.zeros(n, dtype=np.bool_)
    e = ends[0] if n_ends > 0 else 0
    filled = 0
    while True:
        prev = -1
        v = e
        while True:
            tour[filled] = v
            filled += 1
            seen[v] = True
            nxt = adj[v, 0] if adj[v, 0] != prev else adj[v, 1]
            if nxt < 0 or seen[nxt]:
                break
            prev = v
            v = nxt
        if filled >= n:
            break
        best = -1
        best_d = np.inf
        for q in range(n_ends):
            u = ends[q]
            if not seen[u]:
                d = _c(cost, xy, v, u)
                if d < best_d:
                    best_d = d
                    best = u
        e = best
    return tour


@njit(cache=True)
def _nearest_neighbour(cost: np.ndarray, xy: np.ndarray, first: int) -> np.ndarray:
    """Nearest-neighbour tour from ``first`` on the costs ``_c(cost, xy, i, j)``: the points ``xy``
    when they have rows (no n x n table), else the table ``cost``; ties to the lower index."""
    n = xy.shape[0] if xy.shape[0] > 0 else len(cost)
    tour = np.empty(n, dtype=np.int64)
    used = np.zeros(n, dtype=np.bool_)
    tour[0] = first
    used[first] = True
    for i in range(1, n):
        cur = tour[i - 1]
        best, best_d = -1, np.inf
        for j in range(n):
            if not used[j]:
                d = _c(cost, xy, cur, j)
                if d < best_d:
                    best, best_d = j, d
        tour[i] = best
        used[best] = True
    return tour


# ------------------------------------------------------------------------------------- public API
#: Up to this many nodes :func:`neighbour_lists` sorts every row (one stable sort: faster than a partial
#: selection and two gathers for small tables, e.g. a fleet's routes; ties to the lower index).
FULL_SORT_TO = 48


def neighbour_lists(cost: np.ndarray, k: int) -> np.ndarray:
    """int64[n, k']: the k' = min(k, n - 1) nearest other nodes of every node, nearest first."""
    n = len(cost)
    k = min(k, n - 1)
    if k <= 0:
        return np.zeros((n, 0), dtype=np.int64)
    masked = cost.copy()
    np.fill_diagonal(masked, np.inf)
    if n <= FULL_SORT_TO:
        return np.ascontiguousarray(np.argsort(masked, axis=1, kind="stable")[:, :k], dtype=np.int64)
    if k < n - 1:
        part = np.argpartition(masked, k - 1, axis=1)[:, :k]
    else:
        part = np.tile(np.arange(n), (n, 1))[~np.eye(n, dtype=bool)].reshape(n, n - 1)
    order = np.argsort(np.take_along_axis(masked, part, axis=1), axis=1, kind="stable")
    return np.ascontiguousarray(np.take_along_axis(part, order, axis=1), dtype=np.int64)


#: Up to this many points the candidate lists come from the full distance table (numpy), beyond it
#: from a k-d tree (scipy, whose import alone costs 0.2-0.3 s).
KD_TREE_FROM = 400


def neighbour_lists_xy(xy: np.ndarray, k: int) -> np.ndarray:
    """int64[n, k']: the k' = min(k, n - 1) nearest other points of every point, nearest first (ties
    to the lower index up to :data:`KD_TREE_FROM` points, where the full table is sorted; a k-d tree
    beyond)."""
    xy = np.ascontiguousarray(xy, dtype=np.float64)
    n = len(xy)
    k = min(k, n - 1)
    if k <= 0:
        return np.zeros((n, 0), dtype=np.int64)
    if n <= KD_TREE_FROM:
        d2 = (xy[:, None, 0] - xy[None, :, 0]) ** 2 + (xy[:, None, 1] - xy[None, :, 1]) ** 2
        np.fill_diagonal(d2, np.inf)
        return np.ascontiguousarray(np.argsort(d2, axis=1, kind="stable")[:, :k], dtype=np.int64)
    from scipy.spatial import cKDTree

    _, idx = cKDTree(xy).query(xy, k=k + 1)
    idx = np.asarray(idx, dtype=np.int64).reshape(n, k + 1)
    own = idx == np.arange(n)[:, None]
    own[~own.any(axis=1), -1] = True             # duplicate points: the point itself may be missing
    return np.ascontiguousarray(idx[~own].reshape(n, k))


def tour_length(cost: np.ndarray, tour: np.ndarray) -> float:
    """Length of the closed tour under ``cost``."""
    tour = np.asarray(tour, dtype=np.int64)
    if len(tour) < 2:
        return 0.0
    return float(cost[tour, np.roll(tour, -1)].sum())


def tour_length_xy(xy: np.ndarray, tour: np.ndarray) -> float:
    """Euclidean length of the closed tour over the points ``xy``."""
    tour = np.asarray(tour, dtype=np.int64)
    if len(tour) < 2:
        return 0.0
    seg = xy[np.roll(tour, -1)] - xy[tour]
    return float(np.sqrt(np.einsum("ij,ij->i", seg, seg)).sum())


def nearest_neighbour_tour(cost: np.ndarray, first: int = 0) -> np.ndarray:
    """Nearest-neighbour tour from node ``first`` (ties to the lower index)."""
    cost = _check_cost(cost)
    return _nearest_neighbour(cost, _NO_POINTS, int(first))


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


def _check_options(max_kicks: int, accept: float, neighbours: int, stall_kicks: int) -> None:
    if max_kicks < 0:
        raise SolverError(f"local search: expected max_kicks >= 0, got {max_kicks}")
    if not accept >= 0.0:
        raise SolverError(f"local search: expected accept >= 0, got {accept}")
    if neighbours < 1:
        raise SolverError(f"local search: expected neighbours >= 1, got {neighbours}")
    if stall_kicks < 0:
        raise SolverError(f"local search: expected stall_kicks >= 0, got {stall_kicks}")


def _fixed(tour: np.ndarray, fixed_edge: tuple[int, int] | None) -> tuple[int, int]:
    if fixed_edge is None:
        return -1, -1
    n = len(tour)
    fa, fb = int(fixed_edge[0]), int(fixed_edge[1])
    i = int(np.flatnonzero(tour == fa)[0]) if 0 <= fa < n else -1
    if i < 0 or not (0 <= fb < n) or fb not in (tour[(i + 1) % n], tour[i - 1]):
        raise SolverError(f"local search: fixed edge ({fa}, {fb}) is not an edge of the tour")
    return fa, fb


def _search(cost: np.ndarray, xy: np.ndarray, neigh: np.ndarray, tour: np.ndarray, fa: int, fb: int, *,
            or_opt: bool, or3: bool, max_kicks: int, stall_kicks: int, seed: int, accept: float,
            deadline: float | None = None, lko: np.ndarray | None = None, kick: int = 0,
            block: int = 50, greedy_tail: float = 0.0) -> np.ndarray:
    """Local search, then the kicks in chunks (the same tour whatever the chunking), stopped by
    ``max_kicks``, ``stall_kicks`` or ``deadline`` (``time.perf_counter`` value, checked per chunk)."""
    n = len(tour)
    lko = np.zeros(3, dtype=np.int64) if lko is None else lko
    tour = tour.copy()
    pos = np.empty(n, dtype=np.int64)
    pos[tour] = np.arange(n)
    dn = _cand_dist(cost, xy, neigh) if lko[0] > 0 else _NO_COST
    _descend(cost, xy, neigh, dn, tour, pos, fa, fb, or_opt, or3, lko)
    if n < 8 or max_kicks <= 0 or (deadline is not None and time.perf_counter() >= deadline):
        return tour
    state = np.array([np.uint64(seed & 0xFFFFFFFFFFFFFFFF)], dtype=np.uint64)
    length = _tour_length(cost, xy, tour)
    stats = np.array([0.0, 0.0, length, length])
    cur = tour.copy()
    best = tour.copy()
    chunk = max_kicks if deadline is None else max(20, 200_000 // n)
    accept_kicks = max_kicks - round(greedy_tail * max_kicks)
    while stats[0] < max_kicks:
        before = stats[0]
        _kicks(cost, xy, neigh, dn, tour, pos, cur, best, fa, fb, or_opt, or3, lko,
               int(min(chunk, max_kicks - stats[0])), stall_kicks, state, accept, stats, block, kick,
               accept_kicks)
        if stats[0] == before or (deadline is not None and time.perf_counter() >= deadline):
            break
    return best


def _cand_dist(cost: np.ndarray, xy: np.ndarray, neigh: np.ndarray) -> np.ndarray:
    """float64[n, K]: the cost of the edge (i, neigh[i, k]), computed as :func:`_c` computes it (the
    same number, bit for bit), read by the LK step instead of a square root per candidate."""
    if xy.shape[0] > 0:
        dx = xy[:, None, 0] - xy[neigh, 0]
        dy = xy[:, None, 1] - xy[neigh, 1]
        return np.sqrt(dx * dx + dy * dy)
    return np.ascontiguousarray(np.take_along_axis(cost, neigh, axis=1))


_NO_POINTS = np.zeros((0, 2))
_NO_COST = np.zeros((0, 0))


def _points_or_table(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(cost, points) for the kernels: up to :data:`KD_TREE_FROM` points the table of the distances
    computed as the kernel computes each one (one lookup per edge instead of the arithmetic: the same
    numbers, bit for bit, so the same tour; 7-20 % less CPU compiled, twice as fast interpreted),
    beyond it the points (costs computed in the kernel, no n x n array)."""
    if len(xy) > KD_TREE_FROM:
        return _NO_COST, xy
    dx = xy[:, None, 0] - xy[None, :, 0]
    dy = xy[:, None, 1] - xy[None, :, 1]
    return np.sqrt(dx * dx + dy * dy), _NO_POINTS


def improve_tour(cost: np.ndarray, tour: np.ndarray, *, max_kicks: int = 0, seed: int = 0,
                 fixed_edge: tuple[int, int] | None = None, neighbours: int = 10,
                 or_opt: bool = True, accept: float = 0.0, or3opt: bool = False,
                 stall_kicks: int = 0) -> np.ndarray:
    """Improve a closed tour: 2-opt (or LK chains) + Or-opt local search, then double-bridge kicks.

    ``improve_tour(cost: float64[n, n], tour: int64[n], *, max_kicks=0, seed=0, fixed_edge=None,
    neighbours=10, or_opt=True, accept=0.0, or3opt=False, stall_kicks=0) -> int64[n]``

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
    or3opt : also Or-3opt moves (with ``or_opt``): a segment of any length moved elsewhere.
    stall_kicks : > 0: stop after this many kicks in a row without a better tour.

    Raises
    ------
    SolverError : bad shapes, a tour that is not a permutation, a fixed edge not in the tour.
    """
    cost = _check_cost(cost)
    n = len(cost)
    tour = _check_tour(tour, n)
    _check_options(max_kicks, accept, neighbours, stall_kicks)
    if n <= 3:
        return tour.copy()
    fa, fb = _fixed(tour, fixed_edge)
    neigh = neighbour_lists(cost, neighbours)
    return _search(cost, _NO_POINTS, neigh, tour, fa, fb, or_opt=bool(or_opt), or3=bool(or3opt),
                   max_kicks=int(max_kicks), stall_kicks=int(stall_kicks), seed=int(seed),
                   accept=float(accept))


@njit(cache=True)
def _descend_small(cost, k):
    """:func:`descend_from_order` of a table of at most :data:`FULL_SORT_TO` nodes in one compiled call:
    the candidate lists (those of :func:`neighbour_lists`: the ``k`` nearest of each row, ties to the
    lower index, as a stable sort orders them; kept by insertion in one pass over the row, a sort of
    every row cost 11 % of the fleet's CPU at 100 hotspots and 4 UAVs), the descent of :func:`_search`
    without kicks, the rotation to node 0."""
    n = len(cost)
    neigh = np.empty((n, k), dtype=np.int64)
    near = np.empty(k)
    for i in range(n):
        m = 0
        for qq in range(n):
            if qq == i:
                continue
            d = cost[i, qq]
            if m == k and not d < near[k - 1]:
                continue
            p = m if m < k else k - 1                  # insert after every entry <= d (ties: earlier first)
            while p > 0 and near[p - 1] > d:
                near[p] = near[p - 1]
                neigh[i, p] = neigh[i, p - 1]
                p -= 1
            near[p] = d
            neigh[i, p] = qq
            if m < k:
                m += 1
    tour = np.arange(n)
    pos = np.arange(n)
    _descend(cost, np.zeros((0, 2)), neigh, np.zeros((0, 0)), tour, pos, -1, -1, True, False,
             np.zeros(3, dtype=np.int64))
    z = 0
    while tour[z] != 0:
        z += 1
    out = np.empty(n, dtype=np.int64)
    for j in range(n):
        out[j] = tour[_wrap(z + j, n)]
    return out


def descend_from_order(cost: np.ndarray, neighbours: int = 10) -> np.ndarray:
    """The local search of :func:`improve_tour` (no kicks, default moves) on the closed tour 0, 1, ...,
    n - 1 of a finite symmetric ``cost``, rotated to start at node 0; for internal callers that build
    ``cost`` themselves (a fleet's routes, thousands of small tables per search): no input checks.
    Up to :data:`FULL_SORT_TO` nodes in one compiled call (:func:`_descend_small`: the same lists and
    search, so the same tour; seven NumPy calls around a 20-80 us search cost 60-90 us of Python)."""
    n = len(cost)
    if n <= 3:
        return np.arange(n, dtype=np.int64)
    if n <= FULL_SORT_TO:
        return _descend_small(np.ascontiguousarray(cost, dtype=np.float64), min(neighbours, n - 1))
    tour = _search(cost, _NO_POINTS, neighbour_lists(cost, neighbours), np.arange(n, dtype=np.int64), -1, -1,
                   or_opt=True, or3=False, max_kicks=0, stall_kicks=0, seed=0, accept=0.0)
    z = int(np.flatnonzero(tour == 0)[0])
    return np.concatenate((tour[z:], tour[:z]))


def improve_path(cost: np.ndarray, path: np.ndarray, *, max_kicks: int = 0, seed: int = 0,
                 neighbours: int = 10, or_opt: bool = True, accept: float = 0.0, or3opt: bool = False,
                 stall_kicks: int = 0) -> np.ndarray:
    """Improve an open path over all n nodes with fixed endpoints ``path[0]`` and ``path[-1]``.

    ``improve_path(cost: float64[n, n], path: int64[n], *, max_kicks=0, seed=0, neighbours=10,
    or_opt=True, accept=0.0, or3opt=False, stall_kicks=0) -> int64[n]``: same search as
    :func:`improve_tour` on the closed tour with the edge (path[-1], path[0]) fixed; the result starts
    at path[0] and ends at path[-1].
    """
    cost = _check_cost(cost)
    n = len(cost)
    path = _check_tour(path, n)
    if n <= 3:
        return path.copy()
    s, t = int(path[0]), int(path[-1])
    tour = improve_tour(cost, path, max_kicks=max_kicks, seed=seed, fixed_edge=(t, s),
                        neighbours=neighbours, or_opt=or_opt, accept=accept, or3opt=or3opt,
                        stall_kicks=stall_kicks)
    return _open(tour, s, t)


def _open(tour: np.ndarray, s: int, t: int) -> np.ndarray:
    """The closed tour holding the edge (t, s) as the path s -> ... -> t."""
    tour = np.roll(tour, -int(np.flatnonzero(tour == s)[0]))
    if tour[-1] != t:
        tour[1:] = tour[1:][::-1]
    return tour


def search_candidates(xy: np.ndarray, pool: np.ndarray, k: int = ALPHA_K) -> np.ndarray:
    """int64[n, k]: the ``k`` alpha-nearest nodes of every point
    (:func:`uavai.routing.kernels.candidates.alpha_candidates` on the nearest-point lists ``pool``), each row
    ordered nearest first: the kernels stop scanning a list at the first candidate farther than the
    edge a move would remove."""
    cand = alpha_candidates(xy, pool, k).cand
    d = np.hypot(*(xy[cand] - xy[:, None, :]).transpose(2, 0, 1))
    return np.ascontiguousarray(np.take_along_axis(cand, np.argsort(d, axis=1, kind="stable"), axis=1))


def optimise_points(xy: np.ndarray, tour: np.ndarray | None = None, *, max_kicks: int = 0,
                    seed: int = 0, fixed_edge: tuple[int, int] | None = None, neighbours: int = 10,
                    or_opt: bool = True, accept: float = 0.0, or3opt: bool = False, stall_kicks: int = 0,
                    time_limit_s: float | None = None, candidates: str = "nearest", lk_depth: int = 0,
                    kick: str = "segment", greedy_tail: float = 0.0,
                    kick_block: int | None = None, tour_list: str = "array",
                    lk_window: int | None = None) -> np.ndarray:
    """:func:`improve_tour` on points: Euclidean costs computed in the kernel, no n x n matrix.

    ``optimise_points(xy: float64[n, 2], tour: int64[n] | None = None, *, ..., time_limit_s=None)
    -> int64[n]``. Candidate lists: the ``neighbours`` nearest points from a k-d tree. ``tour=None``:
    a greedy-edge start (holding ``fixed_edge`` when given, an edge of the result either way).
    ``time_limit_s`` stops the kicks at the first chunk boundary after it (the local search from the
    start tour always runs to its end); then the tour depends on the machine's speed.
    ``candidates="alpha"``: the search's lists are the 5 alpha-nearest nodes
    (:func:`search_candidates`) instead of the ``neighbours`` nearest (the greedy start still uses the
    nearest).

    ``lk_depth`` > 0: instead of Or-3opt (``or3opt`` is then ignored), an LK step whose basis move is a
    sequential 3-opt move evaluated from tour positions (:func:`_lk3opt`: every valid reconnection,
    reversals included, the first with a gain taken; else the best non-closing one applied and the
    chain continued, at most ``lk_depth`` 3-opt moves, undone when it does not close with a gain).
    ``kick``: ``"segment"`` (two adjacent blocks of 1-50 nodes swapped, the default) or ``"bridge"``
    (three adjacent blocks of 1-50 nodes in reverse order, a double bridge) or ``"walk"`` (a double
    bridge cut after a random node and the ends of three random walks of :data:`WALK_STEPS` steps from
    it on the candidate lists: near nodes in the plane, anywhere in the tour; ``kick_block`` unused;
    :data:`KICKS`).
    ``greedy_tail`` in [0, 1]: the last ``round(greedy_tail * max_kicks)`` kicks keep a kicked tour
    only when it is not longer (``accept`` = 0 for them): the walk ends in a descent from its current
    tour (counted on ``max_kicks``; a time limit or the stall rule may stop the kicks before it).
    ``kick_block``: the blocks of a kick have 1 to ``kick_block`` nodes (None: :data:`KICK_BLOCK`).
    ``tour_list="two-level"`` (with ``lk_depth`` > 0 and ``kick`` ``"bridge"`` or ``"walk"``): the
    same search on a two-level list tour (:mod:`uavai.routing.kernels.lk_two_level`): the LK step
    without :data:`LK_WINDOW`, flips in O(sqrt n); not the same tours.
    ``lk_window``: the LK step applies a non-closing move only when t3 and t5 lie within this many
    tour positions of t2 (None: :data:`LK_WINDOW`; 0: anywhere in the tour).

    ``xy`` may instead be a table (n, n + 1) of distances and a spare column (flights around no-fly
    zones, :func:`uavai.routing.prize.step.extended_table`): the same search on those costs (candidate lists
    from the table; ``candidates="alpha"``, which needs the points, is refused).
    """
    xy = np.ascontiguousarray(xy, dtype=np.float64)
    table = xy.ndim == 2 and xy.shape[1] != 2 and xy.shape[1] == xy.shape[0] + 1
    if xy.ndim != 2 or not (table or xy.shape[1] == 2) or not np.isfinite(xy).all():
        raise SolverError("local search: expected finite points of shape (n, 2)")
    if table and candidates == "alpha":
        raise SolverError("local search: the alpha-nearness candidates need straight-line distances"
                          " (points), not a table of flights around no-fly zones")
    _check_options(max_kicks, accept, neighbours, stall_kicks)
    if time_limit_s is not None and not time_limit_s > 0:
        raise SolverError(f"local search: expected time_limit_s > 0, got {time_limit_s}")
    if candidates not in CANDIDATES:
        raise SolverError(f"local search: expected candidates in {', '.join(CANDIDATES)}, got {candidates!r}")
    if isinstance(lk_depth, bool) or not isinstance(lk_depth, (int, np.integer)) or lk_depth < 0:
        raise SolverError(f"local search: expected lk_depth an integer >= 0, got {lk_depth!r}")
    if kick not in KICKS:
        raise SolverError(f"local search: expected kick in {', '.join(KICKS)}, got {kick!r}")
    if not 0.0 <= greedy_tail <= 1.0:
        raise SolverError(f"local search: expected greedy_tail in [0, 1], got {greedy_tail!r}")
    if kick_block is None:
        kick_block = KICK_BLOCK
    if tour_list not in TOUR_LISTS or (tour_list == "two-level" and (lk_depth == 0 or kick == "segment")):
        raise SolverError(f"local search: expected tour_list in {', '.join(TOUR_LISTS)} (two-level with"
                          f" lk_depth > 0 and a bridge or walk kick), got {tour_list!r}")
    if lk_window is None:
        lk_window = LK_WINDOW
    if isinstance(lk_window, bool) or not isinstance(lk_window, (int, np.integer)) or lk_window < 0:
        raise SolverError(f"local search: expected lk_window an integer >= 0, got {lk_window!r}")
    if isinstance(kick_block, bool) or not isinstance(kick_block, (int, np.integer)) or kick_block < 1:
        raise SolverError(f"local search: expected kick_block an integer >= 1, got {kick_block!r}")
    deadline = None if time_limit_s is None else time.perf_counter() + float(time_limit_s)
    n = len(xy)
    alpha = candidates == "alpha" and n > 3
    full = np.ascontiguousarray(xy[:, :n]) if table else _NO_COST
    neigh = neighbour_lists(full, neighbours) if table else \
        neighbour_lists_xy(xy, max(neighbours, POOL) if alpha else neighbours)
    pool, neigh = neigh, np.ascontiguousarray(neigh[:, :neighbours])
    if tour is None:
        fa, fb = (-1, -1) if fixed_edge is None else (int(fixed_edge[0]), int(fixed_edge[1]))
        if fixed_edge is not None and not (0 <= fa < n and 0 <= fb < n and fa != fb):
            raise SolverError(f"local search: fixed edge ({fa}, {fb}) is not a pair of nodes")
        cost, pts = (full, _NO_POINTS) if table else _points_or_table(xy)
        tour = _greedy(cost, pts, neigh, fa, fb) if n > 1 else np.arange(n, dtype=np.int64)
    else:
        tour = _check_tour(tour, n)
    if n <= 3:
        return tour.copy()
    fa, fb = _fixed(tour, fixed_edge)
    if alpha:
        neigh = search_candidates(xy, pool)
    # Renumber the nodes in the order of the start tour: nodes close in the tour (and so mostly in
    # the plane) get close ids, so the kernel reads its arrays from nearby memory. The search depends
    # on distances and tour positions only, so it makes the same moves: the same tour, sooner.
    inv = np.empty(n, dtype=np.int64)
    inv[tour] = np.arange(n)
    if table:
        cost, pts = np.ascontiguousarray(full[np.ix_(tour, tour)]), _NO_POINTS
    else:
        cost, pts = _points_or_table(np.ascontiguousarray(xy[tour]))
    if tour_list == "two-level":
        from uavai.routing.kernels import lk_two_level

        nb = np.ascontiguousarray(inv[neigh[tour]])
        out = lk_two_level.search(cost, pts, nb, _cand_dist(cost, pts, nb), np.arange(n, dtype=np.int64),
                                  int(inv[fa]) if fa >= 0 else -1, int(inv[fb]) if fb >= 0 else -1,
                                  lko=np.array([lk_depth, LK_BREADTH, 0], dtype=np.int64),
                                  max_kicks=int(max_kicks), stall_kicks=int(stall_kicks), seed=int(seed),
                                  accept=float(accept), deadline=deadline, kick=KICKS.index(kick),
                                  block=int(kick_block), greedy_tail=float(greedy_tail))
        return tour[out]
    out = _search(cost, pts, np.ascontiguousarray(inv[neigh[tour]]),
                  np.arange(n, dtype=np.int64), int(inv[fa]) if fa >= 0 else -1,
                  int(inv[fb]) if fb >= 0 else -1, or_opt=bool(or_opt), or3=bool(or3opt),
                  max_kicks=int(max_kicks), stall_kicks=int(stall_kicks), seed=int(seed),
                  accept=float(accept), deadline=deadline,
                  lko=np.array([lk_depth, LK_BREADTH, lk_window], dtype=np.int64),
                  kick=KICKS.index(kick), block=int(kick_block), greedy_tail=float(greedy_tail))
    return tour[out]
