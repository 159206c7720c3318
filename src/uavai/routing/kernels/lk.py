"""The LK step of the compiled local search (numba): a Lin-Kernighan chain whose basis move is a
sequential 3-opt move evaluated from tour positions (docs/optimizer.md, fourth round), with its
bookkeeping - the edges a chain may not remove again, the application of a 3-opt move and the closing
of a chain with a gain. Called by :mod:`uavai.routing.kernels.local_search` in place of Or-3opt from
``LK_FROM`` nodes on (:mod:`uavai.routing.solvers.heuristics`).
"""

from __future__ import annotations

import numpy as np

from uavai.jit import njit
from uavai.routing.kernels.tour_arrays import _EPS, _c, _is_fixed, _move2, _push, _wrap


@njit(cache=True)
def _forbidden(u: int, v: int, fa: int, fb: int, added: np.ndarray) -> bool:
    """Whether the tour edge (u, v) may not be removed: the fixed edge, or an edge the current chain
    added (``added``: row w = [chain id, up to two nodes joined to w by the chain]; the id of the
    current chain in row n)."""
    if _is_fixed(u, v, fa, fb):
        return True
    return added[u, 0] == added[len(added) - 1, 0] and (added[u, 1] == v or added[u, 2] == v)


@njit(cache=True)
def _mark_added(added: np.ndarray, u: int, v: int) -> None:
    """Record the edge (u, v) as added by the current chain (a node has at most two: they stay in
    the tour)."""
    c = added[len(added) - 1, 0]
    for w, x in ((u, v), (v, u)):
        if added[w, 0] != c:
            added[w, 0] = c
            added[w, 1] = x
            added[w, 2] = -1
        else:
            added[w, 2] = x


@njit(cache=True)
def _apply3(tour, pos, kind, t1, t2, t3, t4, t5, t6, stk, ns, jr, jn) -> int:
    """Apply the sequential move of ``kind`` (0: the 2-opt t1 t2 t3 t4; 1-4: the 3-opt reconnections
    of :func:`_lk3opt`) as 2-opt moves, each logged on the undo stack ``stk`` from row ``ns``;
    returns the new stack height."""
    if kind == 0 or kind == 1 or kind == 2:
        _move2(tour, pos, t1, t2, t4, t3, jr, jn)
        stk[ns, 0], stk[ns, 1], stk[ns, 2], stk[ns, 3] = t1, t2, t4, t3
        ns += 1
        if kind != 0:
            _move2(tour, pos, t1, t4, t6, t5, jr, jn)
            stk[ns, 0], stk[ns, 1], stk[ns, 2], stk[ns, 3] = t1, t4, t6, t5
            ns += 1
    elif kind == 3:
        _move2(tour, pos, t1, t2, t3, t4, jr, jn)
        stk[ns, 0], stk[ns, 1], stk[ns, 2], stk[ns, 3] = t1, t2, t3, t4
        _move2(tour, pos, t1, t3, t6, t5, jr, jn)
        stk[ns + 1, 0], stk[ns + 1, 1], stk[ns + 1, 2], stk[ns + 1, 3] = t1, t3, t6, t5
        _move2(tour, pos, t3, t5, t2, t4, jr, jn)
        stk[ns + 2, 0], stk[ns + 2, 1], stk[ns + 2, 2], stk[ns + 2, 3] = t3, t5, t2, t4
        ns += 3
    else:
        _move2(tour, pos, t1, t2, t6, t5, jr, jn)
        stk[ns, 0], stk[ns, 1], stk[ns, 2], stk[ns, 3] = t1, t2, t6, t5
        _move2(tour, pos, t2, t5, t3, t4, jr, jn)
        stk[ns + 1, 0], stk[ns + 1, 1], stk[ns + 1, 2], stk[ns + 1, 3] = t2, t5, t3, t4
        ns += 2
    return ns


@njit(cache=True)
def _close(tour, pos, kind, t1, t2, t3, t4, t5, t6, stk, ns, jr, jn, queue, inq, ht, touched,
           n_touched) -> None:
    """Apply the closing move of an LK chain and queue every node the chain touched."""
    _apply3(tour, pos, kind, t1, t2, t3, t4, t5, t6, stk, ns, jr, jn)
    for v in (t3, t4, t5, t6):
        if v >= 0:
            _push(queue, inq, ht, v)
    for q in range(n_touched):
        _push(queue, inq, ht, touched[q])


