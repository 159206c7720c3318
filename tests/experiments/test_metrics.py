"""Similarity to the optimizer's word (docs/model.md §6) and the per-route metrics."""

from __future__ import annotations

import numpy as np
import pytest

from uavai.experiments.metrics import score_route, similarity
from uavai.routing import Problem


def levenshtein_dp(a: list, b: list) -> int:
    """Textbook Wagner-Fischer edit distance, independent of rapidfuzz."""
    prev = list(range(len(b) + 1))
    for i, x in enumerate(a, 1):
        cur = [i]
        for j, y in enumerate(b, 1):
            cur.append(min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (x != y)))
        prev = cur
    return prev[-1]


def test_hand_worked_cases() -> None:
    assert similarity([1, 2, 3, 4], [1, 2, 3, 4]) == 100.0
    assert similarity([4, 3, 2, 1], [1, 2, 3, 4]) == 100.0          # reversed tour, same tour
    assert similarity([1, 3, 2], [1, 2, 3]) == pytest.approx(100 / 3)  # 2 edits either way, 3 letters
    assert similarity([1, 2], [1, 2, 3, 4]) == 50.0                   # 2 insertions over 4 letters
    assert similarity([], [1, 2]) == 0.0
    assert similarity([], []) == 100.0
    assert similarity(["h001", "h007"], ["h007", "h001"]) == 100.0
    assert similarity(np.array([5, 6, 7]), np.array([8, 9, 10])) == 0.0


def test_against_independent_levenshtein() -> None:
    rng = np.random.default_rng(3)
    for _ in range(200):
        a = rng.permutation(12)[: rng.integers(0, 12)].tolist()
        b = rng.permutation(12)[: rng.integers(1, 12)].tolist()
        d = min(levenshtein_dp(a, b), levenshtein_dp(a[::-1], b))
        assert similarity(a, b) == pytest.approx(100 * (1 - d / max(len(a), len(b))))
        assert 0.0 <= similarity(a, b) <= 100.0


def test_string_is_not_a_word() -> None:
    with pytest.raises(TypeError, match="sequence of letters"):
        similarity("abc", ["a", "b", "c"])


def test_score_route_by_hand() -> None:
    # depot (0, 0); hotspots at (30, 40) and (30, 0): tour 0 -> A -> B -> 0 = 50 + 40 + 30 = 120 m
    problem = Problem([0.0, 0.0], [[30.0, 40.0], [30.0, 0.0], [500.0, 500.0]],
                      prize_mbps=[2.0, 3.0, 7.0], service_s=[5.0, 6.0, 9.0], speed_mps=10.0)
    s = score_route(problem, [0, 1], route_opt=[1, 0, 2])
    assert s.distance_m == pytest.approx(120.0)
    assert s.completion_time_s == pytest.approx(12.0 + 11.0)
    assert s.sum_rate_mbps == pytest.approx(5.0)
    assert s.objective == pytest.approx(0.9 * 0.12 - 0.1 * 5.0)
    assert (s.served, s.skipped) == (2, 1)
    assert s.similarity_pct == pytest.approx(100 * (1 - 1 / 3))   # [1, 0] vs [1, 0, 2]: one insertion
