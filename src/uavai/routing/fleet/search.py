"""Our fleet heuristic ``ils``: least makespan for K UAVs (docs/fleet.md).

Works on any symmetric matrix of edge times over K depots and N hotspots whose sums along a closed route
are that UAV's completion time (:attr:`uavai.routing.fleet.problem.FleetProblem.time_cost`, or a planner's
predicted times), so learned planners reuse it (:func:`improve_fleet`).

1. Construction. Shared depot: route first, cluster second: one tour over every hotspot (our single-UAV
   local search, :func:`uavai.routing.kernels.local_search.improve_tour`), cut into K consecutive pieces by an
   exact split of least makespan, over every rotation and both directions of the tour. Own depots:
   greedy insertion, each hotspot (in tour order) where the resulting makespan is least.
2. Local search on the makespan: inter-route moves between the critical (last to return) UAV and each
   other one: relocate (a hotspot moves), swap* (two hotspots trade routes, each inserted at its best
   place in the other) and 2-opt* (the routes trade tails, either direction); best move first,
   accepted when the larger of the two times decreases; then intra-route 2-opt + Or-opt
   (``improve_tour``) on each changed route; repeated until neither finds anything.
3. Iterated: ``kicks`` ruin-and-recreate perturbations (a hotspot and its nearest ones, 5-15 % of N,
   are removed and greedily re-inserted where the makespan grows least), each followed by the local
   search; record-to-record acceptance (within ``accept`` of the best makespan, shrinking linearly to
   0); the best routes are returned.

Deterministic: same seed, same routes.
"""

from __future__ import annotations

import numpy as np

from uavai.errors import SolverError
from uavai.jit import borrow, njit
from uavai.routing.kernels.local_search import descend_from_order, improve_tour, nearest_neighbour_tour
from uavai.routing.kernels.tour_arrays import _keep_three

_EPS = 1e-9
#: Record-to-record acceptance: a kicked solution within this fraction of the best makespan becomes the
#: current one, the threshold shrinking linearly to 0 over the kicks (docs/fleet.md).
ACCEPT = 0.01
#: Share of the hotspots one ruin removes: drawn uniformly between these fractions (at least 2 to 4).
RUIN = (0.05, 0.15)


def default_fleet_kicks(n: int, k: int) -> int:
    """Cap on the ruin-and-recreate iterations of ``ils``: 30 N K (the stall rule
    :func:`default_fleet_stall` stops it first on the benchmark's instances; docs/fleet.md)."""
    return 0 if k == 1 else max(100, 30 * n * k)


def default_fleet_stall(n: int, k: int) -> int:
    """``ils`` stops after 10 N K kicks in a row without a better makespan (1500 at N = 50, K = 3),
    the acceptance threshold shrinking over them (docs/fleet.md): with 150 fixed kicks the default
    ended up to 1.0 % above a 3000-kick run at N = 50, K = 3; with this stall within 0.04 % on 8 of
    8 instances (docs/lab/2026-12-24-routing.md)."""
    return 0 if k == 1 else 10 * n * k


# ------------------------------------------------------------------------------------------ kernels
@njit(cache=True)
def _cost(c, dep, nodes, m):
    if m == 0:
        return 0.0
    t = c[dep, nodes[0]] + c[nodes[m - 1], dep]
    for i in range(m - 1):
        t += c[nodes[i], nodes[i + 1]]
    return t