@njit(cache=True)
def _lk3opt(cost, xy, neigh, dn, tour, pos, t1, t2, fa, fb, lko, queue, inq, ht, jr, jn,
            stk, added, touched) -> float:
    """LK step from the tour edge (t1, t2) whose basis move is a sequential 3-opt move, evaluated
    from tour positions alone, without tentative flips (Lin & Kernighan 1973; Helsgaun 2000 §5).

    ``lko`` = [depth, first-level breadth, window]. With t2 next to t1 (orientation dr: succ = the
    next node in that direction, off(v) = the position of v counted from t2 in direction dr):
    t3 among the first ``breadth`` candidates of t2 (at deeper levels all K) with
    g1 = G - c(t2, t3) > 0 (G = c(t1, t2) at the first level), t4 either tour neighbour of t3, t5
    among the candidates of t4 with g3 = g1 + c(t3, t4) - c(t4, t5) > 0 and t6 a tour neighbour of
    t5. The removed edges (t1, t2), (t3, t4), (t5, t6) and the added (t2, t3), (t4, t5), (t6, t1)
    make a tour in exactly these cases (t4 = pred(t3) splits the path t2 .. t1 into t2 .. t4 and
    t3 .. t1; t4 = succ(t3) into t2 .. t3 and t4 .. t1):

    - kind 0: t4 = pred(t3), closed by (t4, t1) at once (a 2-opt move);
    - kind 1: t4 = pred(t3), t5 before t4, t6 = succ(t5): t1 t6..t4 t5..t2 t3..;
    - kind 2: t4 = pred(t3), t5 after t3 (not t1), t6 = pred(t5): t1 t6..t3 t2..t4 t5..;
    - kind 3: t4 = succ(t3), t5 before t3, t6 = succ(t5): t1 t6..t3 t2..t5 t4.. (Or-3opt);
    - kind 4: t4 = succ(t3), t5 after t2 up to t3, t6 = pred(t5): t1 t6..t2 t3..t5 t4...

    The first move whose closing gain g3 + c(t5, t6) - c(t6, t1) is > 0 is applied (as 2-opt moves)
    and its gain returned. If none closes, the move with the largest gain before its closing edge,
    g4 = g3 + c(t5, t6), is applied when g4 exceeds c(t6, its nearest candidate) (else no next level
    can gain) and t3, t5 lie within ``window`` tour positions of t2 (its flips stay short), and the
    chain goes on from the edge (t1, t6) with G = g4, at most ``depth`` levels; an edge the chain
    added is never removed. A chain that does not close with a gain is undone (its 2-opt moves
    reversed in reverse order) and 0 returned.
    """
    n = len(tour)
    depth = lko[0]
    k_near = min(lko[1], neigh.shape[1])
    window = lko[2] if lko[2] > 0 else n
    if _is_fixed(t1, t2, fa, fb):
        return 0.0
    g0 = _c(cost, xy, t1, t2)
    ns = 0
    added[n, 0] += 1                          # a new chain: the marks of the previous ones are void
    touched[0] = t1
    n_touched = 1
    for level in range(depth):
        if level == 1:
            k_near = neigh.shape[1]
        last = level == depth - 1
        dr = 1 if tour[_wrap(pos[t1] + 1, n)] == t2 else -1
        p2 = pos[t2]
        touched[n_touched] = t2
        n_touched += 1
        open_g = _EPS
        o_kind = -1
        o3 = o4 = o5 = o6 = -1
        succ2 = tour[_wrap(p2 + dr, n)]
        for k3 in range(k_near):
            t3 = neigh[t2, k3]
            g1 = g0 - dn[t2, k3]
            if g1 <= _EPS:
                break
            if t3 == t1 or t3 == succ2:
                continue
            off3 = _wrap((pos[t3] - p2) * dr, n)
            near3 = min(off3, n - off3) <= window
            for x4 in range(2):
                if x4 == 0:
                    t4 = tour[_wrap(pos[t3] - dr, n)]
                else:
                    t4 = tour[_wrap(pos[t3] + dr, n)]
                if t4 == t1 or _forbidden(t3, t4, fa, fb, added):
                    continue
                g2 = g1 + _c(cost, xy, t3, t4)
                if x4 == 0 and g2 - _c(cost, xy, t4, t1) > _EPS:
                    _close(tour, pos, 0, t1, t2, t3, t4, -1, -1, stk, ns, jr, jn, queue, inq, ht,
                           touched, n_touched)
                    return g2 - _c(cost, xy, t4, t1)
                for k5 in range(k_near):
                    t5 = neigh[t4, k5]
                    g3 = g2 - dn[t4, k5]
                    if g3 <= _EPS:
                        break
                    if t5 == t3 or t5 == t1:
                        continue
                    off5 = _wrap((pos[t5] - p2) * dr, n)
                    for x6 in range(2):
                        if x4 == 0:
                            if off5 < off3 - 1 and x6 == 0:
                                kind = 1
                            elif off5 > off3 and x6 == 1:
                                kind = 2
                            else:
                                continue
                        else:
                            if off5 < off3 and x6 == 0:
                                kind = 3
                            elif 0 < off5 <= off3 and x6 == 1:
                                kind = 4
                            else:
                                continue
                        if x6 == 0:
                            t6 = tour[_wrap(pos[t5] + dr, n)]
                        else:
                            t6 = tour[_wrap(pos[t5] - dr, n)]
                        if t6 == t4 or _forbidden(t5, t6, fa, fb, added):
                            continue
                        g4 = g3 + _c(cost, xy, t5, t6)
                        gain = g4 - _c(cost, xy, t6, t1)
                        if gain > _EPS:
                            _close(tour, pos, kind, t1, t2, t3, t4, t5, t6, stk, ns, jr, jn, queue, inq,
                                   ht, touched, n_touched)
                            return gain
                        if (not last and g4 > open_g and near3 and min(off5, n - off5) <= window
                                and g4 > dn[t6, 0] + _EPS):
                            open_g = g4
                            o_kind, o3, o4, o5, o6 = kind, t3, t4, t5, t6
        if o_kind < 0:
            break
        ns = _apply3(tour, pos, o_kind, t1, t2, o3, o4, o5, o6, stk, ns, jr, jn)
        _mark_added(added, t2, o3)
        _mark_added(added, o4, o5)
        touched[n_touched], touched[n_touched + 1], touched[n_touched + 2] = o3, o4, o5
        n_touched += 3
        t2 = o6
        g0 = open_g
    for q in range(ns - 1, -1, -1):           # undo: each 2-opt move (a, a2, b, b2) by (a, b, a2, b2)
        _move2(tour, pos, stk[q, 0], stk[q, 2], stk[q, 1], stk[q, 3], jr, jn)
    return 0.0
