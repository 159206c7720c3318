"""The local search of :mod:`uavai.routing.kernels.local_search` on a two-level list tour
(:mod:`uavai.routing.kernels.two_level`, numba): 2-opt, the LK step and Or-opt over neighbour lists
with don't-look bits, then double-bridge kicks, with no window on the LK step's tentative moves.

The LK step is :func:`uavai.routing.kernels.lk._lk3opt` (a sequential 3-opt basis move, Lin &
Kernighan 1973, Helsgaun 2000 §5) with tour positions replaced by the list's ``between`` and every
reversal by :func:`two_level.flip` (O(sqrt n) where the array tour's costs O(n)): on the array tour a
non-closing move is applied only within ``LK_WINDOW`` positions of t2, here anywhere (Fredman et al.
1995 §3; LKH keeps its tour in this list for the same reason, Helsgaun 2000 §5.3). Or-opt moves a
segment of 1-3 nodes next to a candidate as two or three 2-opt moves. Every change is a 2-opt move
logged as its four nodes, so a rejected kick is undone by the inverse moves in reverse order.

Kicks: a double bridge of three adjacent blocks (A B C D E -> A D C B E, blocks of 1 to ``block``
nodes after a random node) or the random-walk double bridge (cut after a random node and the ends of
three random walks of ``WALK_STEPS`` steps from it on the candidate lists; Applegate, Cook & Rohe
2003), each as four 2-opt moves. Acceptance, greedy tail and stall rule as in ``local_search._kicks``.

The loops (``_descend_run``, ``_kicks_run``, ``_local_search_run``) borrow their arrays
(:func:`uavai.jit.borrow`), which their callers allocate and hold: the same tours, without numba's
atomic reference counts in every call they make (about 60 % of the CPU of the kicks at 5000 nodes
before, measured with ``perf``; docs/lab/2026-12-25-large-4.md).
"""

from __future__ import annotations

import time

import numpy as np

from uavai.jit import borrow, njit
from uavai.routing.kernels import two_level as tl
from uavai.routing.kernels.lk import _forbidden, _mark_added
from uavai.routing.kernels.tour_arrays import _EPS, _c, _is_fixed, _push, _randint, _tour_length

WALK_STEPS = 40
"""Steps of each random walk of the walk kick (``local_search.WALK_STEPS``)."""

KICK_BLOCK, KICK_WALK = 1, 2
"""The kicks, numbered as ``local_search.KICKS`` (0, the segment swap, is not offered here)."""


@njit(cache=True)
def _mv(nd, sg, flag, a, a2, b, b2, lg, ln) -> None:
    """2-opt move (``two_level.move2``) logged in ``lg`` (row ``ln[0]``; past its size: counted only)."""
    tl.move2(nd, sg, flag, a, a2, b, b2)
    k = ln[0]
    if k < len(lg):
        lg[k, 0], lg[k, 1], lg[k, 2], lg[k, 3] = a, a2, b, b2
    ln[0] = k + 1


@njit(cache=True)
def _undo(nd, sg, flag, lg, frm, to) -> None:
    """Undo the logged moves ``to - 1`` down to ``frm`` (each (a, a2, b, b2) by (a, b, a2, b2))."""
    for q in range(to - 1, frm - 1, -1):
        tl.move2(nd, sg, flag, lg[q, 0], lg[q, 2], lg[q, 1], lg[q, 3])


@njit(cache=True)
def _m3(nd, sg, flag, a, a2, b, b2, lg, ln, stk, ns) -> int:
    """:func:`_mv`, also pushed on the chain's own stack ``stk`` (row ``ns``); the new height."""
    _mv(nd, sg, flag, a, a2, b, b2, lg, ln)
    stk[ns, 0], stk[ns, 1], stk[ns, 2], stk[ns, 3] = a, a2, b, b2
    return ns + 1


