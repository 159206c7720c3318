"""Crossover of two tours over the same points: the child takes, in each region where the parents
differ, the route of one parent or the other, and is never longer than the shorter parent.

The regions are the connected components of the union of both tours' edges after their shared edges
are removed, as in the partition crossover of Whitley, Hains & Howe ("Tunneling between optima:
partition crossover for the traveling salesman problem", GECCO 2009; GPX). GPX keeps a component only
when it is entered and left at two points in both tours, so that each choice is feasible alone; the
parents of an ILS at N = 1000 differ in 2-8 large components with more entry points (lab notes
2026-12-25-routing-4), so here the choices are taken together: every node takes both of its edges from
the parent chosen for its component (each node has as many differing edges of one parent as of the
other, so every choice is a 2-factor), and of the 2^k choices (k <= ``max_enum``; beyond it a descent
over single and paired flips from the shorter parent) the shortest one that is a single cycle is kept
(:func:`_best_mask`). Then (:func:`_repair_pass`) the components where the other parent is shorter
are taken one by one, the subtours this makes joined by the cheapest 2-exchange between the smallest
subtour and another one found through the candidate lists (the subtour merging of Nagata &
Kobayashi's edge assembly crossover, "A powerful genetic algorithm using edge assembly crossover for
the traveling salesman problem", INFORMS J. Computing 2013), and the result kept when it is shorter.
"""

from __future__ import annotations

import numpy as np

from uavai.jit import njit
from uavai.routing.kernels.candidates import _d
from uavai.routing.kernels.local_search import _NO_COST, _nearest_neighbour

#: Most changes of one :func:`_repair_pass`.
REPAIR_MOVES = 50
#: Largest number of components whose 2^k choices are all tried (4096 cycle checks of O(n) at most).
MAX_ENUM = 12
#: Rounds of :func:`_repair_pass` against each parent.
REPAIR_ROUNDS = 3



@njit(cache=True)
def _adjacency(tour):
    """int64[n, 2]: the predecessor and successor of every node in the closed ``tour``."""
    n = len(tour)
    adj = np.empty((n, 2), dtype=np.int64)
    for p in range(n):
        v = tour[p]
        adj[v, 0] = tour[p - 1]
        adj[v, 1] = tour[(p + 1) % n]
    return adj


