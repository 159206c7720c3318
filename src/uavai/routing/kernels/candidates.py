"""Alpha-nearness candidate lists for the local search on points (Helsgaun's LKH, numba).

``alpha_candidates(xy, near, k=5, *, special=0, iterations=None) -> Candidates``
    ``xy`` float64[n, 2] points, ``near`` int64[n, m] their nearest other points, nearest first (the
    k-d tree's lists of :func:`uavai.routing.kernels.local_search.neighbour_lists_xy`). Returns the ``k``
    alpha-nearest other nodes of every node (ties: by the pi-transformed distance, then by id), their
    alpha values, the node penalties ``pi`` and the lower bound of the best 1-tree.

How (K. Helsgaun, "An effective implementation of the Lin-Kernighan traveling salesman heuristic",
EJOR 126, 2000, §4.1-4.2; docs/optimizer.md, "Alpha-nearness candidates"):

1. a sparse graph: for every node its first ``SPARSE_NEAREST`` nearest points and its
   ``QUADRANT_NEAREST`` nearest in each of the four quadrants around it among the ``m`` of ``near``,
   made symmetric;
2. minimum 1-trees on it: a minimum spanning tree of every node but the special node (Prim, a binary
   heap), plus the special node's two cheapest edges, under the transformed costs
   c(i, j) = d(i, j) + pi_i + pi_j; its length minus 2 sum(pi) is a lower bound on every tour;
3. the penalties by subgradient ascent (Held and Karp): pi_i += t_k (0.7 v_i + 0.3 v_i'), v = the
   1-tree degree minus 2 (v' the previous iteration's), with the step schedule of Volgenant and Jonker
   (1982), t_1 = 0.3 W / n (:data:`ASCENT_STEP`) decreasing as a quadratic to 0 at the last
   iteration; the penalties of the best bound are kept; it stops early when the 1-tree is a tour;
4. alpha(i, j) = the increase of the minimum 1-tree's length when the edge (i, j) is forced in:
   c(i, j) - beta(i, j) with beta the longest edge on the tree path from i to j (computed for every j
   in O(n) per node i, in the tree's topological order: O(n^2) time, O(n) memory, over every node, not
   only the sparse graph's); for an edge at the special node, c(s, j) minus its second-cheapest edge
   (0 when (s, j) is one of its two). A tree edge has alpha 0.

When the sparse graph (without the special node) is not connected, Prim joins the next unreached node
to its nearest reached one: the tree is then a spanning tree, not necessarily the minimum one, and
the alpha values are relative to it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from uavai.errors import SolverError
from uavai.jit import njit

__all__ = ["ALPHA_K", "ASCENT_STEP", "POOL", "QUADRANT_NEAREST", "SPARSE_NEAREST", "Candidates",
           "alpha_candidates", "default_iterations", "sparse_graph"]

ALPHA_K = 5
"""Candidates kept per node: the 5 alpha-nearest (LKH's default, Helsgaun 2000 §4.2)."""
SPARSE_NEAREST = 10
"""Nearest points of each node in the sparse graph of the 1-trees (our choice: the ILS's K)."""
QUADRANT_NEAREST = 2
"""Nearest points per quadrant added to the sparse graph (LKH's quadrant candidates, our count)."""
POOL = 30
"""Nearest points the quadrant neighbours are chosen from (the ``near`` lists' width in the ILS)."""
ASCENT_STEP = 0.3
"""First subgradient step t_1 = 0.3 W / n (W the first 1-tree's bound): measured at N = 1000 and
10,000, 100 iterations reach within 0.1 % of the bound of 300 iterations; 0.01 (the textbook value)
stays 0.5-2.5 % lower (docs/optimizer.md)."""


class Candidates(NamedTuple):
    """The alpha-nearest candidates of every node (``cand`` int64[n, k], ``alpha`` float64[n, k] in
    the same order), the penalties ``pi`` (float64[n]) and the 1-tree lower bound ``bound``."""

    cand: np.ndarray
    alpha: np.ndarray
    pi: np.ndarray
    bound: float


def default_iterations(n: int) -> int:
    """Subgradient iterations for ``n`` nodes: 100 (each costs a minimum spanning tree, O(n log n))."""
    del n
    return 100


@njit(cache=True)
def _d(xy: np.ndarray, i: int, j: int) -> float:
    dx = xy[i, 0] - xy[j, 0]
    dy = xy[i, 1] - xy[j, 1]
    return np.sqrt(dx * dx + dy * dy)


@njit(cache=True)
def _heap_push(hk, hv, hf, size, key, v, f) -> int:
    i = size
    while i > 0:
        p = (i - 1) // 2
        if hk[p] <= key:
            break
        hk[i] = hk[p]
        hv[i] = hv[p]
        hf[i] = hf[p]
        i = p
    hk[i] = key
    hv[i] = v
    hf[i] = f
    return size + 1


@njit(cache=True)
def _heap_pop(hk, hv, hf, size) -> int:
    """Remove the root (read it before the call); return the new size."""
    size -= 1
    key = hk[size]
    v = hv[size]
    f = hf[size]
    i = 0
    while True:
        c = 2 * i + 1
        if c >= size:
            break
        if c + 1 < size and hk[c + 1] < hk[c]:
            c += 1
        if hk[c] >= key:
            break
        hk[i] = hk[c]
        hv[i] = hv[c]
        hf[i] = hf[c]
        i = c
    if size > 0:
        hk[i] = key
        hv[i] = v
        hf[i] = f
    return size


@njit(cache=True)
def _special_pair(xy, pi, s) -> tuple:
    """The special node's cheapest and second-cheapest transformed edges: (c1, j1, c2, j2)."""
    n = len(xy)
    c1 = np.inf
    c2 = np.inf
    j1 = -1
    j2 = -1
    for j in range(n):
        if j == s:
            continue
        c = _d(xy, s, j) + pi[s] + pi[j]
        if c < c1:
            c2, j2 = c1, j1
            c1, j1 = c, j
        elif c < c2:
            c2, j2 = c, j
    return c1, j1, c2, j2


@njit(cache=True)
def _one_tree(xy, pi, start, adj, s, dad, order, cdad, deg) -> float:
    """Minimum 1-tree under c(i, j) = d(i, j) + pi_i + pi_j on the sparse graph (CSR ``start``,
    ``adj``): fills the tree (``dad``, -1 at the root and the special node; ``order`` topological,
    n - 1 nodes; ``cdad`` the cost of the edge to the parent) and the degrees; returns the bound
    (1-tree length - 2 sum(pi))."""
    n = len(xy)
    cap = len(adj) + n + 1
    hk = np.empty(cap)
    hv = np.empty(cap, dtype=np.int64)
    hf = np.empty(cap, dtype=np.int64)
    in_tree = np.zeros(n, dtype=np.bool_)
    in_tree[s] = True
    for i in range(n):
        dad[i] = -1
        deg[i] = 0
        cdad[i] = 0.0
    total = 0.0
    size = 0
    v = 0 if s != 0 else 1
    f = -1
    key = 0.0
    cnt = 0
    scan = 0
    while True:
        in_tree[v] = True
        order[cnt] = v
        cnt += 1
        dad[v] = f
        if f >= 0:
            cdad[v] = key
            total += key
            deg[v] += 1
            deg[f] += 1
        if cnt == n - 1:
            break
        for q in range(start[v], start[v + 1]):
            u = adj[q]
            if not in_tree[u]:
                size = _heap_push(hk, hv, hf, size, _d(xy, v, u) + pi[v] + pi[u], u, v)
        v = -1
        while size > 0:
            key = hk[0]
            u = hv[0]
            f = hf[0]
            size = _heap_pop(hk, hv, hf, size)
            if not in_tree[u]:
                v = u
                break
        if v < 0:                       # the sparse graph is not connected: join the next node
            while in_tree[scan]:
                scan += 1
            v = scan
            key = np.inf
            f = -1
            for w in range(n):
                if in_tree[w] and w != s:
                    c = _d(xy, v, w) + pi[v] + pi[w]
                    if c < key:
                        key = c
                        f = w
    c1, j1, c2, j2 = _special_pair(xy, pi, s)
    total += c1 + c2
    deg[s] = 2
    deg[j1] += 1
    deg[j2] += 1
    psum = 0.0
    for i in range(n):
        psum += pi[i]
    return total - 2.0 * psum


@njit(cache=True)
def _ascent(xy, start, adj, s, iterations, best_pi, step) -> float:
    """Subgradient ascent on the penalties (module docstring, step 3, with t_1 = ``step`` W / n);
    returns the best bound and leaves its penalties in ``best_pi``."""
    n = len(xy)
    pi = np.zeros(n)
    v_prev = np.zeros(n)
    dad = np.empty(n, dtype=np.int64)
    order = np.empty(n, dtype=np.int64)
    cdad = np.empty(n)
    deg = np.empty(n, dtype=np.int64)
    best = -np.inf
    best_pi[:] = 0.0
    t1 = 0.0
    m = iterations
    for k in range(1, m + 1):
        w = _one_tree(xy, pi, start, adj, s, dad, order, cdad, deg)
        if w > best:
            best = w
            for qq in range(n):
                best_pi[qq] = pi[qq]
        if k == 1:
            t1 = step * abs(w) / n
        tour = True
        for i in range(n):
            if deg[i] != 2:
                tour = False
                break
        if tour or k == m or m < 3:
            break
        tk = t1 * ((k - 1) * (2 * m - 5) / (2 * (m - 1)) - (k - 2)
                   + (k - 1) * (k - 2) / (2 * (m - 1) * (m - 2)))
        for i in range(n):
            g = deg[i] - 2.0
            pi[i] += tk * (0.7 * g + 0.3 * v_prev[i])
            v_prev[i] = g
    return best


@njit(cache=True)
def _insert(cand, alph, sec, i, m, k, j, a, c) -> int:
    """Insert (j, alpha a, cost c) into node i's sorted list of ``m`` (<= k) entries; return the count."""
    p = m
    while p > 0:
        pa = alph[i, p - 1]
        if pa < a or (pa == a and (sec[p - 1] < c or (sec[p - 1] == c and cand[i, p - 1] < j))):
            break
        p -= 1
    if p >= k:
        return m
    last = m if m < k else k - 1
    for q in range(last, p, -1):
        cand[i, q] = cand[i, q - 1]
        alph[i, q] = alph[i, q - 1]
        sec[q] = sec[q - 1]
    cand[i, p] = j
    alph[i, p] = a
    sec[p] = c
    return m + 1 if m < k else k


@njit(cache=True)
def _alpha_lists(xy, pi, dad, order, cdad, s, k, cand, alph) -> None:
    """The ``k`` alpha-nearest nodes of every node (module docstring, step 4)."""
    n = len(xy)
    c2 = _special_pair(xy, pi, s)[2]
    beta = np.empty(n)
    mark = np.full(n, -1, dtype=np.int64)
    sec = np.empty(k)
    for i in range(n):
        m = 0
        if i == s:
            for j in range(n):
                if j != s:
                    c = _d(xy, s, j) + pi[s] + pi[j]
                    m = _insert(cand, alph, sec, i, m, k, j, max(c - c2, 0.0), c)
            continue
        mark[i] = i
        beta[i] = -np.inf
        u = i
        while dad[u] >= 0:
            p = dad[u]
            beta[p] = max(beta[u], cdad[u])
            mark[p] = i
            u = p
        pii = pi[i]
        for q in range(n - 1):
            j = order[q]
            if j == i:
                continue
            if mark[j] != i:
                beta[j] = max(beta[dad[j]], cdad[j])
            if m == k:                  # prune without the square root: alpha above the worst kept
                t = alph[i, k - 1] + beta[j] - pii - pi[j]
                if t < 0.0:
                    continue
                dx = xy[i, 0] - xy[j, 0]
                dy = xy[i, 1] - xy[j, 1]
                if dx * dx + dy * dy > t * t * (1.0 + 1e-9) + 1e-300:
                    continue
            c = _d(xy, i, j) + pii + pi[j]
            m = _insert(cand, alph, sec, i, m, k, j, c - beta[j], c)
        c = _d(xy, i, s) + pii + pi[s]
        _insert(cand, alph, sec, i, m, k, s, max(c - c2, 0.0), c)


def sparse_graph(xy: np.ndarray, near: np.ndarray, nearest: int = SPARSE_NEAREST,
                 quadrant: int = QUADRANT_NEAREST) -> tuple[np.ndarray, np.ndarray]:
    """The symmetric sparse graph of the 1-trees as CSR arrays (``start`` int64[n + 1], ``adj``):
    each node's ``nearest`` nearest points and its ``quadrant`` nearest per quadrant among ``near``."""
    n, m = near.shape
    keep = np.zeros((n, m), dtype=bool)
    keep[:, :min(nearest, m)] = True
    if quadrant > 0 and m > 0:
        delta = xy[near] - xy[:, None, :]
        quad = (delta[:, :, 0] < 0) * 2 + (delta[:, :, 1] < 0)
        for q in range(4):
            inq = quad == q
            keep |= inq & (np.cumsum(inq, axis=1) <= quadrant)
    rows = np.repeat(np.arange(n, dtype=np.int64), keep.sum(axis=1))
    cols = near[keep].astype(np.int64)
    key = np.unique(np.concatenate([rows * n + cols, cols * n + rows]))
    src, dst = key // n, key % n
    start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(src, minlength=n), out=start[1:])
    return start, np.ascontiguousarray(dst)