@njit(cache=True)
def _apply3(nd, sg, flag, kind, t1, t2, t3, t4, t5, t6, lg, ln, stk, ns) -> int:
    """The sequential move of ``kind`` of :func:`_lk3opt` as 2-opt moves (``lk._apply3``); returns
    the new height of the chain's stack."""
    if kind == 0 or kind == 1 or kind == 2:
        ns = _m3(nd, sg, flag, t1, t2, t4, t3, lg, ln, stk, ns)
        if kind != 0:
            ns = _m3(nd, sg, flag, t1, t4, t6, t5, lg, ln, stk, ns)
    elif kind == 3:
        ns = _m3(nd, sg, flag, t1, t2, t3, t4, lg, ln, stk, ns)
        ns = _m3(nd, sg, flag, t1, t3, t6, t5, lg, ln, stk, ns)
        ns = _m3(nd, sg, flag, t3, t5, t2, t4, lg, ln, stk, ns)
    else:
        ns = _m3(nd, sg, flag, t1, t2, t6, t5, lg, ln, stk, ns)
        ns = _m3(nd, sg, flag, t2, t5, t3, t4, lg, ln, stk, ns)
    return ns


@njit(cache=True)
def _lk3opt(cost, xy, neigh, dn, nd, sg, flag, t1, t2, fa, fb, lko, queue, inq, ht, lg, ln, stk, added,
            touched) -> float:
    """The LK step of ``lk._lk3opt`` from the tour edge (t1, t2) on the two-level list: the same basis
    moves, kinds and gains, the offsets from t2 replaced by ``between`` along the direction of
    (t1, t2), no window (``lko`` = [depth, first-level breadth, unused]). A chain that does not close
    with a gain is undone (its 2-opt moves, kept on ``stk``, reversed in reverse order; they and their
    inverses leave the log, unless it overflowed) and 0 returned."""
    depth = lko[0]
    k_near = min(lko[1], neigh.shape[1])
    if _is_fixed(t1, t2, fa, fb):
        return 0.0
    g0 = _c(cost, xy, t1, t2)
    n = len(nd)
    start = ln[0]
    ns = 0
    added[n, 0] += 1
    touched[0] = t1
    n_touched = 1
    for level in range(depth):
        if level == 1:
            k_near = neigh.shape[1]
        last = level == depth - 1
        dr = 1 if tl.succ(nd, sg, t1) == t2 else -1
        touched[n_touched] = t2
        n_touched += 1
        open_g = _EPS
        o_kind = -1
        o3 = o4 = o5 = o6 = -1
        succ2 = tl.step(nd, sg, t2, dr)
        k2 = tl.key(nd, sg, t2)
        for k3 in range(k_near):
            t3 = neigh[t2, k3]
            g1 = g0 - dn[t2, k3]
            if g1 <= _EPS:
                break
            if t3 == t1 or t3 == succ2:
                continue
            k3k = tl.key(nd, sg, t3)
            ka, kc = (k2, k3k) if dr > 0 else (k3k, k2)
            for x4 in range(2):
                t4 = tl.step(nd, sg, t3, -dr if x4 == 0 else dr)
                if t4 == t1 or _forbidden(t3, t4, fa, fb, added):
                    continue
                g2 = g1 + _c(cost, xy, t3, t4)
                if x4 == 0 and g2 - _c(cost, xy, t4, t1) > _EPS:
                    _apply3(nd, sg, flag, 0, t1, t2, t3, t4, -1, -1, lg, ln, stk, ns)
                    for q in range(n_touched):
                        _push(queue, inq, ht, touched[q])
                    _push(queue, inq, ht, t3)
                    _push(queue, inq, ht, t4)
                    return g2 - _c(cost, xy, t4, t1)
                for k5 in range(k_near):
                    t5 = neigh[t4, k5]
                    g3 = g2 - dn[t4, k5]
                    if g3 <= _EPS:
                        break
                    if t5 == t3 or t5 == t1:
                        continue
                    in5 = tl.between_keys(ka, tl.key(nd, sg, t5), kc)    # t5 on t2 .. t3 (not t3)
                    for x6 in range(2):
                        if x4 == 0:
                            if in5 and x6 == 0:
                                kind = 1
                            elif not in5 and x6 == 1:
                                kind = 2
                            else:
                                continue
                        else:
                            if in5 and x6 == 0:
                                kind = 3
                            elif in5 and t5 != t2 and x6 == 1:
                                kind = 4
                            else:
                                continue
                        t6 = tl.step(nd, sg, t5, dr if x6 == 0 else -dr)
                        if t6 == t4 or _forbidden(t5, t6, fa, fb, added):
                            continue
                        g4 = g3 + _c(cost, xy, t5, t6)
                        gain = g4 - _c(cost, xy, t6, t1)
                        if gain > _EPS:
                            _apply3(nd, sg, flag, kind, t1, t2, t3, t4, t5, t6, lg, ln, stk, ns)
                            for q in range(n_touched):
                                _push(queue, inq, ht, touched[q])
                            for v in (t3, t4, t5, t6):
                                _push(queue, inq, ht, v)
                            return gain
                        if not last and g4 > open_g and g4 > dn[t6, 0] + _EPS:
                            open_g = g4
                            o_kind, o3, o4, o5, o6 = kind, t3, t4, t5, t6
        if o_kind < 0:
            break
        ns = _apply3(nd, sg, flag, o_kind, t1, t2, o3, o4, o5, o6, lg, ln, stk, ns)
        _mark_added(added, t2, o3)
        _mark_added(added, o4, o5)
        touched[n_touched], touched[n_touched + 1], touched[n_touched + 2] = o3, o4, o5
        n_touched += 3
        t2 = o6
        g0 = open_g
    for q in range(ns - 1, -1, -1):
        tl.move2(nd, sg, flag, stk[q, 0], stk[q, 2], stk[q, 1], stk[q, 3])
    if ln[0] <= len(lg):
        ln[0] = start
    return 0.0