@njit(cache=True)
def _find(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@njit(cache=True)
def _components(xy, aa, ab):
    """Components of the edges of the tours (adjacencies ``aa``, ``ab``) that the other tour lacks:
    (comp int64[n], -1 for a node whose edges are all shared; k; la, lb float64[k], the length of each
    tour's edges in each component; the length of the shared edges)."""
    n = len(aa)
    parent = np.arange(n)
    has = np.zeros(n, dtype=np.bool_)
    shared = 0.0
    for i in range(n):
        for e in range(2):
            j = aa[i, e]
            if ab[i, 0] == j or ab[i, 1] == j:
                if i < j:
                    shared += _d(xy, i, j)
                continue
            has[i] = True
            ri, rj = _find(parent, i), _find(parent, j)
            if ri != rj:
                parent[ri] = rj
        for e in range(2):
            j = ab[i, e]
            if aa[i, 0] == j or aa[i, 1] == j:
                continue
            has[i] = True
            ri, rj = _find(parent, i), _find(parent, j)
            if ri != rj:
                parent[ri] = rj
    comp = np.full(n, -1, dtype=np.int64)
    label = np.full(n, -1, dtype=np.int64)
    k = 0
    for i in range(n):
        if has[i]:
            r = _find(parent, i)
            if label[r] < 0:
                label[r] = k
                k += 1
            comp[i] = label[r]
    la = np.zeros(k)
    lb = np.zeros(k)
    for i in range(n):
        c = comp[i]
        if c < 0:
            continue
        for e in range(2):
            j = aa[i, e]
            if not (ab[i, 0] == j or ab[i, 1] == j):
                la[c] += 0.5 * _d(xy, i, j)
            j = ab[i, e]
            if not (aa[i, 0] == j or aa[i, 1] == j):
                lb[c] += 0.5 * _d(xy, i, j)
    return comp, k, la, lb, shared


@njit(cache=True)
def _child_next(aa, ab, comp, choice, prev, cur):
    """The neighbour of ``cur`` other than ``prev`` in the child of ``choice`` (bool per component:
    True takes tour b's edges)."""
    c = comp[cur]
    if c >= 0 and choice[c]:
        nx = ab[cur, 0]
        return ab[cur, 1] if nx == prev else nx
    nx = aa[cur, 0]
    return aa[cur, 1] if nx == prev else nx


@njit(cache=True)
def _is_cycle(aa, ab, comp, choice):
    """Whether the child of ``choice`` is one cycle through all nodes (a walk of at most n steps)."""
    n = len(aa)
    prev, cur = -1, 0
    for steps in range(1, n + 1):
        nx = _child_next(aa, ab, comp, choice, prev, cur)
        prev, cur = cur, nx
        if cur == 0:
            return steps == n
    return False


@njit(cache=True)
def _child_tour(aa, ab, comp, choice):
    n = len(aa)
    tour = np.empty(n, dtype=np.int64)
    prev, cur = -1, 0
    for p in range(n):
        tour[p] = cur
        nx = _child_next(aa, ab, comp, choice, prev, cur)
        prev, cur = cur, nx
    return tour


@njit(cache=True)
def _best_mask(aa, ab, comp, k, la, lb, max_enum):
    """The shortest choice that is one cycle: all 2^k choices for k <= ``max_enum`` (the length of a
    choice is a sum over components, the cycle check, O(n), only for choices shorter than the best
    found), else a descent over single and paired flips from the shorter parent."""
    choice = np.zeros(k, dtype=np.bool_)
    best = np.zeros(k, dtype=np.bool_)
    sa = la.sum()
    sb = lb.sum()
    if sb < sa:
        best[:] = True
    best_len = min(sa, sb)
    if k <= max_enum:
        for mask in range(1 << k):
            total = 0.0
            for c in range(k):
                total += lb[c] if (mask >> c) & 1 else la[c]
            if not total < best_len - 1e-9:
                continue
            for c in range(k):
                choice[c] = (mask >> c) & 1 == 1
            if _is_cycle(aa, ab, comp, choice):
                best[:] = choice
                best_len = total
        return best
    improved = True
    while improved:
        improved = False
        for c in range(k):
            for e in range(c, k):
                gain = (lb[c] - la[c] if best[c] else la[c] - lb[c])
                if e != c:
                    gain += (lb[e] - la[e] if best[e] else la[e] - lb[e])
                if not gain > 1e-9:
                    continue
                choice[:] = best
                choice[c] = not choice[c]
                choice[e] = not choice[e] if e != c else choice[e]
                if _is_cycle(aa, ab, comp, choice):
                    best[:] = choice
                    improved = True
    return best


@njit(cache=True)
def _cycles(adj, lab):
    """Label the cycles of the 2-factor ``adj`` (``lab``); returns their number."""
    n = len(adj)
    lab[:] = -1
    m = 0
    for s in range(n):
        if lab[s] >= 0:
            continue
        lab[s] = m
        prev, cur = s, adj[s, 0]
        while cur != s:
            lab[cur] = m
            nx = adj[cur, 0]
            if nx == prev:
                nx = adj[cur, 1]
            prev, cur = cur, nx
        m += 1
    return m


@njit(cache=True)
def _replace(adj, v, old, new):
    if adj[v, 0] == old:
        adj[v, 0] = new
    else:
        adj[v, 1] = new


@njit(cache=True)
def _merge_subtours(xy, neigh, adj, fa, fb):
    """Join the cycles of the 2-factor ``adj`` into one, each time the smallest cycle with another by
    the cheapest 2-exchange (remove an edge of each, reconnect their ends) among the candidate lists of
    its nodes (all nodes if none lies in another cycle), never removing the edge (``fa``, ``fb``).
    Returns the added length (infinite if no exchange was possible)."""
    n = len(adj)
    lab = np.empty(n, dtype=np.int64)
    added = 0.0
    while True:
        m = _cycles(adj, lab)
        if m <= 1:
            return added
        size = np.zeros(m, dtype=np.int64)
        for i in range(n):
            size[lab[i]] += 1
        u = 0
        for c in range(m):
            if size[c] < size[u]:
                u = c
        best, ba, ba2, bb, bb2, bx = np.inf, -1, -1, -1, -1, False
        for scan in range(2):
            for a in range(n):
                if lab[a] != u:
                    continue
                kk = neigh.shape[1] if scan == 0 else n
                for q in range(kk):
                    b = neigh[a, q] if scan == 0 else q
                    if lab[b] == u:
                        continue
                    for e in range(2):
                        a2 = adj[a, e]
                        if (a == fa and a2 == fb) or (a == fb and a2 == fa):
                            continue
                        for f in range(2):
                            b2 = adj[b, f]
                            if (b == fa and b2 == fb) or (b == fb and b2 == fa):
                                continue
                            base = _d(xy, a, a2) + _d(xy, b, b2)
                            g1 = _d(xy, a, b) + _d(xy, a2, b2) - base
                            if g1 < best:
                                best, ba, ba2, bb, bb2, bx = g1, a, a2, b, b2, False
                            g2 = _d(xy, a, b2) + _d(xy, a2, b) - base
                            if g2 < best:
                                best, ba, ba2, bb, bb2, bx = g2, a, a2, b, b2, True
            if ba >= 0:
                break
        if ba < 0:
            return np.inf
        if bx:          # (a, b2) and (a2, b)
            _replace(adj, ba, ba2, bb2)
            _replace(adj, ba2, ba, bb)
            _replace(adj, bb, bb2, ba2)
            _replace(adj, bb2, bb, ba)
        else:           # (a, b) and (a2, b2)
            _replace(adj, ba, ba2, bb)
            _replace(adj, ba2, ba, bb2)
            _replace(adj, bb, bb2, ba)
            _replace(adj, bb2, bb, ba2)
        added += best


@njit(cache=True)
def _adj_tour(adj):
    n = len(adj)
    tour = np.empty(n, dtype=np.int64)
    prev, cur = -1, 0
    for p in range(n):
        tour[p] = cur
        nx = adj[cur, 0]
        if nx == prev:
            nx = adj[cur, 1]
        prev, cur = cur, nx
    return tour


@njit(cache=True)
def _tour_len(xy, tour):
    n = len(tour)
    s = 0.0
    for p in range(n):
        s += _d(xy, tour[p - 1], tour[p])
    return s


@njit(cache=True)
def _repair_pass(xy, neigh, child, other, max_moves, fa, fb):
    """The components of ``child`` against ``other`` where ``other`` is shorter, largest gain first:
    ``child`` with that component's edges from ``other``, its subtours merged (:func:`_merge_subtours`),
    kept when shorter; after a change the components are computed again (at most ``max_moves``
    changes). Returns the new child and the number of changes."""
    moves = 0
    ac = _adjacency(child)
    ao = _adjacency(other)
    cur_len = _tour_len(xy, child)
    while moves < max_moves:
        comp, k, lc, lo, _ = _components(xy, ac, ao)
        order = np.argsort(lo - lc)
        changed = False
        for t in range(k):
            c = order[t]
            if not lo[c] < lc[c] - 1e-9:
                break
            adj = ac.copy()
            for i in range(len(adj)):
                if comp[i] == c:          # differing edges join nodes of one component: a 2-factor
                    adj[i, 0] = ao[i, 0]
                    adj[i, 1] = ao[i, 1]
            added = _merge_subtours(xy, neigh, adj, fa, fb)
            new_len = cur_len - lc[c] + lo[c] + added
            if new_len < cur_len - 1e-7:
                ac = adj
                cur_len = new_len
                changed = True
                moves += 1
                break
        if not changed:
            break
    return _adj_tour(ac), moves


@njit(cache=True)
def _ab_cycles(aa, ab):
    """The AB-cycles of the tours ``aa``, ``ab`` (adjacencies): their differing edges split into
    closed walks alternating an edge of a with an edge of b (Nagata & Kobayashi 2013, EAX), found by
    a walk that takes the edges of a and b in turn and cuts a cycle off whenever it comes back to a
    node it left by the type of edge it needs next. Returns (nodes, start): cycle c is
    nodes[start[c]:start[c + 1]], its edges (nodes[j], nodes[j + 1]) from a for even j, from b for odd
    j, closing back to its first node."""
    n = len(aa)
    rem = np.zeros((n, 2, 2), dtype=np.bool_)       # rem[v, t, e]: edge e of tour t at v not yet taken
    cnt = np.zeros(n, dtype=np.int64)
    for v in range(n):
        for e in range(2):
            j = aa[v, e]
            if not (ab[v, 0] == j or ab[v, 1] == j):
                rem[v, 0, e] = True
                cnt[v] += 1
            j = ab[v, e]
            if not (aa[v, 0] == j or aa[v, 1] == j):
                rem[v, 1, e] = True
    total = cnt.sum()
    nodes = np.empty(2 * total + 2, dtype=np.int64)
    start = np.zeros(total + 2, dtype=np.int64)
    m = 0
    out = 0
    path = np.empty(2 * total + 2, dtype=np.int64)
    left = np.full((n, 2), -1, dtype=np.int64)      # left[v, t]: path index where v was left by type t
    for s0 in range(n):
        while cnt[s0] > 0:
            plen = 1
            path[0] = s0
            t = 0
            while plen > 0:
                u = path[plen - 1]
                e = 0 if rem[u, t, 0] else 1
                if not rem[u, t, e]:                # cannot happen for a balanced walk
                    plen = 0
                    break
                w = aa[u, e] if t == 0 else ab[u, e]
                rem[u, t, e] = False
                adjw = aa if t == 0 else ab
                rem[w, t, 0 if adjw[w, 0] == u else 1] = False
                if t == 0:
                    cnt[u] -= 1
                    cnt[w] -= 1
                left[u, t] = plen - 1
                t = 1 - t
                i = left[w, t]
                if i >= 0:                          # w was left by the type needed next: a cycle
                    r = i if t == 0 else i + 1      # path[i] -> path[i + 1] is of type t: begin with a's
                    for j in range(r, plen):
                        nodes[out] = path[j]
                        out += 1
                    if t == 1:
                        nodes[out] = path[i]
                        out += 1
                    for j in range(i, plen):
                        left[path[j], 0] = -1 if left[path[j], 0] >= i else left[path[j], 0]
                        left[path[j], 1] = -1 if left[path[j], 1] >= i else left[path[j], 1]
                    m += 1
                    start[m] = out
                    plen = i + 1 if i > 0 else 0    # the path ends at w again (none left at i = 0)
                else:
                    path[plen] = w
                    plen += 1
    return nodes[:out], start[:m + 1]


@njit(cache=True)
def _ab_pass(xy, neigh, child, other, max_moves, fa, fb):
    """EAX's single strategy as a descent: the AB-cycles of ``child`` against ``other`` whose edges
    from ``other`` are shorter, largest gain first; ``child`` with that cycle's edges exchanged, its
    subtours merged (:func:`_merge_subtours`), kept when shorter; after a change the AB-cycles are
    found again (at most ``max_moves`` changes). Returns the new child and the number of changes."""
    moves = 0
    ac = _adjacency(child)
    ao = _adjacency(other)
    while moves < max_moves:
        nodes, start = _ab_cycles(ac, ao)
        m = len(start) - 1
        delta = np.zeros(m)
        for c in range(m):
            lo, hi = start[c], start[c + 1]
            for j in range(lo, hi):
                x = nodes[j]
                y = nodes[j + 1] if j + 1 < hi else nodes[lo]
                d = _d(xy, x, y)
                delta[c] += -d if (j - lo) % 2 == 0 else d
        order = np.argsort(delta)
        changed = False
        for q in range(m):
            c = order[q]
            if not delta[c] < -1e-9:
                break
            lo, hi = start[c], start[c + 1]
            if hi - lo < 4:
                continue
            adj = ac.copy()
            for j in range(lo, hi):
                x = nodes[j]
                nxt = nodes[j + 1] if j + 1 < hi else nodes[lo]
                prv = nodes[j - 1] if j > lo else nodes[hi - 1]
                if (j - lo) % 2 == 0:     # x -a-> nxt removed, prv -b-> x added
                    _replace(adj, x, nxt, prv)
                else:                     # prv -a-> x removed, x -b-> nxt added
                    _replace(adj, x, prv, nxt)
            added = _merge_subtours(xy, neigh, adj, fa, fb)
            if delta[c] + added < -1e-7:
                ac = adj
                changed = True
                moves += 1
                break
        if not changed:
            break
    return _adj_tour(ac), moves


@njit(cache=True)
def _crossover(xy, neigh, ta, tb, max_enum, repair_rounds, ab_cycles, fa, fb):
    aa = _adjacency(ta)
    ab = _adjacency(tb)
    comp, k, la, lb, _ = _components(xy, aa, ab)
    info = np.zeros(4, dtype=np.int64)
    info[0] = k
    if k == 0:
        return ta.copy(), info
    choice = _best_mask(aa, ab, comp, k, la, lb, max_enum)
    nb = 0
    for c in range(k):
        if choice[c]:
            nb += 1
    info[1] = nb
    child = _child_tour(aa, ab, comp, choice)
    for _ in range(repair_rounds):
        child, m1 = _repair_pass(xy, neigh, child, tb, REPAIR_MOVES, fa, fb)
        child, m2 = _repair_pass(xy, neigh, child, ta, REPAIR_MOVES, fa, fb)
        m3 = m4 = 0
        if ab_cycles:
            child, m3 = _ab_pass(xy, neigh, child, tb, REPAIR_MOVES, fa, fb)
            child, m4 = _ab_pass(xy, neigh, child, ta, REPAIR_MOVES, fa, fb)
        info[2] += m1 + m2
        info[3] += m3 + m4
        if m1 + m2 + m3 + m4 == 0:
            break
    return child, info



def crossover(xy: np.ndarray, tour_a: np.ndarray, tour_b: np.ndarray, neigh: np.ndarray, *,
              max_enum: int = MAX_ENUM, repair_rounds: int = REPAIR_ROUNDS,
              ab_cycles: bool = True,
              fixed_edge: tuple[int, int] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The child of the closed tours ``tour_a`` and ``tour_b`` over the points ``xy`` (module
    docstring), never longer than the shorter parent; ``neigh`` (int64[n, K]) the candidate lists of
    the subtour merging. Returns (child int64[n], info int64[4]: components, components taken from b,
    changes by the subtour merging, 0). Parents with the same edges: ``tour_a`` itself (a copy).
    ``repair_rounds=0``: the choice of parent per component alone; ``ab_cycles=False``: no AB-cycle
    pass. ``fixed_edge`` (an edge of both parents): never removed by the subtour merging (an edge both
    parents share is kept by every choice)."""
    xy = np.ascontiguousarray(xy, dtype=np.float64)
    ta = np.ascontiguousarray(tour_a, dtype=np.int64)
    tb = np.ascontiguousarray(tour_b, dtype=np.int64)
    n = len(xy)
    fa, fb = (-1, -1) if fixed_edge is None else (int(fixed_edge[0]), int(fixed_edge[1]))
    if ta.shape != (n,) or tb.shape != (n,):
        raise ValueError("crossover: the parents must be tours over all points")
    if n < 5:
        return (ta.copy() if _tour_len(xy, ta) <= _tour_len(xy, tb) else tb.copy()), np.zeros(4, np.int64)
    return _crossover(xy, np.ascontiguousarray(neigh, dtype=np.int64), ta, tb, int(max_enum),
                      int(repair_rounds), bool(ab_cycles), fa, fb)


def nearest_neighbour_order(xy: np.ndarray, fixed_edge: tuple[int, int] | None = None,
                            first: int = 0) -> np.ndarray:
    """The nearest-neighbour tour of the points ``xy`` from node ``first`` (ties to the lower index;
    the tour of ``local_search.nearest_neighbour_tour`` on their distance table, without the table:
    about 3 ms instead of 45 at 1000 points); ``fixed_edge`` as :func:`hilbert_order`."""
    xy = np.ascontiguousarray(xy, dtype=np.float64)
    return with_fixed_edge(_nearest_neighbour(_NO_COST, xy, int(first)), fixed_edge)


def hilbert_order(xy: np.ndarray, fixed_edge: tuple[int, int] | None = None, bits: int = 10) -> np.ndarray:
    """The points ``xy`` in the order of a Hilbert curve over their bounding box (a grid of 2^``bits``
    cells a side; ties by index): a start tour unlike the greedy-edge one (Platzman & Bartholdi,
    "Spacefilling curves and the planar travelling salesman problem", J. ACM 1989). ``fixed_edge``
    (a, b): b moved to follow a, so that the tour holds the edge."""
    xy = np.asarray(xy, dtype=np.float64)
    side = (1 << bits) - 1
    lo = xy.min(axis=0)
    span = np.maximum(np.ptp(xy, axis=0), 1e-12)
    x = np.floor((xy[:, 0] - lo[0]) / span[0] * side).astype(np.int64)
    y = np.floor((xy[:, 1] - lo[1]) / span[1] * side).astype(np.int64)
    d = np.zeros(len(xy), dtype=np.int64)
    s = 1 << (bits - 1)
    while s > 0:
        rx = (x & s) > 0
        ry = (y & s) > 0
        d += s * s * ((3 * rx.astype(np.int64)) ^ ry.astype(np.int64))
        flip = ~ry
        xr = np.where(flip & rx, s - 1 - x, x)
        yr = np.where(flip & rx, s - 1 - y, y)
        x, y = np.where(flip, yr, xr), np.where(flip, xr, yr)
        s >>= 1
    return with_fixed_edge(np.argsort(d, kind="stable").astype(np.int64), fixed_edge)


def with_fixed_edge(order: np.ndarray, fixed_edge: tuple[int, int] | None) -> np.ndarray:
    """``order`` with node ``b`` of ``fixed_edge = (a, b)`` moved to just after ``a`` (the tour then
    holds the edge); ``order`` itself without one."""
    if fixed_edge is None:
        return order
    a, b = int(fixed_edge[0]), int(fixed_edge[1])
    order = order[order != b]
    i = int(np.flatnonzero(order == a)[0])
    return np.concatenate([order[:i + 1], [b], order[i + 1:]])
