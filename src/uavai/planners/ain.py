"""``ain`` (the default planner): active inference in the same framework as ``ain-paper``, improved.

Same world model, same steps, each one sharpened (the measured effect of each is in docs/planner.md):

1. the letters are split into normal and novel ones (:func:`~uavai.planners.ain_paper.split_letters`);
2. n probable words are drawn from Pi (:func:`~uavai.planners.ain_paper.probable_words`), and the
   reference word is the one of least *expected free energy* G(w): the predicted completion time of
   the word (the risk against the preference for short missions; the sum-rate is the same for every
   ordering of the same letters, and so is the ambiguity, the predicted variance) - not Levenshtein;
3. the increments are *pooled* per letter (the flight part of a generalized letter is c_ij / v
   exactly; only the service part is estimated, from every occurrence of the letter);
4. the novel letters are inserted by least expected surprise over all (letter, edge) pairs at each
   step (not in the scenario's order), eq. 7-8 evaluated for every pair (numba);
5. the word is refined by surprise-reducing local edits: 2-opt and Or-opt moves (and double-bridge
   kicks) scored by the same predictions, i.e. the predicted completion time of the word, with
   :func:`uavai.optimizer.local_search.improve_tour` on the matrix of predicted edge times;
6. online: the letters that appear are inserted by least surprise into the remaining route from the
   UAV's position, then the open path is refined by local search only (no kicks).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from uavai.errors import ParameterError
from uavai.optimizer.local_search import improve_path, improve_tour
from uavai.params import check_int
from uavai.planners.ain_paper import (
    _world_of,
    insert_by_surprise,
    probable_words,
    reference_word,
    split_letters,
    word_prediction,
)
from uavai.planners.base import check_seed, replan_inputs
from uavai.scenario import Scenario
from uavai.world_model import MODES, WorldModel

REFERENCES = ("efe", "levenshtein", "none")
INSERTIONS = ("global", "ordered")


@njit(cache=True)
def _bhattacharyya_delta(p0: np.ndarray, dm0: float, dm1: float, d00: float, d01: float,
                         d10: float, d11: float, r: float) -> float:
    """Eq. 7 between N(mu0, P0 + rI) and N(mu0 + dm, P0 + dP + rI) (2-D, explicit inverses)."""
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
    maha = (e * dm0 * dm0 - (b + c) * dm0 * dm1 + a * dm1 * dm1) / det
    det0 = a0 * e0 - b0 * c0
    det1 = a1 * e1 - b1 * c1
    return 0.125 * maha + 0.5 * (np.log(det) - 0.5 * (np.log(det0) + np.log(det1)))


@njit(cache=True)
def _global_insertion(mean: np.ndarray, cov: np.ndarray, seq0: np.ndarray, pending: np.ndarray,
                      obs_var: float) -> np.ndarray:
    """Insert every node of ``pending``: at each step the (node, edge) pair of least expected surprise
    (eq. 8 over all pairs) relative to the current word's prediction, which then becomes the reference."""
    m = len(seq0)
    k = len(pending)
    seq = np.empty(m + k, dtype=np.int64)
    seq[:m] = seq0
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