@njit(cache=True)
def _or_move(nd, sg, flag, p, s1, se, x, rev, lg, ln) -> None:
    """Move the tour path s1..se (p = pred(s1)) between x and succ(x), reversed when ``rev``, as
    2-opt moves (orientation-free: each checks which way the tour runs)."""
    y = tl.succ(nd, sg, x)
    nx = tl.succ(nd, sg, se)
    if y == p:                                            # x p s1 .. se nx
        _mv(nd, sg, flag, x, p, se, nx, lg, ln)           # x se .. s1 p nx
        if not rev and s1 != se:
            _mv(nd, sg, flag, x, se, s1, p, lg, ln)       # x s1 .. se p nx
        return
    _mv(nd, sg, flag, p, s1, x, y, lg, ln)                # p x .. nx se .. s1 y
    if x != nx:
        _mv(nd, sg, flag, p, x, nx, se, lg, ln)           # p nx .. x se .. s1 y
    if not rev and s1 != se:
        _mv(nd, sg, flag, x, se, s1, y, lg, ln)           # p nx .. x s1 .. se y


@njit(cache=True)
def _improve_node(cost, xy, neigh, dn, nd, sg, flag, a, fa, fb, lko, queue, inq, ht, lg, ln, stk, added,
                  touched) -> float:
    """The first improving 2-opt, LK or Or-opt move around node ``a`` (``local_search._improve_node``
    with the LK step); its gain, 0 if none."""
    k_near = neigh.shape[1]
    for direction in range(2):
        dr = 1 if direction == 0 else -1
        a2 = tl.step(nd, sg, a, dr)
        if not _is_fixed(a, a2, fa, fb):
            d1 = _c(cost, xy, a, a2)
            for kk in range(k_near):
                c = neigh[a, kk]
                g1 = d1 - _c(cost, xy, a, c)
                if g1 <= _EPS:
                    break
                c2 = tl.step(nd, sg, c, dr)
                if c == a2 or c2 == a or _is_fixed(c, c2, fa, fb):
                    continue
                gain = g1 + _c(cost, xy, c, c2) - _c(cost, xy, a2, c2)
                if gain > _EPS:
                    _mv(nd, sg, flag, a, a2, c, c2, lg, ln)
                    _push(queue, inq, ht, a)
                    _push(queue, inq, ht, a2)
                    _push(queue, inq, ht, c)
                    _push(queue, inq, ht, c2)
                    return gain
        if lko[0] > 0:
            gain = _lk3opt(cost, xy, neigh, dn, nd, sg, flag, a, a2, fa, fb, lko, queue, inq, ht, lg, ln,
                           stk, added, touched)
            if gain > 0.0:
                return gain
        # ---- Or-opt: the segment a..e (seg_len nodes in direction dr) moves next to a neighbour c
        for seg_len in range(1, 4):
            p = tl.step(nd, sg, a, -dr)
            e = a
            m1 = -1
            for _ in range(seg_len - 1):
                e = tl.step(nd, sg, e, dr)
                if m1 < 0 and e != a:
                    m1 = e
            nx = tl.step(nd, sg, e, dr)
            if nx == p or nx == a or p == e:
                continue
            if _is_fixed(p, a, fa, fb) or _is_fixed(e, nx, fa, fb):
                continue
            g0 = _c(cost, xy, p, a) + _c(cost, xy, e, nx) - _c(cost, xy, p, nx)
            if g0 <= _EPS:
                continue
            for kk in range(k_near):
                c = neigh[a, kk]
                g1 = g0 - _c(cost, xy, a, c)
                if g1 <= _EPS:
                    break
                if c == a or c == e or c == m1:
                    continue                                  # c inside the segment
                for side in range(2):
                    c2 = tl.succ(nd, sg, c) if side == 0 else tl.pred(nd, sg, c)
                    if c2 == a or c2 == e or c2 == m1 or _is_fixed(c, c2, fa, fb):
                        continue
                    gain = g1 + _c(cost, xy, c, c2) - _c(cost, xy, e, c2)
                    if gain > _EPS:
                        # in tour order the segment is s1..se; it goes between x and succ(x)
                        s1, se = (a, e) if dr > 0 else (e, a)
                        if side == 0:
                            x = c
                            rev = a != s1
                        else:
                            x = c2
                            rev = a == s1
                        _or_move(nd, sg, flag, tl.pred(nd, sg, s1), s1, se, x, rev, lg, ln)
                        _push(queue, inq, ht, a)
                        _push(queue, inq, ht, e)
                        _push(queue, inq, ht, p)
                        _push(queue, inq, ht, nx)
                        _push(queue, inq, ht, c)
                        _push(queue, inq, ht, c2)
                        return gain
    return 0.0