@njit(cache=True)
def _split(c, dep, tour, kk):
    """Least-makespan cut of ``tour`` (hotspot nodes) into at most ``kk`` consecutive pieces from the
    depot ``dep``, over every rotation and both directions. Returns (cut starts (kk + 1,), order)."""
    n = len(tour)
    best = np.inf
    best_cuts = np.zeros(kk + 1, dtype=np.int64)
    best_seq = tour.copy()
    seq = np.empty(n, dtype=np.int64)
    path = np.empty(n + 1)
    f = np.empty((kk + 1, n + 1))
    arg = np.zeros((kk + 1, n + 1), dtype=np.int64)
    for direction in range(2):
        for r in range(n):
            for i in range(n):
                if direction == 0:
                    seq[i] = tour[(r + i) % n]
                else:
                    seq[i] = tour[(r - i) % n]
            path[0] = 0.0
            for i in range(1, n):
                path[i] = path[i - 1] + c[seq[i - 1], seq[i]]
            # f[k, j]: best makespan of the first j nodes in k pieces
            for j in range(n + 1):
                f[0, j] = np.inf
            f[0, 0] = 0.0
            for k in range(1, kk + 1):
                for j in range(n + 1):
                    f[k, j] = f[k - 1, j]
                    arg[k, j] = j
                    for i in range(j):
                        piece = c[dep, seq[i]] + path[j - 1] - path[i] + c[seq[j - 1], dep]
                        v = max(f[k - 1, i], piece)
                        if v < f[k, j] - _EPS:
                            f[k, j] = v
                            arg[k, j] = i
            if f[kk, n] < best - _EPS:
                best = f[kk, n]
                j = n
                for k in range(kk, 0, -1):
                    best_cuts[k] = j
                    j = arg[k, j]
                best_cuts[0] = 0
                for qq in range(len(seq)):
                    best_seq[qq] = seq[qq]
    return best_cuts, best_seq


@njit(cache=True)
def _insert_greedy(c, deps, rt, ln, tt, nodes):
    """Insert each of ``nodes`` where the resulting makespan is least (ties: least added time)."""
    c, deps, rt, ln, tt, nodes = borrow(c), borrow(deps), borrow(rt), borrow(ln), borrow(tt), borrow(nodes)
    kk = len(deps)
    for v in nodes:
        ms = 0.0
        for k in range(kk):
            ms = max(ms, tt[k])
        best_s = np.inf
        best_d = np.inf
        bk = -1
        bp = -1
        for k in range(kk):
            m = ln[k]
            for p in range(m + 1):
                a = deps[k] if p == 0 else rt[k, p - 1]
                b = deps[k] if p == m else rt[k, p]
                d = c[a, v] + c[v, b] - (c[a, b] if m > 0 else 0.0)
                s = max(ms, tt[k] + d)
                if s < best_s - _EPS or (s <= best_s + _EPS and d < best_d):
                    best_s, best_d, bk, bp = s, d, k, p
        for q in range(ln[bk], bp, -1):
            rt[bk, q] = rt[bk, q - 1]
        rt[bk, bp] = v
        ln[bk] += 1
        tt[bk] += best_d


@njit(cache=True)
def _prefix(c, dep, nodes, m, pre, inn):
    """pre[i]: time from the depot through the first i nodes; inn[i]: internal time of nodes i..m-1."""
    pre[0] = 0.0
    for i in range(1, m + 1):
        a = dep if i == 1 else nodes[i - 2]
        pre[i] = pre[i - 1] + c[a, nodes[i - 1]]
    inn[m] = 0.0
    if m > 0:
        inn[m - 1] = 0.0
    for i in range(m - 2, -1, -1):
        inn[i] = inn[i + 1] + c[nodes[i], nodes[i + 1]]


@njit(cache=True)
def _top3(c, dep, nodes, m, others, mo, cost3, edge3):
    """For each node of ``others[:mo]``: its three cheapest insertion edges into ``nodes[:m]`` (edge t
    lies before position t) and their added times, cheapest first."""
    for u in range(mo):
        v = others[u]
        for r in range(3):
            cost3[u, r] = np.inf
            edge3[u, r] = -1
        prev = dep
        for t in range(m + 1):
            nxt = dep if t == m else nodes[t]
            d = c[prev, v] + c[v, nxt] - c[prev, nxt]
            if d < cost3[u, 2]:
                (cost3[u, 0], edge3[u, 0], cost3[u, 1], edge3[u, 1], cost3[u, 2],
                 edge3[u, 2]) = _keep_three(d, t, cost3[u, 0], edge3[u, 0], cost3[u, 1], edge3[u, 1],
                                            cost3[u, 2], edge3[u, 2])
            prev = nxt