def alpha_candidates(xy: np.ndarray, near: np.ndarray, k: int = ALPHA_K, *, special: int = 0,
                     iterations: int | None = None) -> Candidates:
    """The ``k`` alpha-nearest candidates of every point (module docstring); deterministic.

    ``near`` int64[n, m]: nearest other points of each point, nearest first (m >= 1). ``iterations``
    of the subgradient ascent (default :func:`default_iterations`; 0: pi = 0, the plain minimum
    1-tree).
    """
    xy = np.ascontiguousarray(xy, dtype=np.float64)
    near = np.ascontiguousarray(near, dtype=np.int64)
    n = len(xy)
    if xy.ndim != 2 or xy.shape[1] != 2 or not np.isfinite(xy).all():
        raise SolverError("alpha candidates: expected finite points of shape (n, 2)")
    if n < 3:
        raise SolverError(f"alpha candidates: expected at least 3 points, got {n}")
    if near.ndim != 2 or len(near) != n or near.shape[1] < 1:
        raise SolverError("alpha candidates: expected neighbour lists of shape (n, m >= 1)")
    if not 0 <= special < n:
        raise SolverError(f"alpha candidates: special node {special} not in 0..{n - 1}")
    k = min(int(k), n - 1)
    if k < 1:
        raise SolverError(f"alpha candidates: expected k >= 1, got {k}")
    iterations = default_iterations(n) if iterations is None else int(iterations)
    start, adj = sparse_graph(xy, near)
    pi = np.zeros(n)
    if iterations > 0:
        _ascent(xy, start, adj, special, iterations, pi, ASCENT_STEP)
    dad = np.empty(n, dtype=np.int64)
    order = np.empty(n, dtype=np.int64)
    cdad = np.empty(n)
    deg = np.empty(n, dtype=np.int64)
    bound = _one_tree(xy, pi, start, adj, special, dad, order, cdad, deg)
    cand = np.empty((n, k), dtype=np.int64)
    alph = np.empty((n, k))
    _alpha_lists(xy, pi, dad, order, cdad, special, k, cand, alph)
    return Candidates(cand, alph, pi, float(bound))