@njit(cache=True)
def _local_search(cost, xy, neigh, dn, nd, sg, flag, fa, fb, lko, queue, inq, ht, lg, ln, added) -> float:
    """Run until the queue of active nodes is empty; return the total gain."""
    touched = np.empty(1 + 4 * max(lko[0], 1), dtype=np.int64)
    stk = np.empty((3 * max(lko[0], 1), 4), dtype=np.int64)
    return _local_search_run(cost, xy, neigh, dn, nd, sg, flag, fa, fb, lko, queue, inq, ht, lg, ln, added,
                             stk, touched)


@njit(cache=True)
def _local_search_run(cost, xy, neigh, dn, nd, sg, flag, fa, fb, lko, queue, inq, ht, lg, ln, added, stk,
                      touched) -> float:
    """:func:`_local_search` on its arrays and scratch (allocated by the caller, which holds them for
    the call), every array borrowed (:func:`uavai.jit.borrow`: no atomic reference counts in the loop
    and the kernels it calls)."""
    cost, xy, neigh, dn = borrow(cost), borrow(xy), borrow(neigh), borrow(dn)
    nd, sg, flag, lko = borrow(nd), borrow(sg), borrow(flag), borrow(lko)
    queue, inq, ht, lg, ln = borrow(queue), borrow(inq), borrow(ht), borrow(lg), borrow(ln)
    added, stk, touched = borrow(added), borrow(stk), borrow(touched)
    n = len(nd)
    total = 0.0
    while ht[0] < ht[1]:
        a = queue[ht[0] % n]
        ht[0] += 1
        inq[a] = False
        while True:
            g = _improve_node(cost, xy, neigh, dn, nd, sg, flag, a, fa, fb, lko, queue, inq, ht, lg, ln,
                              stk, added, touched)
            if g <= 0.0:
                break
            total += g
    return total