@njit(cache=True, inline="always")
def _insert_without(cost3, edge3, u, i, merged):
    """Least added time of node u (row of the top-3 tables) in a route whose position i is removed (the
    edges i and i + 1 disappear, ``merged`` is the insertion cost on the new edge) and its position."""
    for r in range(3):
        t = edge3[u, r]
        if t < 0:
            break
        if t != i and t != i + 1:
            if cost3[u, r] < merged:
                return cost3[u, r], (t if t < i else t - 1)
            break
    return merged, i


@njit(cache=True)
def _remove_insert(rt, k, m, skip, v, pos):
    """Route k (m nodes): drop position ``skip``, then put ``v`` at position ``pos``."""
    for t in range(skip, m - 1):
        rt[k, t] = rt[k, t + 1]
    for t in range(m - 1, pos, -1):
        rt[k, t] = rt[k, t - 1]
    rt[k, pos] = v


@njit(cache=True)
def _pair_best(c, deps, rt, ln, tt, a, b, ws, c3a, c3b, e3a, e3b, out):
    """The best inter-route move between the critical route ``a`` and route ``b`` (relocate, swap*,
    2-opt*): its gain on the makespan, the first of the largest in the scan order below, when it
    exceeds ``_EPS`` max(1, tt[a]). ``out`` = (gain, kind, i, j, mo); kind -1: none. Depends only on
    the two routes' nodes (and ``c``, ``deps``)."""
    bb = np.empty(rt.shape[1], dtype=np.int64)
    _pair_best_run(c, deps, rt, ln, tt, a, b, ws, c3a, c3b, e3a, e3b, out, bb)


