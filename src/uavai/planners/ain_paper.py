"""``ain-paper``: the literal active-inference planner of paper §3.2 (SPEC §4 steps 1-5).

1. :func:`split_letters`: normal letters (in the dictionary) and novel letters;
2. :func:`probable_words`: n probable words over the normal letters, sampled from Pi restricted to the
   letters not yet used (eq. 5);
3. :func:`reference_word`: the candidate of least Levenshtein distance to the dictionary (eq. 6);
4. :func:`insert_by_surprise`: the novel letters inserted one at a time (in the scenario's order), each
   at the edge whose candidate word has the least expected surprise (Bhattacharyya distance between the
   Kalman predictions of the candidate and of the current reference, eqs. 7-8);
5. online (``replan``): step 4 on the remaining route, from where the UAV is.

Every choice the paper leaves open is listed in docs/planner.md.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from rapidfuzz import process
from rapidfuzz.distance import Levenshtein

from uavai.dictionary import letters_to_string
from uavai.errors import ParameterError
from uavai.params import check_int
from uavai.planners.base import PlannerError, check_seed, replan_inputs
from uavai.scenario import Scenario
from uavai.surprise import bhattacharyya_2d, least_surprise
from uavai.world_model import MODES, WorldModel

#: Default number n of probable words generated (paper eq. 5 leaves n open).
N_WORDS = 50


def split_letters(world: WorldModel, ids: Sequence[str], centres: np.ndarray | None = None) -> np.ndarray:
    """Step 1: boolean mask over ``ids``, True for normal letters (seen in training), False for novel.

    With ``centres``, a known id at another place than in training is novel (see
    :meth:`~uavai.world_model.WorldModel.letter_indices`).
    """
    return world.known(ids, centres)


def probable_words(world: WorldModel, known_ids: Sequence[str], n: int,
                   rng: np.random.Generator) -> list[tuple[str, ...]]:
    """Step 2 (eq. 5): ``n`` words over all ``known_ids``, each sampled from Pi.

    A word starts at the depot; the next letter is drawn from the current letter's row of Pi restricted
    to the known letters not yet in the word and renormalised. When that row has no mass left, the
    next letter is drawn uniformly among the remaining ones. The n words are drawn together
    (vectorised), each from ``rng``.
    """
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise ParameterError(f"probable words: expected n >= 1, got {n!r}")
    known_ids = list(known_ids)
    k = len(known_ids)
    if k == 0:
        return [() for _ in range(n)]
    letters = np.array([world.letter_index[h] for h in known_ids], dtype=np.int64)
    sub = world.pi[np.ix_(np.concatenate([[0], letters]), letters)]   # row 0: the depot
    cur = np.zeros(n, dtype=np.int64)
    free = np.ones((n, k), dtype=bool)
    out = np.empty((n, k), dtype=np.int64)
    rows = np.arange(n)
    for t in range(k):
        p = sub[cur] * free
        mass = p.sum(axis=1)
        p = np.where(mass[:, None] > 0, p, free.astype(float))
        cdf = np.cumsum(p, axis=1)
        r = rng.random(n) * cdf[:, -1]
        choice = np.argmax(cdf > r[:, None], axis=1)
        out[:, t] = choice
        free[rows, choice] = False
        cur = choice + 1
    return [tuple(known_ids[j] for j in row) for row in out]


def levenshtein_to_dictionary(world: WorldModel, candidates: Sequence[Sequence[str]]) -> np.ndarray:
    """min over the dictionary of D_lev(candidate, word), for each candidate (either orientation).

    Words are compared as strings of one character per letter with rapidfuzz's batched ``cdist``
    (measured faster than comparing tuples of ids). A candidate may hold ids the model never saw.
    """
    if not candidates:
        return np.zeros(0, dtype=np.int64)
    index = world.letter_index
    base = world.n_letters
    extra: dict[str, int] = {}

    def code(h: str) -> int:
        if h in index:
            return index[h]
        return extra.setdefault(h, base + len(extra))

    fwd = [letters_to_string([code(h) for h in c]) for c in candidates]
    both = fwd + [s[::-1] for s in fwd]
    dist = process.cdist(both, world.dictionary_strings, scorer=Levenshtein.distance, dtype=np.int32)
    best = dist.min(axis=1) if dist.shape[1] else np.array([len(s) for s in both])
    n = len(fwd)
    return np.minimum(best[:n], best[n:]).astype(np.int64)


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
    mu0, p0 = ref if ref is not None else word_prediction(mean, cov, seq)
    a, b = seq[:-1], seq[1:]
    mu = mu0 - mean[a, b] + mean[a, new] + mean[new, b]
    p = p0 - cov[a, b] + cov[a, new] + cov[new, b]
    r = obs_var * np.eye(2)
    return bhattacharyya_2d(mu0, p0 + r, mu, p + r)


def insert_by_surprise(mean: np.ndarray, cov: np.ndarray, seq: Sequence[int], new_nodes: Sequence[int],
                       obs_var: float) -> np.ndarray:
    """Step 4 (eqs. 7-8): insert ``new_nodes`` one at a time, in the order given, each on the edge of
    least expected surprise; the winning word is the reference for the next letter."""
    seq = np.asarray(seq, dtype=np.int64)
    for k in new_nodes:
        ups = insertion_surprise(mean, cov, seq, int(k), obs_var)
        t = least_surprise(ups)
        seq = np.insert(seq, t + 1, int(k))
    return seq


class AInPaperPlanner:
    """The literal §3.2 planner (``ain-paper``). See the module docstring for the steps.

    Each ``plan`` call draws from a fresh generator seeded with ``seed``, so a plan depends only on the
    seed and the scenario (the same in serial and parallel runs).
    """

    name = "ain-paper"

    def __init__(self, world: WorldModel, *, seed: int = 0, n_words: int = N_WORDS,
                 mode: str = "generalized") -> None:
        check_int("ain-paper: n_words", n_words, 1)
        if mode not in MODES:
            raise ParameterError(f"ain-paper: mode expected one of {', '.join(MODES)}, got {mode!r}")
        self.world = world
        self.seed = check_seed(self.name, seed)
        self.n_words = n_words
        self.mode = mode

    def reference(self, scenario: Scenario, rng: np.random.Generator) -> tuple[str, ...]:
        """Steps 1-3: the reference word over the scenario's normal letters."""
        known = split_letters(self.world, scenario.ids, scenario.centres)
        known_ids = [h for h, k in zip(scenario.ids, known, strict=True) if k]
        if len(known_ids) <= 1:
            return tuple(known_ids)
        return reference_word(self.world, probable_words(self.world, known_ids, self.n_words, rng))

    def plan(self, scenario: Scenario) -> np.ndarray:
        rng = np.random.default_rng(self.seed)
        ref = self.reference(scenario, rng)
        pos = {h: i for i, h in enumerate(scenario.ids)}
        mean, cov = self.world.node_tables(scenario.ids, scenario.centres, scenario.depot, mode=self.mode)
        seq = np.array([0, *(pos[h] + 1 for h in ref), 0], dtype=np.int64)
        in_ref = set(ref)
        novel = [i + 1 for i, h in enumerate(scenario.ids) if h not in in_ref]
        seq = insert_by_surprise(mean, cov, seq, novel, self.world.obs_var)
        return seq[1:-1] - 1

    def replan(self, scenario: Scenario, start_xy: np.ndarray, route: np.ndarray,
               added: np.ndarray) -> np.ndarray:
        """Step 5: insert ``added`` into the remaining route start -> route -> depot by least surprise."""
        start_xy, route, added_ = replan_inputs(self.name, scenario.n, start_xy, route, added)
        added = added_.tolist()
        if not added:
            return route.copy()
        mean, cov = self.world.node_tables(scenario.ids, scenario.centres, scenario.depot, mode=self.mode,
                                           start_xy=start_xy)
        start = scenario.n + 1
        seq = np.concatenate([[start], route + 1, [0]]).astype(np.int64)
        seq = insert_by_surprise(mean, cov, seq, [a + 1 for a in added], self.world.obs_var)
        return seq[1:-1] - 1


def _world_of(bundle: Any) -> WorldModel:
    if bundle is None:
        raise PlannerError("this method needs a world model: train one with `uavai train --out MODEL`")
    world = getattr(bundle, "world", bundle)
    if not isinstance(world, WorldModel):
        raise PlannerError(f"expected a world model bundle, got {type(bundle).__name__}")
    return world


def factory(bundle: Any, *, seed: int = 0, **options: Any) -> AInPaperPlanner:
    """``make_planner("ain-paper", bundle, seed=...)``: options ``n_words``, ``mode``."""
    return AInPaperPlanner(_world_of(bundle), seed=seed, **options)