@njit(cache=True)
def _bridge(cost, xy, nd, sg, flag, q, fa, fb, queue, inq, ht, lg, ln) -> float:
    """The double bridge cutting after the nodes q[0..3] (in tour order): S0 S1 S2 S3 -> S0 S3 S2 S1,
    as four 2-opt moves; queues the eight endpoints, returns the length change (inf, and no change,
    when a cut would remove the fixed edge)."""
    f = np.empty(4, dtype=np.int64)
    for j in range(4):
        f[j] = tl.succ(nd, sg, q[j])
    for j in range(4):
        if _is_fixed(q[j], f[j], fa, fb):
            return np.inf
    q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
    f0, f1, f2, f3 = f[3], f[0], f[1], f[2]          # fj: the first node of segment Sj
    delta = _c(cost, xy, q0, f3) + _c(cost, xy, q3, f2) + _c(cost, xy, q2, f1) + _c(cost, xy, q1, f0)
    delta -= _c(cost, xy, q0, f1) + _c(cost, xy, q1, f2) + _c(cost, xy, q2, f3) + _c(cost, xy, q3, f0)
    _mv(nd, sg, flag, q0, f1, q3, f0, lg, ln)       # S0 S3' S2' S1'
    if f3 != q3:
        _mv(nd, sg, flag, q0, q3, f3, q2, lg, ln)   # S0 S3 S2' S1'
    if f2 != q2:
        _mv(nd, sg, flag, q3, q2, f2, q1, lg, ln)   # S0 S3 S2 S1'
    if f1 != q1:
        _mv(nd, sg, flag, q2, q1, f1, f0, lg, ln)   # S0 S3 S2 S1
    for j in range(4):
        _push(queue, inq, ht, q[j])
        _push(queue, inq, ht, f[j])
    return delta


@njit(cache=True)
def _kick(cost, xy, neigh, nd, sg, flag, state, fa, fb, kick, block, steps, queue, inq, ht, lg, ln) -> float:
    """One kick: the cut nodes of a block double bridge (``kick`` 1: after a random node v, then after
    three blocks of 1..``block`` nodes each) or of a walk double bridge (2: v and the ends of three
    random walks of ``steps`` steps from v), sorted in tour order, then :func:`_bridge`. Returns the
    length change (inf when two cuts coincide or one is the fixed edge: nothing changed)."""
    n = len(nd)
    q = np.empty(4, dtype=np.int64)
    v = np.int64(_randint(state, n))
    q[0] = v
    if kick == KICK_BLOCK:
        w = v
        for j in range(1, 4):
            for _ in range(1 + _randint(state, block)):
                w = tl.succ(nd, sg, w)
            q[j] = w
        if tl.between(nd, sg, tl.succ(nd, sg, v), v, q[3]):
            return np.inf                                    # the blocks wrapped around the tour
    else:
        k = neigh.shape[1]
        for j in range(1, 4):
            w = v
            for _ in range(steps):
                w = neigh[w, np.int64(_randint(state, k))]
            q[j] = w
        keys = np.empty(4, dtype=np.int64)
        for j in range(4):
            keys[j] = tl.key(nd, sg, q[j])
        order = np.argsort(keys)
        q = q[order]
        for j in range(3):
            if q[j] == q[j + 1]:
                return np.inf
    return _bridge(cost, xy, nd, sg, flag, q, fa, fb, queue, inq, ht, lg, ln)