@njit(cache=True)
def _pair_best_run(c, deps, rt, ln, tt, a, b, ws, c3a, c3b, e3a, e3b, out, bb):
    """:func:`_pair_best` with its scratch ``bb`` (a route, reversed or not), every array borrowed
    (:func:`uavai.jit.borrow`: no atomic reference counts in the loops and the kernels they call)."""
    c, deps, rt, ln, tt = borrow(c), borrow(deps), borrow(rt), borrow(ln), borrow(tt)
    ws, out, bb = borrow(ws), borrow(out), borrow(bb)
    c3a, c3b, e3a, e3b = borrow(c3a), borrow(c3b), borrow(e3a), borrow(e3b)
    nmax = rt.shape[1]
    pre_a = ws[0]
    inn_a = ws[1]
    pre_b = ws[2]
    inn_b = ws[3]
    ta = tt[a]
    ma = ln[a]
    da = deps[a]
    best_g = _EPS * max(1.0, ta)
    kind = -1
    mi = -1
    mj = -1
    mo = 0
    _prefix(c, da, rt[a], ma, pre_a, inn_a)
    tb = tt[b]
    mb = ln[b]
    db = deps[b]
    # relocate: node i of a into edge j of b
    for i in range(ma):
        v = rt[a, i]
        p = da if i == 0 else rt[a, i - 1]
        q = da if i == ma - 1 else rt[a, i + 1]
        rem = c[p, v] + c[v, q] - (c[p, q] if ma > 1 else 0.0)
        ta2 = ta - rem
        for j in range(mb + 1):
            x = db if j == 0 else rt[b, j - 1]
            y = db if j == mb else rt[b, j]
            add = c[x, v] + c[v, y] - (c[x, y] if mb > 0 else 0.0)
            tb2 = tb + add
            g = ta - max(ta2, tb2)
            if g > best_g:
                best_g, kind, mi, mj = g, 0, i, j
    # swap*: node i of a and node j of b trade routes, each at its best place in the other
    # (top-3 insertion tables: O(|a| |b|) per pair of routes)
    _top3(c, da, rt[a], ma, rt[b], mb, c3b, e3b)       # nodes of b into a
    _top3(c, db, rt[b], mb, rt[a], ma, c3a, e3a)       # nodes of a into b
    for i in range(ma):
        v = rt[a, i]
        p = da if i == 0 else rt[a, i - 1]
        q = da if i == ma - 1 else rt[a, i + 1]
        rem_a = c[p, v] + c[v, q] - c[p, q]
        for j in range(mb):
            w = rt[b, j]
            x = db if j == 0 else rt[b, j - 1]
            y = db if j == mb - 1 else rt[b, j + 1]
            ins_w, pw = _insert_without(c3b, e3b, j, i, c[p, w] + c[w, q] - c[p, q])
            ta2 = ta - rem_a + ins_w
            if ta - ta2 <= best_g:
                continue
            ins_v, pv = _insert_without(c3a, e3a, i, j, c[x, v] + c[v, y] - c[x, y])
            tb2 = tb - (c[x, w] + c[w, y] - c[x, y]) + ins_v
            g = ta - max(ta2, tb2)
            if g > best_g:
                best_g, kind, mi, mj, mo = g, 1, i, j, pw * (nmax + 1) + pv
    # 2-opt*: head of a (i nodes) + tail of b (from j), head of b (j nodes) + tail of a (from i)
    for orient in range(2):
        for t in range(mb):
            bb[t] = rt[b, t] if orient == 0 else rt[b, mb - 1 - t]
        _prefix(c, db, bb, mb, pre_b, inn_b)
        for i in range(ma + 1):
            ha = da if i == 0 else rt[a, i - 1]
            for j in range(mb + 1):
                # lower bounds of the two new times (edge times >= 0, sums rounded up monotonically):
                # ta2 >= pre_a[i] + inn_b[j], falling with j; tb2 >= pre_b[j] + inn_a[i], rising with j
                if ta - (pre_b[j] + inn_a[i]) <= best_g:
                    break
                if ta - (pre_a[i] + inn_b[j]) <= best_g:
                    continue
                if (i == 0 and j == 0) or (i == ma and j == mb):
                    continue
                hb = db if j == 0 else bb[j - 1]
                if j < mb:
                    ta2 = pre_a[i] + c[ha, bb[j]] + inn_b[j] + c[bb[mb - 1], da]
                else:
                    ta2 = pre_a[i] + (c[ha, da] if i > 0 else 0.0)
                if i < ma:
                    tb2 = pre_b[j] + c[hb, rt[a, i]] + inn_a[i] + c[rt[a, ma - 1], db]
                else:
                    tb2 = pre_b[j] + (c[hb, db] if j > 0 else 0.0)
                g = ta - max(ta2, tb2)
                if g > best_g:
                    best_g, kind, mi, mj, mo = g, 2, i, j, orient
    out[0] = best_g
    out[1] = kind
    out[2] = mi
    out[3] = mj
    out[4] = mo


