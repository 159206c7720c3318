"""Evaluation metrics of a planned route (paper §4, Figs. 5-6; docs/model.md §6).

Per route: total sum-rate (Mbit/s), completion time (s), flight distance (m), from
:func:`uavai.routing.problem.route_metrics`; and the similarity of its word to the optimizer's word,

.. math:: S(w, w_{opt}) = 100 \\left(1 - \\frac{D_{lev}(w, w_{opt})}{\\max(|w|, |w_{opt}|)}\\right)

taken as the larger over both orientations of ``w`` (a reversed tour is the same tour, docs/model.md §3).
A word here is the sequence of hotspot letters in visit order; the depot letter, which starts every
word and would be a free match, is left out. Two empty words are identical (100).
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass

import numpy as np
from rapidfuzz.distance import Levenshtein

from uavai.routing import Problem, route_metrics


def _letters(word: Sequence[Hashable] | np.ndarray) -> list[Hashable]:
    if isinstance(word, str):
        raise TypeError("a word is a sequence of letters, not a string")
    arr = np.asarray(word)
    if arr.ndim != 1 and arr.size:
        raise ValueError(f"a word must be 1-D, got shape {arr.shape}")
    if not arr.size:
        return []
    out = arr.tolist()                      # Python scalars, except inside an object array
    return [x.item() if isinstance(x, np.generic) else x for x in out] if arr.dtype == object else out


def _distance(w: list[Hashable], w_opt: list[Hashable]) -> int:
    """D_lev of ``w`` to ``w_opt``, the lesser over both orientations of ``w``."""
    return min(Levenshtein.distance(w, w_opt), Levenshtein.distance(w[::-1], w_opt))


def similarities(word: Sequence[Hashable] | np.ndarray,
                 word_opt: Sequence[Hashable] | np.ndarray) -> tuple[float, float]:
    """(:func:`similarity`, :func:`similarity_sum`) of ``word``, from one distance computation."""
    w = _letters(word)
    w_opt = _letters(word_opt)
    if not w and not w_opt:
        return 100.0, 100.0
    dist = _distance(w, w_opt)
    return 100.0 * (1.0 - dist / max(len(w), len(w_opt))), 100.0 * (1.0 - dist / (len(w) + len(w_opt)))


def similarity(word: Sequence[Hashable] | np.ndarray, word_opt: Sequence[Hashable] | np.ndarray) -> float:
    """Similarity (%) of ``word`` to the optimizer's ``word_opt`` over both orientations (docs/model.md §6).

    Letters may be hotspot ids or indices (any hashable), as long as both words use the same kind.
    """
    w = _letters(word)
    w_opt = _letters(word_opt)
    longest = max(len(w), len(w_opt))
    if longest == 0:
        return 100.0
    return 100.0 * (1.0 - _distance(w, w_opt) / longest)


def similarity_sum(word: Sequence[Hashable] | np.ndarray, word_opt: Sequence[Hashable] | np.ndarray) -> float:
    """The other normalisation: 100 (1 - D_lev / (|w| + |w_opt|)), the larger over both orientations.

    D_lev <= max(|w|, |w_opt|), so this is at least 50 % for any two words of equal length: a random
    order already scores about 50-60 % (see :func:`random_order_similarity`).
    """
    w = _letters(word)
    w_opt = _letters(word_opt)
    total = len(w) + len(w_opt)
    if total == 0:
        return 100.0
    return 100.0 * (1.0 - _distance(w, w_opt) / total)


def random_order_similarity(word_opt: Sequence[Hashable] | np.ndarray, rng: np.random.Generator,
                            samples: int = 20) -> tuple[float, float]:
    """The floor of both similarities: their means over ``samples`` random orders of ``word_opt``'s
    letters (1 - D/max, 1 - D/(|w| + |w'|)), in %."""
    w = _letters(word_opt)
    pairs = [similarities([w[k] for k in rng.permutation(len(w))], w) for _ in range(samples)]
    a = [p[0] for p in pairs]
    b = [p[1] for p in pairs]
    return float(np.mean(a)), float(np.mean(b))


@dataclass(frozen=True)
class RouteScore:
    """Every docs/model.md §6 metric of one route (planning time is measured by the caller)."""

    sum_rate_mbps: float
    completion_time_s: float
    distance_m: float
    objective: float
    served: int
    skipped: int
    similarity_pct: float


def score_route(problem: Problem, route: Sequence[int] | np.ndarray,
                route_opt: Sequence[int] | np.ndarray) -> RouteScore:
    """Metrics of ``route`` (validated) and its similarity to the optimizer's ``route_opt``."""
    m = route_metrics(problem, route)
    return RouteScore(
        sum_rate_mbps=m.sum_rate_mbps,
        completion_time_s=m.completion_time_s,
        distance_m=m.distance_m,
        objective=m.objective,
        served=m.served,
        skipped=problem.n - m.served,
        similarity_pct=similarity(route, route_opt),
    )