@njit(cache=True)
def _descend(cost, xy, neigh, dn, nd, sg, flag, fa, fb, lko) -> None:
    """Local search from every node, in sweeps until one finds nothing (``local_search._descend``)."""
    n = len(nd)
    queue = np.empty(n, dtype=np.int64)
    inq = np.zeros(n, dtype=np.bool_)
    ht = np.zeros(2, dtype=np.int64)
    lg = np.empty((0, 4), dtype=np.int64)                 # the descent keeps no log
    ln = np.zeros(1, dtype=np.int64)
    added = np.zeros((n + 1, 3), dtype=np.int64)
    order = np.empty(n, dtype=np.int64)
    _descend_run(cost, xy, neigh, dn, nd, sg, flag, fa, fb, lko, queue, inq, ht, lg, ln, added, order)


@njit(cache=True)
def _descend_run(cost, xy, neigh, dn, nd, sg, flag, fa, fb, lko, queue, inq, ht, lg, ln, added,
                 order) -> None:
    """:func:`_descend`'s sweeps on its arrays and scratch (allocated by the caller), every array
    borrowed (:func:`uavai.jit.borrow`)."""
    cost, xy, neigh, dn = borrow(cost), borrow(xy), borrow(neigh), borrow(dn)
    nd, sg, flag, lko = borrow(nd), borrow(sg), borrow(flag), borrow(lko)
    queue, inq, ht, lg, ln = borrow(queue), borrow(inq), borrow(ht), borrow(lg), borrow(ln)
    added, order = borrow(added), borrow(order)
    n = len(nd)
    while True:
        tl.to_array(nd, sg, 0, order)
        for i in range(n):
            _push(queue, inq, ht, order[i])
        gain = _local_search(cost, xy, neigh, dn, nd, sg, flag, fa, fb, lko, queue, inq, ht, lg, ln, added)
        if gain <= 0.0:
            break
        if flag[0]:
            tl.rebuild(nd, sg, flag)


@njit(cache=True)
def _log_rows(n, depth) -> int:
    return max(4096, 4 * n + 3 * depth)


@njit(cache=True)
def _kicks(cost, xy, neigh, dn, nd, sg, flag, best, fa, fb, lko, n_kicks, stall_kicks, state, accept,
           stats, block, kick, accept_kicks) -> None:
    """Up to ``n_kicks`` kicks, each followed by local search from the touched nodes (resumable;
    ``local_search._kicks``): ``stats`` = [kicks done, kicks since the best improved, current length,
    best length]; a kicked tour is kept when not longer, or longer by at most ``accept`` mean edge
    lengths of the best tour until kick ``accept_kicks``, else undone from the log of its 2-opt
    moves (a kick whose log overflowed is kept: never seen, the log holding 4 n moves); ``best``
    (tour order from node 0) is written at each new best."""
    n = len(nd)
    queue = np.empty(n, dtype=np.int64)
    inq = np.zeros(n, dtype=np.bool_)
    ht = np.zeros(2, dtype=np.int64)
    lg = np.empty((_log_rows(n, lko[0]), 4), dtype=np.int64)
    ln = np.zeros(1, dtype=np.int64)
    added = np.zeros((n + 1, 3), dtype=np.int64)
    _kicks_run(cost, xy, neigh, dn, nd, sg, flag, best, fa, fb, lko, n_kicks, stall_kicks, state, accept,
               stats, block, kick, accept_kicks, queue, inq, ht, lg, ln, added)


