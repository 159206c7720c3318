"""Tours as arrays, for the compiled local search (numba): the splitmix64 random numbers, the cost of an
edge (from a table or from the points), and the moves that change a tour in place - position updates,
reversals, 2-opt and segment moves - each recording the positions it writes in a journal (``jr``, ``jn``)
so that a rejected kick is undone; the queue of active nodes (don't-look bits).

Shared by :mod:`uavai.routing.kernels.local_search` (2-opt, Or-opt, Or-3opt, the kicks) and
:mod:`uavai.routing.kernels.lk` (the LK step); :mod:`uavai.routing.prize.search` draws from the same
generator.
"""

from __future__ import annotations

import numpy as np

from uavai.jit import njit

_EPS = 1e-10
"""Least gain that counts as an improvement (metres, or the cost's unit)."""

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
def _c(cost: np.ndarray, xy: np.ndarray, i: int, j: int) -> float:
    """Cost of the edge (i, j): Euclidean from the points ``xy`` when it has rows, else ``cost[i, j]``."""
    if xy.shape[0] > 0:
        dx = xy[i, 0] - xy[j, 0]
        dy = xy[i, 1] - xy[j, 1]
        return np.sqrt(dx * dx + dy * dy)
    return cost[i, j]


@njit(cache=True)
def _wrap(x: int, n: int) -> int:
    """x modulo n for -n <= x < 2 n (a compare instead of a division)."""
    if x >= n:
        return x - n
    if x < 0:
        return x + n
    return x


@njit(cache=True)
def _is_fixed(u: int, v: int, fa: int, fb: int) -> bool:
    return (u == fa and v == fb) or (u == fb and v == fa)


@njit(cache=True)
def _tour_length(cost: np.ndarray, xy: np.ndarray, tour: np.ndarray) -> float:
    n = len(tour)
    total = 0.0
    for i in range(n):
        total += _c(cost, xy, tour[i], tour[(i + 1) % n])
    return total


@njit(cache=True)
def _put(tour: np.ndarray, pos: np.ndarray, p: int, v: int, jr: np.ndarray, jn: np.ndarray) -> None:
    """tour[p] = v, logging the position in the journal ``jr`` (count ``jn[0]``, beyond its size: full)."""
    tour[p] = v
    pos[v] = p
    k = jn[0]
    if k < len(jr):
        jr[k] = p
    jn[0] = k + 1


@njit(cache=True)
def _reverse(tour, pos, i, j, jr, jn) -> None:
    """Reverse the cyclic stretch of positions i..j (or its complement, whichever is shorter).

    Both give the same cycle; only the orientation of the array differs.
    """
    n = len(tour)
    inner = _wrap(j - i, n) + 1
    if 2 * inner > n:
        i, j = _wrap(j + 1, n), _wrap(i - 1, n)
        inner = n - inner
    for _ in range(inner // 2):
        a = tour[i]
        b = tour[j]
        _put(tour, pos, i, b, jr, jn)
        _put(tour, pos, j, a, jr, jn)
        i += 1
        if i == n:
            i = 0
        j -= 1
        if j < 0:
            j = n - 1


@njit(cache=True)
def _move2(tour, pos, a, a2, b, b2, jr, jn) -> None:
    """2-opt move: remove edges (a, a2), (b, b2), add (a, b), (a2, b2).

    Requires the same orientation for both edges: a2 = succ(a) and b2 = succ(b), or both preds.
    """
    n = len(tour)
    if tour[_wrap(pos[a] + 1, n)] == a2:
        _reverse(tour, pos, pos[a2], pos[b], jr, jn)
    else:
        _reverse(tour, pos, pos[a], pos[b2], jr, jn)


@njit(cache=True)
def _move_segment(tour, pos, s1, seg_len, x, rev, seg, jr, jn) -> None:
    """Or-opt move: the forward segment of ``seg_len`` nodes starting at ``s1`` goes between ``x`` and
    succ(x) (``x`` outside the segment), reversed when ``rev``. Shifts the shorter side of the tour;
    ``seg`` is a scratch array of at least 3 entries."""
    n = len(tour)
    i = pos[s1]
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
            _put(tour, pos, (i + k) % n, tour[(i + seg_len + k) % n], jr, jn)
        for k in range(seg_len):
            _put(tour, pos, (i + m1 + k) % n, seg[k], jr, jn)
    else:
        j = (pos[x] + 1) % n
        for k in range(m2 - 1, -1, -1):
            _put(tour, pos, (j + k + seg_len) % n, tour[(j + k) % n], jr, jn)
        for k in range(seg_len):
            _put(tour, pos, (j + k) % n, seg[k], jr, jn)


@njit(cache=True)
def _push(queue: np.ndarray, inq: np.ndarray, head_tail: np.ndarray, v: int) -> None:
    """Append ``v`` to the circular queue of active nodes unless it is already there."""
    if inq[v]:
        return
    n = len(queue)
    queue[head_tail[1] % n] = v
    head_tail[1] += 1
    inq[v] = True


@njit(cache=True, inline="always")
def _keep_three(x, t, c1, t1, c2, t2, c3, t3) -> tuple:
    """The three least costs and their tags, cheapest first (c1 <= c2 <= c3), after cost ``x`` of tag
    ``t`` is seen; a tie keeps the earlier one. Returns (c1, t1, c2, t2, c3, t3)."""
    if x < c1:
        return x, t, c1, t1, c2, t2
    if x < c2:
        return c1, t1, x, t, c2, t2
    if x < c3:
        return c1, t1, c2, t2, x, t
    return c1, t1, c2, t2, c3, t3

