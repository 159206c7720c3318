"""The active-inference core of paper §3.2: every step that the ``ain`` and ``ain-paper`` planners share.

The planners only configure these steps (see docs/planner.md for which one does what):

- :func:`split_letters`: normal letters (in the dictionary) and novel letters;
- :func:`probable_words`: n probable words over the normal letters sampled from Pi (eq. 5);
- :func:`reference_word`: the candidate of least Levenshtein distance to the dictionary (eq. 6), or
  :func:`expected_free_energy` for the choice by predicted completion time;
- :func:`word_prediction`: the Kalman prediction of [R_cum, T_cum] along a word (eq. 3c);
- :func:`insertion_surprise`: the expected surprise (Bhattacharyya distance, eq. 7) of inserting a
  letter on each edge, and :func:`insert_by_surprise` / :func:`insert_least_surprise`: the insertion
  of novel letters by least expected surprise (eq. 8), in the scenario's order or over all pairs;
- :func:`predicted_time_cost`: the predicted edge times that a surprise-reducing local search uses.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from uavai.errors import ParameterError
from uavai.jit import interpreting, njit, overload
from uavai.learning.dictionary import CHAR_BASE
from uavai.learning.surprise import bhattacharyya_2d, least_surprise
from uavai.learning.word_distance import least_distances, levenshtein_to_dictionary
from uavai.learning.word_distance import warm_up as warm_up_word_distance
from uavai.learning.world_model import WorldModel
from uavai.network.scenario import Scenario
from uavai.planners.base import PlannerError
from uavai.routing import improve_path, improve_tour, optimise_points

#: Default number n of probable words generated (paper eq. 5 leaves n open).
N_WORDS = 50
#: Whether this module's kernels are compiled (else the word drawing runs vectorised: the interpreter
#: is faster on whole arrays than on the kernel's loops).
COMPILED = not interpreting()


def split_letters(world: WorldModel, ids: Sequence[str], centres: np.ndarray | None = None) -> np.ndarray:
    """Step 1: boolean mask over ``ids``, True for normal letters (seen in training), False for novel.

    With ``centres``, a known id at another place than in training is novel (see
    :meth:`~uavai.learning.world_model.WorldModel.letter_indices`).
    """
    return world.known(ids, centres)


def probable_words(world: WorldModel, known_ids: Sequence[str], n: int,
                   rng: np.random.Generator) -> list[tuple[str, ...]]:
    """Step 2 (eq. 5): ``n`` words over all ``known_ids``, each sampled from Pi.

    A word starts at the depot; the next letter is drawn from the current letter's row of Pi restricted
    to the known letters not yet in the word and renormalised. When that row has no mass left, the
    next letter is drawn uniformly among the remaining ones. The n words are drawn together, each from
    ``rng`` (:func:`probable_rows`).
    """
    known_ids = list(known_ids)
    return [tuple(known_ids[j] for j in row) for row in probable_rows(world, known_ids, n, rng)]


def probable_rows(world: WorldModel, known_ids: Sequence[str], n: int,
                  rng: np.random.Generator, pi_bins: int = 1) -> np.ndarray:
    """:func:`probable_words` as an (n, k) array of positions in ``known_ids``.

    Step t draws n uniforms u from ``rng`` (word i takes u[i]) and gives word i the first letter whose
    cumulative renormalised mass exceeds u[i] x the total. Compiled (:func:`_draw_words`), or
    vectorised over the n words when the kernels are interpreted: the same words either way.
    """
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise ParameterError(f"probable words: expected n >= 1, got {n!r}")
    k = len(known_ids)
    if k == 0:
        return np.zeros((n, 0), dtype=np.int64)
    letters = np.array([world.letter_index[h] for h in known_ids], dtype=np.int64)
    if pi_bins > 1:
        return _binned_rows(world.pi_time(pi_bins), letters, n, rng)
    sub = world.pi[np.ix_(np.concatenate([[0], letters]), letters)]   # row 0: the depot
    if COMPILED:
        return _draw_words(np.ascontiguousarray(sub, dtype=np.float64), rng.random((k, n)))
    return _binned_rows(world.pi[None, :, :], letters, n, rng)     # the same draws, one bin


def _binned_rows(pis: np.ndarray, letters: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """:func:`probable_rows` with Pi conditioned on the time left: step t of a word of k letters draws
    from bin floor(B t / (k + 1)) of ``pis`` (B, L, L) (as :func:`time_binned_counts` bins the training
    words' transitions), the rest as the global version (vectorised over the n words)."""
    k = len(letters)
    bins = pis.shape[0]
    idx = np.concatenate([[0], letters])
    subs = pis[:, idx][:, :, letters]                        # (B, k + 1, k), row 0: the depot
    cur = np.zeros(n, dtype=np.int64)
    free = np.ones((n, k), dtype=bool)
    out = np.empty((n, k), dtype=np.int64)
    rows = np.arange(n)
    for t in range(k):
        sub = subs[min(bins - 1, (bins * t) // (k + 1))]
        p = sub[cur] * free
        mass = p.sum(axis=1)
        p = np.where(mass[:, None] > 0, p, free.astype(float))
        cdf = np.cumsum(p, axis=1)
        r = rng.random(n) * cdf[:, -1]
        choice = np.argmax(cdf > r[:, None], axis=1)
        out[:, t] = choice
        free[rows, choice] = False
        cur = choice + 1
    return out


@njit(cache=True)
def _draw_words(sub: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The words of :func:`probable_rows` from the uniforms ``u`` (k, n), step t of word i from u[t, i],
    with the vectorised version's operations (p = Pi row x free, a row without mass -> the free
    letters uniformly, cumulative sum, first index above u x total, 0 when none)."""
    k = sub.shape[1]
    n = u.shape[1]
    out = np.empty((n, k), dtype=np.int64)
    p = np.empty(k)
    for i in range(n):
        free = np.ones(k, dtype=np.bool_)
        cur = 0
        for t in range(k):
            mass = 0.0
            for j in range(k):
                p[j] = sub[cur, j] * (1.0 if free[j] else 0.0)
                mass += p[j]
            if not mass > 0:
                for j in range(k):
                    p[j] = 1.0 if free[j] else 0.0
            for j in range(1, k):
                p[j] = p[j - 1] + p[j]
            r = u[t, i] * p[k - 1]
            choice = 0
            for j in range(k):
                if p[j] > r:
                    choice = j
                    break
            out[i, t] = choice
            free[choice] = False
            cur = choice + 1
    return out


def reference_word(world: WorldModel, candidates: Sequence[Sequence[str]]) -> tuple[str, ...]:
    """Step 3 (eq. 6): the candidate with the least Levenshtein distance to the dictionary (first on ties)."""
    if not candidates:
        raise PlannerError("reference word: no candidate words")
    dist = levenshtein_to_dictionary(world, candidates)
    return tuple(candidates[int(np.argmin(dist))])


def word_prediction(mean: np.ndarray, cov: np.ndarray, seq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Kalman prediction of [R_cum, T_cum] at the end of the node sequence ``seq`` (eq. 3c, closed form:
    the sums of the generalized letters' increments and covariances along the word)."""
    a, b = seq[:-1], seq[1:]
    return mean[a, b].sum(axis=0), cov[a, b].sum(axis=0)


def insertion_surprise(mean: np.ndarray, cov: np.ndarray, seq: np.ndarray, new: int, obs_var: float,
                       ref: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Expected surprise (eq. 7) of inserting node ``new`` on each edge of the node sequence ``seq``.

    Candidate t replaces edge (seq[t], seq[t + 1]) by two edges through ``new``; its predicted
    [R_cum, T_cum] is compared with the prediction of ``seq`` itself (the reference), both seen
    through the observation model (eq. 3d: covariance + obs_var I).
    """
    if COMPILED and mean.dtype == cov.dtype == np.float64:
        # the arithmetic compiled (the same operations in the same order), the logarithms by NumPy as in
        # bhattacharyya_2d: NumPy's log and the C library's differ in the last bit of some values
        seq = np.ascontiguousarray(seq, dtype=np.int64)
        mu0, p0 = ref if ref is not None else _word_sums(mean, cov, seq)
        maha, det, det1, det2 = _insertion_terms(mean, cov, seq, int(new), np.asarray(mu0, dtype=np.float64),
                                                 np.asarray(p0, dtype=np.float64), float(obs_var))
        return 0.125 * maha + 0.5 * (np.log(det) - 0.5 * (np.log(det1) + np.log(det2)))
    mu0, p0 = ref if ref is not None else word_prediction(mean, cov, seq)
    a, b = seq[:-1], seq[1:]
    mu = mu0 - mean[a, b] + mean[a, new] + mean[new, b]
    p = p0 - cov[a, b] + cov[a, new] + cov[new, b]
    r = obs_var * np.eye(2)
    return bhattacharyya_2d(mu0, p0 + r, mu, p + r)


@njit(cache=True)
def _word_sums(mean: np.ndarray, cov: np.ndarray, seq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`word_prediction` compiled: the same sums, edge after edge (as NumPy sums along axis 0)."""
    mu = np.zeros(2)
    p = np.zeros((2, 2))
    for t in range(len(seq) - 1):
        a = seq[t]
        b = seq[t + 1]
        mu[0] += mean[a, b, 0]
        mu[1] += mean[a, b, 1]
        p[0, 0] += cov[a, b, 0, 0]
        p[0, 1] += cov[a, b, 0, 1]
        p[1, 0] += cov[a, b, 1, 0]
        p[1, 1] += cov[a, b, 1, 1]
    return mu, p


@njit(cache=True)
def _insertion_terms(mean: np.ndarray, cov: np.ndarray, seq: np.ndarray, new: int, mu0: np.ndarray,
                     p0: np.ndarray, obs_var: float) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """:func:`insertion_surprise`'s terms before the logarithms, with the operations of its NumPy form
    and :func:`~uavai.learning.surprise.bhattacharyya_2d` in the same order: (Mahalanobis term, det S,
    det of the reference's covariance, det of each candidate's covariance), both seen through the
    observation model (+ obs_var I)."""
    m = len(seq) - 1
    maha = np.empty(m)
    det = np.empty(m)
    det2 = np.empty(m)
    c00 = p0[0, 0] + obs_var
    c01 = p0[0, 1] + 0.0
    c10 = p0[1, 0] + 0.0
    c11 = p0[1, 1] + obs_var
    det1 = c00 * c11 - c01 * c10
    for t in range(m):
        a = seq[t]
        b = seq[t + 1]
        mx = mu0[0] - mean[a, b, 0] + mean[a, new, 0] + mean[new, b, 0]
        my = mu0[1] - mean[a, b, 1] + mean[a, new, 1] + mean[new, b, 1]
        q00 = p0[0, 0] - cov[a, b, 0, 0] + cov[a, new, 0, 0] + cov[new, b, 0, 0] + obs_var
        q01 = p0[0, 1] - cov[a, b, 0, 1] + cov[a, new, 0, 1] + cov[new, b, 0, 1] + 0.0
        q10 = p0[1, 0] - cov[a, b, 1, 0] + cov[a, new, 1, 0] + cov[new, b, 1, 0] + 0.0
        q11 = p0[1, 1] - cov[a, b, 1, 1] + cov[a, new, 1, 1] + cov[new, b, 1, 1] + obs_var
        sa = 0.5 * (c00 + q00)
        sb = 0.5 * (c01 + q01)
        sc = 0.5 * (c10 + q10)
        sd = 0.5 * (c11 + q11)
        d = sa * sd - sb * sc
        dx = mu0[0] - mx
        dy = mu0[1] - my
        maha[t] = (sd * dx * dx - (sb + sc) * dx * dy + sa * dy * dy) / d
        det[t] = d
        det2[t] = q00 * q11 - q01 * q10
    return maha, det, det1, det2


def insert_by_surprise(mean: np.ndarray, cov: np.ndarray, seq: Sequence[int], new_nodes: Sequence[int],
                       obs_var: float) -> np.ndarray:
    """Step 4 (eqs. 7-8): insert ``new_nodes`` one at a time, in the order given, each on the edge of
    least expected surprise; the winning word is the reference for the next letter."""
    seq = np.asarray(seq, dtype=np.int64)
    for k in new_nodes:
        ups = insertion_surprise(mean, cov, seq, int(k), obs_var)
        t = least_surprise(ups) + 1
        seq = np.concatenate((seq[:t], np.array([int(k)], dtype=np.int64), seq[t:]))
    return seq

def known_reference(world: WorldModel, scenario: Scenario, n_words: int,
                    rng: np.random.Generator, pi_bins: int = 1) -> tuple[str, ...]:
    """Steps 1-3 of §3.2: the reference word (eq. 6) over the scenario's normal letters; ``pi_bins`` > 1
    draws the probable words from Pi conditioned on the time left (:meth:`WorldModel.pi_time`)."""
    known = split_letters(world, scenario.ids, scenario.centres)
    known_ids = [h for h, k in zip(scenario.ids, known, strict=True) if k]
    if len(known_ids) <= 1:
        return tuple(known_ids)
    rows = probable_rows(world, known_ids, n_words, rng, pi_bins)   # = reference_word(probable_words(...))
    letters = np.array([world.letter_index[h] for h in known_ids], dtype=np.int64)
    codes = np.ascontiguousarray(letters[rows] + CHAR_BASE, dtype="<u4")
    words = codes.view(f"<U{len(known_ids)}").ravel().tolist()   # letters_to_string of each row
    best = rows[int(np.argmin(least_distances(world, words)))]
    return tuple(known_ids[j] for j in best)


@njit(cache=True, inline="always")
def _bhattacharyya_delta(p0: np.ndarray, dm0: float, dm1: float, d00: float, d01: float,
                         d10: float, d11: float, r: float) -> float:
    """Eq. 7 between N(mu0, P0 + rI) and N(mu0 + dm, P0 + dP + rI) (2-D, explicit inverses)."""
    a, b, c, e, det, log_term = _bhattacharyya_terms(p0, d00, d01, d10, d11, r)
    maha = (e * dm0 * dm0 - (b + c) * dm0 * dm1 + a * dm1 * dm1) / det
    return 0.125 * maha + log_term


@njit(cache=True)
def _global_insertion(mean: np.ndarray, cov: np.ndarray, seq0: np.ndarray, pending: np.ndarray,
                      obs_var: float) -> np.ndarray:
    """Insert every node of ``pending``: at each step the (node, edge) pair of least expected surprise
    (eq. 8 over all pairs) relative to the current word's prediction, which then becomes the reference."""
    m = len(seq0)
    k = len(pending)
    seq = np.empty(m + k, dtype=np.int64)
    for qq in range(m):
        seq[qq] = seq0[qq]
    length = m
    mu0 = np.zeros(2)
    p0 = np.zeros((2, 2))
    for t in range(m - 1):
        a = seq[t]
        b = seq[t + 1]
        mu0 += mean[a, b]
        p0 += cov[a, b]
    done = np.zeros(k, dtype=np.bool_)
    for _ in range(k):
        best = np.inf
        best_i = -1
        best_t = -1
        for i in range(k):
            if done[i]:
                continue
            v = pending[i]
            for t in range(length - 1):
                a = seq[t]
                b = seq[t + 1]
                dm0 = mean[a, v, 0] + mean[v, b, 0] - mean[a, b, 0]
                dm1 = mean[a, v, 1] + mean[v, b, 1] - mean[a, b, 1]
                ups = _bhattacharyya_delta(
                    p0, dm0, dm1,
                    cov[a, v, 0, 0] + cov[v, b, 0, 0] - cov[a, b, 0, 0],
                    cov[a, v, 0, 1] + cov[v, b, 0, 1] - cov[a, b, 0, 1],
                    cov[a, v, 1, 0] + cov[v, b, 1, 0] - cov[a, b, 1, 0],
                    cov[a, v, 1, 1] + cov[v, b, 1, 1] - cov[a, b, 1, 1], obs_var)
                if ups < best:
                    best = ups
                    best_i = i
                    best_t = t
        if best_i < 0:
            raise ValueError("no finite expected surprise")
        v = pending[best_i]
        a = seq[best_t]
        b = seq[best_t + 1]
        mu0 += mean[a, v] + mean[v, b] - mean[a, b]
        p0 += cov[a, v] + cov[v, b] - cov[a, b]
        for j in range(length, best_t + 1, -1):
            seq[j] = seq[j - 1]
        seq[best_t + 1] = v
        length += 1
        done[best_i] = True
    return seq


def _m1(tm, lm, unit, a, b):
    """Interpreted kernels' version (compiled ones inline the overload below)."""
    return _m1_impl(tm, lm, unit, a, b)(tm, lm, unit, a, b)


@overload(_m1, inline="always")
def _m1_impl(tm, lm, unit, a, b):
    """T part of the table entry [a, b]: ``mean[a, b, 1]`` (``tm`` the (n, n, 2) means), or on the
    factored pooled tables (``tm`` the (n, 2) points) ``lm[a, 1] + |p_a - p_b| / unit``, computed as
    :func:`pooled_tables` does. Chosen when compiling (by ``tm``'s dimensions), not at run time: a
    run-time branch made the kernel 5x slower."""
    if tm.ndim == 3:
        return lambda tm, lm, unit, a, b: tm[a, b, 1]

    def parts(tm, lm, unit, a, b):
        dx = tm[a, 0] - tm[b, 0]
        dy = tm[a, 1] - tm[b, 1]
        return lm[a, 1] + np.sqrt(dx * dx + dy * dy) / unit
    return parts


def _m0(tm, lm, a, b):
    """Interpreted kernels' version (compiled ones inline the overload below)."""
    return _m0_impl(tm, lm, a, b)(tm, lm, a, b)


@overload(_m0, inline="always")
def _m0_impl(tm, lm, a, b):
    """R part of the entry [a, b]."""
    if tm.ndim == 3:
        return lambda tm, lm, a, b: tm[a, b, 0]
    return lambda tm, lm, a, b: lm[a, 0]


def _cv(tc, a, b, i, j):
    """Interpreted kernels' version (compiled ones inline the overload below)."""
    return _cv_impl(tc, a, b, i, j)(tc, a, b, i, j)


@overload(_cv, inline="always")
def _cv_impl(tc, a, b, i, j):
    """Covariance entry (i, j) of the entry [a, b]: ``cov[a, b, i, j]``, or ``lc[a, i, j]``."""
    if tc.ndim == 4:
        return lambda tc, a, b, i, j: tc[a, b, i, j]
    return lambda tc, a, b, i, j: tc[a, i, j]


@njit(cache=True, inline="always")
def _edge_delta(tm, tc, lm, unit, a, v, b):
    """Increment change (dm0, dm1, dP) of inserting ``v`` on the edge (a, b), as in eq. 7's candidate."""
    dm0 = _m0(tm, lm, a, v) + _m0(tm, lm, v, b) - _m0(tm, lm, a, b)
    dm1 = _m1(tm, lm, unit, a, v) + _m1(tm, lm, unit, v, b) - _m1(tm, lm, unit, a, b)
    d00 = _cv(tc, a, v, 0, 0) + _cv(tc, v, b, 0, 0) - _cv(tc, a, b, 0, 0)
    d01 = _cv(tc, a, v, 0, 1) + _cv(tc, v, b, 0, 1) - _cv(tc, a, b, 0, 1)
    d10 = _cv(tc, a, v, 1, 0) + _cv(tc, v, b, 1, 0) - _cv(tc, a, b, 1, 0)
    d11 = _cv(tc, a, v, 1, 1) + _cv(tc, v, b, 1, 1) - _cv(tc, a, b, 1, 1)
    return dm0, dm1, d00, d01, d10, d11


@njit(cache=True, inline="always")
def _rest_delta(tm, tc, lm, a, v, b):
    """:func:`_edge_delta` without dm1: (dm0, dP)."""
    dm0 = _m0(tm, lm, a, v) + _m0(tm, lm, v, b) - _m0(tm, lm, a, b)
    d00 = _cv(tc, a, v, 0, 0) + _cv(tc, v, b, 0, 0) - _cv(tc, a, b, 0, 0)
    d01 = _cv(tc, a, v, 0, 1) + _cv(tc, v, b, 0, 1) - _cv(tc, a, b, 0, 1)
    d10 = _cv(tc, a, v, 1, 0) + _cv(tc, v, b, 1, 0) - _cv(tc, a, b, 1, 0)
    d11 = _cv(tc, a, v, 1, 1) + _cv(tc, v, b, 1, 1) - _cv(tc, a, b, 1, 1)
    return dm0, d00, d01, d10, d11


@njit(cache=True, inline="always")
def _bhattacharyya_terms(p0, d00, d01, d10, d11, r):
    """The parts of :func:`_bhattacharyya_delta` that do not depend on dm: the averaged covariance
    (a, b, c, e), its determinant and the log-determinant term (same operations, same rounding)."""
    a0 = p0[0, 0] + r
    b0 = p0[0, 1]
    c0 = p0[1, 0]
    e0 = p0[1, 1] + r
    a1 = a0 + d00
    b1 = b0 + d01
    c1 = c0 + d10
    e1 = e0 + d11
    a = 0.5 * (a0 + a1)
    b = 0.5 * (b0 + b1)
    c = 0.5 * (c0 + c1)
    e = 0.5 * (e0 + e1)
    det = a * e - b * c
    det0 = a0 * e0 - b0 * c0
    det1 = a1 * e1 - b1 * c1
    return a, b, c, e, det, 0.5 * (np.log(det) - 0.5 * (np.log(det0) + np.log(det1)))


@njit(cache=True, inline="always")
def _maha(a, b, c, e, det, dm0, dm1) -> float:
    return (e * dm0 * dm0 - (b + c) * dm0 * dm1 + a * dm1 * dm1) / det


@njit(cache=True, inline="always")
def _ups(tm, tc, lm, unit, p0, a, v, b, r) -> float:
    dm0, dm1, d00, d01, d10, d11 = _edge_delta(tm, tc, lm, unit, a, v, b)
    return _bhattacharyya_delta(p0, dm0, dm1, d00, d01, d10, d11, r)


@njit(cache=True, inline="always")
def _detour(tm, lm, unit, a, v, b) -> float:
    """dm1 of inserting ``v`` on the edge (a, b): the added predicted time."""
    return _m1(tm, lm, unit, a, v) + _m1(tm, lm, unit, v, b) - _m1(tm, lm, unit, a, b)


@njit(cache=True)
def _two_least_detours(tm, lm, unit, seq, length, v, out_t, out_m, i) -> None:
    """The two edges of ``seq`` where inserting ``v`` adds the least predicted time (dm1), into row i."""
    m1 = np.inf
    m2 = np.inf
    t1 = -1
    t2 = -1
    for t in range(length - 1):
        dm1 = _detour(tm, lm, unit, seq[t], v, seq[t + 1])
        if dm1 < m1:
            m2, t2 = m1, t1
            m1, t1 = dm1, t
        elif dm1 < m2:
            m2, t2 = dm1, t
    out_t[i, 0] = t1
    out_t[i, 1] = t2
    out_m[i, 0] = m1
    out_m[i, 1] = m2


@njit(cache=True)
def _global_insertion_cached(tm: np.ndarray, tc: np.ndarray, lm: np.ndarray, unit: float,
                             seq0: np.ndarray, pending: np.ndarray, obs_var: float) -> np.ndarray:
    """:func:`_global_insertion` (same pairs chosen, same tie-breaking) in about O(N^2) for tables where
    the change of the R increment and of the covariance by an insertion depends on the inserted node
    only (pooled mode): then a letter's surprise depends on the edge through dm1, the added predicted
    time, alone, as a convex quadratic (eq. 7's Mahalanobis term; the log-determinant term is the same
    for every edge). The tables: ``tm``, ``tc`` the (n, n, 2) means and (n, n, 2, 2) covariances
    (``lm``, ``unit`` unused), or the factored pooled tables of :meth:`WorldModel.node_parts`: ``tm``
    the (n, 2) points, ``tc`` the (n, 2, 2) letter covariances, ``lm`` the (n, 2) letter parts and
    ``unit`` metres per time unit (no n x n array). numba compiles one version per form.

    Each pending letter caches its two edges of least dm1. At each step its surprise is evaluated
    exactly on the first; the second gives a lower bound for every other edge (the quadratic is
    increasing beyond its minimum). A letter whose bound does not clear the best surprise found (with
    a margin for rounding), or whose quadratic is not increasing there, is scanned over every edge
    exactly as in :func:`_global_insertion`. After an insertion only the letters whose cached edges
    were the replaced one are rescanned; the two new edges are offered to the others.
    """
    m = len(seq0)
    k = len(pending)
    seq = np.empty(m + k, dtype=np.int64)
    for qq in range(m):
        seq[qq] = seq0[qq]
    length = m
    p0 = np.zeros((2, 2))
    for t in range(m - 1):
        for i in range(2):
            for j in range(2):
                p0[i, j] += _cv(tc, seq[t], seq[t + 1], i, j)
    done = np.zeros(k, dtype=np.bool_)
    ct = np.empty((k, 2), dtype=np.int64)
    cm = np.empty((k, 2))
    for i in range(k):
        _two_least_detours(tm, lm, unit, seq, length, pending[i], ct, cm, i)
    u = np.empty(k)
    lb = np.empty(k)
    r = obs_var
    for _ in range(k):
        best = np.inf
        for i in range(k):
            if done[i]:
                continue
            v = pending[i]
            t1 = ct[i, 0]
            a = seq[t1]
            b = seq[t1 + 1]
            dm0, d00, d01, d10, d11 = _rest_delta(tm, tc, lm, a, v, b)
            qa, qb, qc, qe, det, logpart = _bhattacharyya_terms(p0, d00, d01, d10, d11, r)
            u[i] = 0.125 * _maha(qa, qb, qc, qe, det, dm0, cm[i, 0]) + logpart   # dm1 = cm[i, 0]
            lb[i] = -np.inf
            if ct[i, 1] < 0:
                lb[i] = np.inf                                # a single edge: nothing else to bound
            elif qa > 0.0 and det > 0.0 and 0.5 * (qb + qc) * dm0 / qa <= cm[i, 1]:
                lb[i] = 0.125 * _maha(qa, qb, qc, qe, det, dm0, cm[i, 1]) + logpart
            if u[i] < best:
                best = u[i]
        tol = 1e-9 * (1.0 + abs(best))
        best0 = best
        best = np.inf
        best_i = -1
        best_t = -1
        for i in range(k):
            if done[i]:
                continue
            if (u[i] == u[i]) and (lb[i] == lb[i]) and lb[i] - 1e-9 * (1.0 + abs(lb[i])) > best0 + tol:
                cand = u[i]                                    # no other edge of i can win
                cand_t = ct[i, 0]
            else:
                v = pending[i]                                 # exact scan, as the plain kernel
                cand = np.inf
                cand_t = -1
                for t in range(length - 1):
                    ups = _ups(tm, tc, lm, unit, p0, seq[t], v, seq[t + 1], r)
                    if ups < cand:
                        cand = ups
                        cand_t = t
            if cand < best:
                best = cand
                best_i = i
                best_t = cand_t
        if best_i < 0:
            raise ValueError("no finite expected surprise")
        v = pending[best_i]
        a = seq[best_t]
        b = seq[best_t + 1]
        for i in range(2):
            for j in range(2):
                p0[i, j] += _cv(tc, a, v, i, j) + _cv(tc, v, b, i, j) - _cv(tc, a, b, i, j)
        for j in range(length, best_t + 1, -1):
            seq[j] = seq[j - 1]
        seq[best_t + 1] = v
        length += 1
        done[best_i] = True
        for i in range(k):                                     # the edge best_t became best_t, best_t + 1
            if done[i]:
                continue
            if ct[i, 0] == best_t or ct[i, 1] == best_t:
                _two_least_detours(tm, lm, unit, seq, length, pending[i], ct, cm, i)
                continue
            for s in range(2):
                if ct[i, s] > best_t:
                    ct[i, s] += 1
            w = pending[i]
            for t in (best_t, best_t + 1):
                dm1 = _detour(tm, lm, unit, seq[t], w, seq[t + 1])
                if dm1 < cm[i, 0]:
                    cm[i, 1] = cm[i, 0]
                    ct[i, 1] = ct[i, 0]
                    cm[i, 0] = dm1
                    ct[i, 0] = t
                elif dm1 < cm[i, 1]:
                    cm[i, 1] = dm1
                    ct[i, 1] = t
    return seq


_NO_LM = np.zeros((0, 2))


def insert_least_surprise(mean: np.ndarray, cov: np.ndarray, seq: np.ndarray, new_nodes: np.ndarray,
                          obs_var: float) -> np.ndarray:
    """Insert ``new_nodes`` into the node sequence ``seq``, each step taking the (letter, edge) pair of
    least expected surprise over all pending letters and all edges (eqs. 7-8).

    Tables whose entry [a, b] has an R part and a covariance that depend on a only (the pooled mode of
    :meth:`~uavai.learning.world_model.WorldModel.node_tables`) take the cached kernel, about O(N^2)
    instead of O(N^3), which picks the same pairs with the same tie-breaking; others the plain one.

    Raises ParameterError for tables that are not finite, nodes outside them or ``obs_var <= 0`` (the
    compiled kernel checks no bounds).
    """
    new_nodes = np.ascontiguousarray(new_nodes, dtype=np.int64)
    seq = np.ascontiguousarray(seq, dtype=np.int64)
    if len(new_nodes) == 0:
        return seq.copy()
    mean = np.ascontiguousarray(mean, dtype=float)
    cov = np.ascontiguousarray(cov, dtype=float)
    n = len(mean)
    if mean.shape != (n, n, 2) or cov.shape != (n, n, 2, 2):
        raise ParameterError(f"insertion: expected tables (n, n, 2) and (n, n, 2, 2), got {mean.shape} "
                             f"and {cov.shape}")
    if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(cov))):
        raise ParameterError("insertion: the predicted increments must be finite numbers")
    _check_words(seq, new_nodes, n, obs_var)
    obs_var = float(obs_var)
    if bool((mean[:, :, 0] == mean[:, :1, 0]).all() and (cov == cov[:, :1]).all()):     # pooled
        return _run_insertion(_global_insertion_cached, mean, cov, _NO_LM, 1.0, seq, new_nodes, obs_var)
    return _run_insertion(_global_insertion, mean, cov, seq, new_nodes, obs_var)


def _check_words(seq: np.ndarray, new_nodes: np.ndarray, n: int, obs_var: float) -> None:
    """The insertion's word and letters (nodes of tables of ``n``) and observation variance."""
    nodes = np.concatenate([seq, new_nodes])
    if len(seq) < 2 or nodes.min() < 0 or nodes.max() >= n:
        raise ParameterError(f"insertion: every node must be in 0..{n - 1} and the word needs both ends")
    if not obs_var > 0:
        raise ParameterError(f"insertion: obs_var expected > 0, got {obs_var!r}")


def _run_insertion(kernel: Any, *args: Any) -> np.ndarray:
    """``kernel(*args)``; its ValueError (every candidate's surprise NaN: covariances that are not
    covariances) as one ParameterError."""
    try:
        return kernel(*args)
    except ValueError as exc:
        raise ParameterError(f"insertion: {exc} (are the covariances positive semi-definite?)") from None


def insert_least_surprise_parts(pts: np.ndarray, lm: np.ndarray, lc: np.ndarray, unit: float,
                                seq: np.ndarray, new_nodes: np.ndarray, obs_var: float) -> np.ndarray:
    """:func:`insert_least_surprise` on the factored pooled tables of
    :meth:`~uavai.learning.world_model.WorldModel.node_parts` (node points, letter parts, metres per
    time unit): the same pairs as the plain kernel on the tables they stand for (:func:`pooled_tables`;
    tested), in O(n) memory: a plan or a replan never builds an n x n array.

    Raises ParameterError as :func:`insert_least_surprise` does.
    """
    new_nodes = np.ascontiguousarray(new_nodes, dtype=np.int64)
    seq = np.ascontiguousarray(seq, dtype=np.int64)
    if len(new_nodes) == 0:
        return seq.copy()
    pts = np.ascontiguousarray(pts, dtype=float)
    lm = np.ascontiguousarray(lm, dtype=float)
    lc = np.ascontiguousarray(lc, dtype=float)
    n = len(pts)
    if pts.shape != (n, 2) or lm.shape != (n, 2) or lc.shape != (n, 2, 2):
        raise ParameterError(f"insertion: expected parts (n, 2), (n, 2) and (n, 2, 2), got {pts.shape}, "
                             f"{lm.shape} and {lc.shape}")
    if not (np.all(np.isfinite(pts)) and np.all(np.isfinite(lm)) and np.all(np.isfinite(lc))):
        raise ParameterError("insertion: the predicted increments must be finite numbers")
    if not (np.isfinite(unit) and unit > 0):
        raise ParameterError(f"insertion: unit expected > 0, got {unit!r}")
    _check_words(seq, new_nodes, n, obs_var)
    return _run_insertion(_global_insertion_cached, pts, lc, lm, float(unit), seq, new_nodes, float(obs_var))


def pooled_tables(pts: np.ndarray, lm: np.ndarray, lc: np.ndarray, unit: float
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The (n, n, 2) and (n, n, 2, 2) tables of the factored pooled parts (entry [a, b]: [lm[a, 0],
    lm[a, 1] + |p_a - p_b| / unit], covariance lc[a]), with the rounding of the compiled kernels.
    :meth:`~uavai.learning.world_model.WorldModel.node_tables` builds the same tables (its flight
    times may differ in the last bit)."""
    d = pts[:, None, :] - pts[None, :, :]
    mean = np.empty((len(pts), len(pts), 2))
    mean[:, :, 0] = lm[:, 0][:, None]
    mean[:, :, 1] = lm[:, 1][:, None] + np.sqrt(d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1]) / unit
    return mean, np.broadcast_to(lc[:, None], (len(pts), len(pts), 2, 2)).copy()


def predicted_word_time(pts: np.ndarray, lm: np.ndarray, unit: float, seq: np.ndarray) -> float:
    """G(w) (:func:`expected_free_energy`) on the factored pooled tables: the predicted T_cum of ``seq``."""
    a, b = seq[:-1], seq[1:]
    d = pts[a] - pts[b]
    return float((lm[a, 1] + np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]) / unit).sum())


def predicted_time_cost(mean: np.ndarray) -> np.ndarray:
    """Symmetric matrix of predicted edge times for the local search: (T[a, b] + T[b, a]) / 2.

    Over a closed tour (or an open path with fixed ends) it differs from the predicted completion time
    T_cum of the word by a constant (each node's service part is counted once whatever the order), so
    shortening it reduces the predicted completion time, and the surprise against the preference.
    """
    t = mean[:, :, 1]
    cost = 0.5 * (t + t.T)
    np.fill_diagonal(cost, 0.0)
    return np.ascontiguousarray(cost)


def expected_free_energy(mean: np.ndarray, cov: np.ndarray, seq: np.ndarray) -> float:
    """G(w) of a word: its predicted completion time T_cum (scaled units; see module docstring)."""
    mu, _ = word_prediction(mean, cov, seq)
    return float(mu[1])


_WARM = False


def warm_up() -> None:
    """Load the compiled numba kernels once per process (insertion, tour and path local search, the
    probable words and their distances to the dictionary) on a tiny problem, so that the first timed
    plan or replan measures planning, not loading (~0.3 s). The insertion's kernel is loaded for the
    factored pooled tables that ``ain`` plans and replans on (:func:`insert_least_surprise_parts`),
    not for full (n, n) tables (another compiled version of the same kernel, 4-6 s of compiling on a
    fresh install, that no default planner runs). In two parts: :func:`warm_up_insertion` (no kernel
    of the local search) and the local search on the tiny tour."""
    global _WARM
    if _WARM:
        return
    seq, cost, pts = _warm_insertion()
    improve_tour(cost, seq[:-1], max_kicks=5, seed=0)
    improve_path(cost, np.arange(9), max_kicks=0, seed=0)
    optimise_points(pts, seq[:-1], max_kicks=5, seed=0)
    optimise_points(pts, np.arange(9), fixed_edge=(8, 0), seed=0)
    _WARM = True


def warm_up_insertion() -> None:
    """The part of :func:`warm_up` that runs none of the local search's kernels: the insertion, the
    probable words and their distances (compiled apart from the local search on a fresh install)."""
    _warm_insertion()


def warm_up_full_tables() -> None:
    """Load the insertion's kernel for full (n, n) pooled tables (:func:`insert_least_surprise`): what
    ``ain`` plans on around no-fly zones (the flights around them are not factored), not loaded by
    :func:`warm_up`."""
    pts = np.random.default_rng(0).random((9, 2))
    cost = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    mean = np.stack([np.zeros_like(cost), cost], axis=-1)
    cov = np.broadcast_to(1e-3 * np.eye(2), (9, 9, 2, 2)).copy()
    insert_least_surprise(mean, cov, np.array([0, 1, 0]), np.arange(2, 9), 1e-4)


def _warm_insertion() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    pts = rng.random((9, 2))
    cost = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    mean = np.stack([np.zeros_like(cost), cost], axis=-1)
    cov = np.broadcast_to(1e-3 * np.eye(2), (9, 9, 2, 2)).copy()
    lm = np.zeros((9, 2))
    lc = np.broadcast_to(1e-3 * np.eye(2), (9, 2, 2)).copy()
    seq = insert_least_surprise_parts(pts, lm, lc, 1.0, np.array([0, 1, 0]), np.arange(2, 9), 1e-4)
    insert_by_surprise(mean, cov, np.array([0, 1, 0]), [2], 1e-4)
    if COMPILED:                                         # the reference word's kernels (eqs. 5-6)
        _draw_words(np.full((3, 2), 0.5), rng.random((2, 2)))
    warm_up_word_distance()
    return seq, cost, pts


def world_of(bundle: Any) -> WorldModel:
    if bundle is None:
        raise PlannerError("this method needs a world model: train one with `uavai train --out MODEL`")
    world = getattr(bundle, "world", bundle)
    if not isinstance(world, WorldModel):
        raise PlannerError(f"expected a world model bundle, got {type(bundle).__name__}")
    return world