@njit(cache=True)
def _kicks_run(cost, xy, neigh, dn, nd, sg, flag, best, fa, fb, lko, n_kicks, stall_kicks, state, accept,
               stats, block, kick, accept_kicks, queue, inq, ht, lg, ln, added) -> None:
    """:func:`_kicks` on its arrays and scratch (allocated by the caller), every array borrowed
    (:func:`uavai.jit.borrow`)."""
    cost, xy, neigh, dn = borrow(cost), borrow(xy), borrow(neigh), borrow(dn)
    nd, sg, flag, best, lko = borrow(nd), borrow(sg), borrow(flag), borrow(best), borrow(lko)
    state, stats = borrow(state), borrow(stats)
    queue, inq, ht, lg, ln = borrow(queue), borrow(inq), borrow(ht), borrow(lg), borrow(ln)
    added = borrow(added)
    n = len(nd)
    cur_len = stats[2]
    best_len = stats[3]
    for _ in range(n_kicks):
        if stall_kicks > 0 and stats[1] >= stall_kicks:
            break
        if flag[0]:
            tl.rebuild(nd, sg, flag)
        stats[0] += 1
        stats[1] += 1
        ln[0] = 0
        delta = _kick(cost, xy, neigh, nd, sg, flag, state, fa, fb, kick, block, WALK_STEPS, queue, inq, ht,
                      lg, ln)
        if delta == np.inf:
            continue
        delta -= _local_search(cost, xy, neigh, dn, nd, sg, flag, fa, fb, lko, queue, inq, ht, lg, ln, added)
        if delta <= 0.0 or (stats[0] <= accept_kicks and delta <= accept * best_len / n) or ln[0] > len(lg):
            cur_len += delta
            if cur_len < best_len - 1e-9 * abs(best_len):
                tl.to_array(nd, sg, 0, best)
                best_len = cur_len
                stats[1] = 0
        else:
            _undo(nd, sg, flag, lg, 0, ln[0])
    stats[2] = cur_len
    stats[3] = best_len


def search(cost: np.ndarray, xy: np.ndarray, neigh: np.ndarray, dn: np.ndarray, tour: np.ndarray, fa: int,
           fb: int, *, lko: np.ndarray, max_kicks: int, stall_kicks: int, seed: int, accept: float,
           deadline: float | None, kick: int, block: int, greedy_tail: float) -> np.ndarray:
    """``local_search._search`` with the LK step (``lko[0]`` > 0) on the two-level list: the descent,
    then the kicks in chunks (the same tour whatever the chunking), stopped by ``max_kicks``,
    ``stall_kicks`` or ``deadline`` (a ``time.perf_counter`` value, checked per chunk). ``kick``: 1
    the block double bridge, 2 the walk double bridge (``local_search.KICKS``). Returns the best tour
    (from node 0)."""
    n = len(tour)
    nd, sg, flag = tl.build(np.ascontiguousarray(tour, dtype=np.int64), tl.group_size(n))
    _descend(cost, xy, neigh, dn, nd, sg, flag, fa, fb, lko)
    best = np.empty(n, dtype=np.int64)
    tl.to_array(nd, sg, 0, best)
    if max_kicks <= 0 or (deadline is not None and time.perf_counter() >= deadline):
        return best
    state = np.array([np.uint64(seed & 0xFFFFFFFFFFFFFFFF)], dtype=np.uint64)
    length = _tour_length(cost, xy, best)
    stats = np.array([0.0, 0.0, length, length])
    chunk = max_kicks if deadline is None else max(20, 200_000 // n)
    accept_kicks = max_kicks - round(greedy_tail * max_kicks)
    block = max(1, min(block, (n - 2) // 4))
    while stats[0] < max_kicks:
        before = stats[0]
        _kicks(cost, xy, neigh, dn, nd, sg, flag, best, fa, fb, lko, int(min(chunk, max_kicks - stats[0])),
               stall_kicks, state, accept, stats, block, kick, accept_kicks)
        if stats[0] == before or (deadline is not None and time.perf_counter() >= deadline):
            break
    return best