@njit(cache=True)
def _apply_move(c, deps, rt, ln, tt, a, b, kind, mi, mj, mo):
    """Apply the move ``(kind, mi, mj, mo)`` of :func:`_pair_best` between routes ``a`` and ``b``."""
    c, deps, rt, ln, tt = borrow(c), borrow(deps), borrow(rt), borrow(ln), borrow(tt)
    nmax = rt.shape[1]
    ma = ln[a]
    mb = ln[b]
    if kind == 0:
        v = rt[a, mi]
        for t in range(mi, ma - 1):
            rt[a, t] = rt[a, t + 1]
        ln[a] = ma - 1
        for t in range(mb, mj, -1):
            rt[b, t] = rt[b, t - 1]
        rt[b, mj] = v
        ln[b] = mb + 1
    elif kind == 1:
        v = rt[a, mi]
        w = rt[b, mj]
        _remove_insert(rt, a, ma, mi, w, mo // (nmax + 1))
        _remove_insert(rt, b, mb, mj, v, mo % (nmax + 1))
    else:
        bb = np.empty(nmax, dtype=np.int64)
        buf = np.empty(2 * nmax, dtype=np.int64)
        for t in range(mb):
            bb[t] = rt[b, t] if mo == 0 else rt[b, mb - 1 - t]
        na = 0
        for t in range(mi):
            buf[na] = rt[a, t]
            na += 1
        for t in range(mj, mb):
            buf[na] = bb[t]
            na += 1
        nb = 0
        for t in range(mj):
            buf[nmax + nb] = bb[t]
            nb += 1
        for t in range(mi, ma):
            buf[nmax + nb] = rt[a, t]
            nb += 1
        for t in range(na):
            rt[a, t] = buf[t]
        for t in range(nb):
            rt[b, t] = buf[nmax + t]
        ln[a] = na
        ln[b] = nb
    tt[a] = _cost(c, deps[a], rt[a], ln[a])
    tt[b] = _cost(c, deps[b], rt[b], ln[b])


class _Scratch:
    """Work arrays of :func:`_inter` for routes of up to ``nmax`` nodes, and the pairs of routes known to
    have no improving move between them (by their nodes; at most ``MAX_QUIET`` kept)."""

    MAX_QUIET = 200_000

    def __init__(self, nmax: int) -> None:
        self.ws = np.empty((4, nmax + 1))
        self.c3a = np.empty((nmax, 3))
        self.c3b = np.empty((nmax, 3))
        self.e3a = np.empty((nmax, 3), dtype=np.int64)
        self.e3b = np.empty((nmax, 3), dtype=np.int64)
        self.out = np.empty(5)
        self.quiet: set[bytes] = set()


def _inter(c, deps, rt, ln, tt, dirty, scratch: _Scratch | None = None) -> bool:
    """Inter-route local search on the makespan (relocate, swap*, 2-opt*) between the critical route and
    each other one, the best move first (ties: the first route, then the scan order of
    :func:`_pair_best`), until none improves; marks changed routes. A pair of routes met again with no
    improving move is not scanned again (the same moves, the same routes: only faster)."""
    kk = len(deps)
    if scratch is None:
        scratch = _Scratch(rt.shape[1])
    out = scratch.out
    quiet = scratch.quiet
    moved = False
    while True:
        a = int(np.argmax(tt))
        key_a = rt[a, : ln[a]].tobytes() + deps[a:a + 1].tobytes()
        best = -1.0
        move = None
        for b in range(kk):
            if b == a:
                continue
            key = key_a + b"|" + rt[b, : ln[b]].tobytes() + deps[b:b + 1].tobytes()
            if key in quiet:
                continue
            _pair_best(c, deps, rt, ln, tt, a, b, scratch.ws, scratch.c3a, scratch.c3b, scratch.e3a,
                       scratch.e3b, out)
            if out[1] < 0:
                if len(quiet) < _Scratch.MAX_QUIET:
                    quiet.add(key)
            elif move is None or out[0] > best:
                best = out[0]
                move = (b, int(out[1]), int(out[2]), int(out[3]), int(out[4]))
        if move is None:
            return moved
        moved = True
        b, kind, mi, mj, mo = move
        _apply_move(c, deps, rt, ln, tt, a, b, kind, mi, mj, mo)
        dirty[a] = True
        dirty[b] = True


@njit(cache=True)
def _ruin(c, deps, rt, ln, tt, seed_node, q, rank):
    """Remove ``seed_node`` and its q - 1 nearest hotspots (``rank``: hotspots by time from each)."""
    out = np.empty(q, dtype=np.int64)
    out[0] = seed_node
    cnt = 1
    for t in range(rank.shape[1]):
        if cnt >= q:
            break
        v = rank[seed_node, t]
        if v != seed_node:
            out[cnt] = v
            cnt += 1
    out = out[:cnt]
    _remove_nodes(c, deps, rt, ln, tt, out)
    return out


@njit(cache=True)
def _remove_nodes(c, deps, rt, ln, tt, out):
    """Remove the nodes ``out`` from every route (order kept) and update the routes' times; every array
    borrowed (:func:`uavai.jit.borrow`)."""
    c, deps, rt, ln, tt, out = borrow(c), borrow(deps), borrow(rt), borrow(ln), borrow(tt), borrow(out)
    kk = len(deps)
    for k in range(kk):
        m = 0
        for t in range(ln[k]):
            v = rt[k, t]
            keep = True
            for u in out:
                if u == v:
                    keep = False
                    break
            if keep:
                rt[k, m] = v
                m += 1
        ln[k] = m
        tt[k] = _cost(c, deps[k], rt[k], m)


# ---------------------------------------------------------------------------------------- driver
def _intra(c: np.ndarray, deps: np.ndarray, rt: np.ndarray, ln: np.ndarray, tt: np.ndarray,
           dirty: np.ndarray, memo: dict[bytes, np.ndarray] | None = None) -> None:
    """2-opt + Or-opt on every dirty route (our single-UAV local search), depot fixed at the front.

    ``memo`` (for one matrix ``c``): the improved order of every route already improved, by its node
    sequence. The search is deterministic, so a route met again (the ruin-and-recreate rounds rebuild
    many) gets the same order without searching again."""
    for k in np.flatnonzero(dirty):
        m = int(ln[k])
        if m >= 3:
            nodes = np.concatenate([[deps[k]], rt[k, :m]])
            key = nodes.tobytes()
            order = None if memo is None else memo.get(key)
            if order is None:
                order = nodes[descend_from_order(c[nodes[:, None], nodes])[1:]]
                if memo is not None:
                    memo[key] = order
            rt[k, :m] = order
            tt[k] = _cost(c, deps[k], rt[k], m)
        dirty[k] = False


def _local_search(c, deps, rt, ln, tt, memo: dict[bytes, np.ndarray] | None = None,
                  scratch: _Scratch | None = None) -> None:
    dirty = np.ones(len(deps), dtype=np.bool_)
    _intra(c, deps, rt, ln, tt, dirty, memo)
    for _ in range(100):
        if not _inter(c, deps, rt, ln, tt, dirty, scratch):
            break
        _intra(c, deps, rt, ln, tt, dirty, memo)


def _key(tt: np.ndarray) -> tuple[float, float]:
    return float(tt.max()), float(tt.sum())


def _better(a: tuple[float, float], b: tuple[float, float]) -> bool:
    tol = 1e-9 * max(1.0, b[0])
    return a[0] < b[0] - tol or (a[0] <= b[0] + tol and a[1] < b[1] - tol)


def construct(c: np.ndarray, deps: np.ndarray, hotspots: np.ndarray) -> list[np.ndarray]:
    """Step 1: initial routes (node ids of ``c``) over ``hotspots`` for the UAVs at ``deps``."""
    kk = len(deps)
    n = len(hotspots)
    if n == 0:
        return [np.zeros(0, dtype=np.int64) for _ in range(kk)]
    nodes = np.concatenate([[deps[0]], hotspots])
    sub = np.ascontiguousarray(c[np.ix_(nodes, nodes)])
    tour = improve_tour(sub, nearest_neighbour_tour(sub, 0))
    tour = np.roll(tour, -int(np.flatnonzero(tour == 0)[0]))
    order = nodes[tour[1:]]
    if np.all(deps == deps[0]) or kk == 1:
        cuts, seq = _split(c, int(deps[0]), order, kk)
        return [seq[cuts[k]: cuts[k + 1]].copy() for k in range(kk)]
    rt = np.zeros((kk, n), dtype=np.int64)
    ln = np.zeros(kk, dtype=np.int64)
    tt = np.zeros(kk)
    _insert_greedy(c, deps, rt, ln, tt, order)
    return [rt[k, : ln[k]].copy() for k in range(kk)]


def improve_fleet(c: np.ndarray, deps: np.ndarray, routes: list[np.ndarray], *, kicks: int = 0,
                  seed: int = 0, accept: float = ACCEPT, stall: int = 0) -> list[np.ndarray]:
    """Steps 2-3 on routes of node ids of the symmetric time matrix ``c`` (route k from node deps[k]).

    ``stall`` = 0: exactly ``kicks`` kicks, the acceptance threshold shrinking linearly to 0 over them.
    ``stall`` > 0: at most ``kicks``, stopped after ``stall`` kicks in a row without a better makespan;
    the threshold shrinks linearly to 0 over the kicks since the last better makespan (back to
    ``accept`` with each one).

    Returns routes over the same nodes whose makespan (largest closed-route sum of ``c``) is never
    larger than the input's; same seed, same routes.
    """
    c = np.ascontiguousarray(c, dtype=np.float64)
    deps = np.ascontiguousarray(deps, dtype=np.int64)
    kk = len(deps)
    if len(routes) != kk:
        raise SolverError(f"fleet local search: {len(routes)} routes for {kk} depots")
    if c.ndim != 2 or c.shape[0] != c.shape[1] or not np.isfinite(c).all():
        raise SolverError("fleet local search: expected a finite square time matrix")
    hot = np.concatenate([np.zeros(0, dtype=np.int64), *[np.asarray(r, dtype=np.int64) for r in routes]])
    n = len(hot)
    if kicks < 0:
        raise SolverError(f"fleet local search: expected kicks >= 0, got {kicks}")
    if stall < 0:
        raise SolverError(f"fleet local search: expected stall >= 0, got {stall}")
    rt = np.zeros((kk, max(n, 1)), dtype=np.int64)
    ln = np.zeros(kk, dtype=np.int64)
    for k, r in enumerate(routes):
        ln[k] = len(r)
        rt[k, : len(r)] = r
    tt = np.array([_cost_py(c, int(deps[k]), rt[k], int(ln[k])) for k in range(kk)])
    if n == 0 or kk == 1:
        if kk == 1:
            _intra(c, deps, rt, ln, tt, np.ones(1, dtype=np.bool_))
        return [rt[k, : ln[k]].copy() for k in range(kk)]
    memo: dict[bytes, np.ndarray] = {}
    scratch = _Scratch(rt.shape[1])
    _local_search(c, deps, rt, ln, tt, memo, scratch)
    best = (rt.copy(), ln.copy(), tt.copy())
    cur = (rt.copy(), ln.copy(), tt.copy())
    if kicks and n >= 4:
        rng = np.random.default_rng(seed)
        rank = np.ascontiguousarray(hot[np.argsort(c[np.ix_(hot, hot)], axis=1, kind="stable")])
        full_rank = np.zeros((c.shape[0], n), dtype=np.int64)
        full_rank[hot] = rank
        lo, hi = max(2, round(RUIN[0] * n)), max(4, round(RUIN[1] * n))
        since = 0
        for it in range(kicks):
            if stall and since >= stall:
                break
            since += 1
            q = int(rng.integers(lo, hi + 1))
            v = int(hot[rng.integers(n)])
            removed = _ruin(c, deps, rt, ln, tt, v, min(q, n), full_rank)
            rng.shuffle(removed)
            _insert_greedy(c, deps, rt, ln, tt, removed)
            _local_search(c, deps, rt, ln, tt, memo, scratch)
            key = _key(tt)
            best_key = _key(best[2])
            # record-to-record travel: within a threshold of the best, shrinking linearly to 0
            frac = since / stall if stall else it / kicks
            threshold = accept * max(0.0, 1.0 - frac) * best_key[0]
            if key[0] <= best_key[0] + threshold or not _better(_key(cur[2]), key):
                cur = (rt.copy(), ln.copy(), tt.copy())
                if _better(key, best_key):
                    best = (rt.copy(), ln.copy(), tt.copy())
                    since = 0
            else:
                rt[:], ln[:], tt[:] = cur[0], cur[1], cur[2]
    rt, ln, _ = best
    return [rt[k, : ln[k]].copy() for k in range(kk)]


def _cost_py(c: np.ndarray, dep: int, nodes: np.ndarray, m: int) -> float:
    return float(_cost(c, dep, nodes, m))