def insert_least_surprise(mean: np.ndarray, cov: np.ndarray, seq: np.ndarray, new_nodes: np.ndarray,
                          obs_var: float) -> np.ndarray:
    """Insert ``new_nodes`` into the node sequence ``seq``, each step taking the (letter, edge) pair of
    least expected surprise over all pending letters and all edges (eqs. 7-8).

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
    nodes = np.concatenate([seq, new_nodes])
    if len(seq) < 2 or nodes.min() < 0 or nodes.max() >= n:
        raise ParameterError(f"insertion: every node must be in 0..{n - 1} and the word needs both ends")
    if not obs_var > 0:
        raise ParameterError(f"insertion: obs_var expected > 0, got {obs_var!r}")
    try:
        return _global_insertion(mean, cov, seq, new_nodes, float(obs_var))
    except ValueError as exc:   # every candidate's surprise is NaN: covariances that are not covariances
        raise ParameterError(f"insertion: {exc} (are the covariances positive semi-definite?)") from None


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
    """Load the compiled numba kernels once per process (insertion, tour and path local search) on a
    tiny problem, so that the first timed plan or replan measures planning, not loading (~0.3 s)."""
    global _WARM
    if _WARM:
        return
    rng = np.random.default_rng(0)
    pts = rng.random((9, 2))
    cost = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    mean = np.stack([np.zeros_like(cost), cost], axis=-1)
    cov = np.broadcast_to(1e-3 * np.eye(2), (9, 9, 2, 2)).copy()
    seq = insert_least_surprise(mean, cov, np.array([0, 1, 0]), np.arange(2, 9), 1e-4)
    improve_tour(cost, seq[:-1], max_kicks=5, seed=0)
    improve_path(cost, np.arange(9), max_kicks=0, seed=0)
    _WARM = True


class AInPlanner:
    """The improved active-inference planner (``ain``). Options (each step can be switched off for the
    ablation in docs/planner.md): ``reference`` ("efe", "levenshtein", "none"), ``n_words``, ``mode``
    ("pooled", "generalized"), ``insertion`` ("global", "ordered"), ``refine`` (bool), ``max_kicks``.
    """

    name = "ain"

    def __init__(self, world: WorldModel, *, seed: int = 0, n_words: int = 16, reference: str = "efe",
                 mode: str = "pooled", insertion: str = "global", refine: bool = True,
                 max_kicks: int | None = None, replan_refine: bool = True) -> None:
        if reference not in REFERENCES:
            raise ParameterError(f"ain: reference expected one of {', '.join(REFERENCES)}, got {reference!r}")
        if insertion not in INSERTIONS:
            raise ParameterError(f"ain: insertion expected one of {', '.join(INSERTIONS)}, got {insertion!r}")
        if mode not in MODES:
            raise ParameterError(f"ain: mode expected one of {', '.join(MODES)}, got {mode!r}")
        check_int("ain: n_words", n_words, 1)
        if max_kicks is not None:
            check_int("ain: max_kicks", max_kicks)
        for flag, value in (("refine", refine), ("replan_refine", replan_refine)):
            if not isinstance(value, bool | np.bool_):
                raise ParameterError(f"ain: {flag} expected true or false, got {value!r}")
        self.world = world
        self.seed = check_seed(self.name, seed)
        self.n_words = n_words
        self.reference = reference
        self.mode = mode
        self.insertion = insertion
        self.refine = refine
        self.max_kicks = max_kicks
        self.replan_refine = replan_refine
        warm_up()

    def kicks(self, n_nodes: int) -> int:
        """Kicks of the refinement: ``max_kicks`` if given, else 5 per node (about 6 ms at N = 100)."""
        return self.max_kicks if self.max_kicks is not None else 5 * n_nodes

    def _reference_seq(self, scenario: Scenario, mean: np.ndarray, cov: np.ndarray,
                       rng: np.random.Generator) -> np.ndarray:
        known = split_letters(self.world, scenario.ids, scenario.centres)
        known_ids = [h for h, k in zip(scenario.ids, known, strict=True) if k]
        pos = {h: i + 1 for i, h in enumerate(scenario.ids)}
        if self.reference == "none" or not known_ids:
            return np.array([0, 0], dtype=np.int64)
        words = probable_words(self.world, known_ids, self.n_words, rng)
        if self.reference == "levenshtein":
            ref = reference_word(self.world, words)
            return np.array([0, *(pos[h] for h in ref), 0], dtype=np.int64)
        seqs = [np.array([0, *(pos[h] for h in w), 0], dtype=np.int64) for w in words]
        g = [expected_free_energy(mean, cov, s) for s in seqs]
        return seqs[int(np.argmin(g))]

    def plan(self, scenario: Scenario) -> np.ndarray:
        rng = np.random.default_rng(self.seed)
        mean, cov = self.world.node_tables(scenario.ids, scenario.centres, scenario.depot, mode=self.mode)
        seq = self._reference_seq(scenario, mean, cov, rng)
        present = set(seq.tolist())
        novel = np.array([v for v in range(1, scenario.n + 1) if v not in present], dtype=np.int64)
        if self.insertion == "global":
            seq = insert_least_surprise(mean, cov, seq, novel, self.world.obs_var)
        else:
            seq = insert_by_surprise(mean, cov, seq, novel, self.world.obs_var)
        if self.refine and scenario.n >= 3:
            tour = improve_tour(predicted_time_cost(mean), seq[:-1], max_kicks=self.kicks(len(seq) - 1),
                                seed=self.seed)
            tour = np.roll(tour, -int(np.flatnonzero(tour == 0)[0]))
            return tour[1:] - 1
        return seq[1:-1] - 1

    def replan(self, scenario: Scenario, start_xy: np.ndarray, route: np.ndarray,
               added: np.ndarray) -> np.ndarray:
        """Insert ``added`` by least surprise into start -> route -> depot, then refine the open path."""
        start_xy, route, added = replan_inputs(self.name, scenario.n, start_xy, route, added)
        if len(added) == 0:
            return route.copy()
        mean, cov = self.world.node_tables(scenario.ids, scenario.centres, scenario.depot, mode=self.mode,
                                           start_xy=start_xy)
        start = scenario.n + 1
        seq = np.concatenate([[start], route + 1, [0]]).astype(np.int64)
        seq = insert_least_surprise(mean, cov, seq, added + 1, self.world.obs_var)
        if self.replan_refine and len(seq) > 3:
            nodes = seq
            sub = predicted_time_cost(mean)[np.ix_(nodes, nodes)]
            path = improve_path(sub, np.arange(len(nodes)), max_kicks=0, seed=self.seed)
            seq = nodes[path]
        return seq[1:-1] - 1


def factory(bundle: Any, *, seed: int = 0, **options: Any) -> AInPlanner:
    """``make_planner("ain", bundle, seed=...)``; options as :class:`AInPlanner`."""
    return AInPlanner(_world_of(bundle), seed=seed, **options)
