"""Routes, lengths, metrics and budget of the TSPWP (eq. 2), closed tours and open paths from a start."""

from __future__ import annotations

import numpy as np
import pytest

from uavai.errors import ParameterError, RouteError
from uavai.params import TSPWPParams, UAVParams
from uavai.routing import Problem, objective, route_length_m, route_metrics, validate_route, within_budget
from uavai.routing.problem import not_in


def square(start=None, budget=None) -> Problem:
    # depot (0, 0); A (300, 0); B (300, 400); C (0, 400): the 300 x 400 rectangle, diagonal 500
    return Problem([0.0, 0.0], [[300.0, 0.0], [300.0, 400.0], [0.0, 400.0]],
                   prize_mbps=[10.0, 20.0, 30.0], service_s=[1.0, 2.0, 3.0], speed_mps=10.0,
                   weights=TSPWPParams(budget_s=budget), start=start)


def test_closed_tour_by_hand() -> None:
    p = square()
    assert p.start is None and p.start_dist_m is None
    assert p.length_m([0, 1, 2]) == pytest.approx(1400.0)
    assert route_length_m(p.dist_m, np.array([1])) == pytest.approx(1000.0)
    assert p.length_m([]) == 0.0
    m = route_metrics(p, [0, 1, 2])
    assert m.completion_time_s == pytest.approx(140.0 + 6.0)
    assert m.objective == pytest.approx(0.9 * 1.4 - 0.1 * 60.0)


def test_open_path_from_start_by_hand() -> None:
    # start at B: B -> C -> depot = 300 + 400; B -> A -> C -> depot = 400 + 500 + 400
    p = square(start=[300.0, 400.0])
    assert p.start_dist_m.tolist() == pytest.approx([500.0, 400.0, 0.0, 300.0])
    assert p.length_m([2]) == pytest.approx(700.0)
    assert p.length_m([0, 2]) == pytest.approx(1300.0)
    assert p.length_m([]) == pytest.approx(500.0)                  # straight home
    assert route_length_m(p.dist_m, np.array([0, 2]), p.start_dist_m) == pytest.approx(1300.0)
    assert objective(p, np.array([2])) == pytest.approx(0.9 * 0.7 - 0.1 * 30.0)
    m = route_metrics(p, [1, 2])                                    # B (hover there) -> C -> depot
    assert m.distance_m == pytest.approx(700.0)
    assert m.completion_time_s == pytest.approx(70.0 + 5.0)


def test_start_at_depot_equals_closed_tour() -> None:
    rng = np.random.default_rng(0)
    c = rng.uniform(0, 2000, (7, 2))
    closed = Problem([1000.0, 1000.0], c, np.ones(7), np.ones(7))
    opened = Problem([1000.0, 1000.0], c, np.ones(7), np.ones(7), start=[1000.0, 1000.0])
    r = rng.permutation(7)
    assert opened.length_m(r) == pytest.approx(closed.length_m(r))


def test_budget_with_start() -> None:
    p = square(start=[300.0, 400.0], budget=75.0)
    assert within_budget(p, np.array([1, 2]))                       # 70 s flight + 5 s service
    assert not within_budget(p, np.array([0, 1, 2]))


@pytest.mark.parametrize("bad", [[1.0], [np.nan, 0.0], [1.0, 2.0, 3.0]])
def test_bad_start_is_a_route_error(bad) -> None:
    with pytest.raises(RouteError, match="start must be a finite"):
        square(start=bad)


def test_validator_messages() -> None:
    assert validate_route([], 3).dtype == np.int64
    with pytest.raises(RouteError, match="visited twice"):
        validate_route([0, 0], 3)
    with pytest.raises(RouteError, match="outside"):
        validate_route([3], 3)
    with pytest.raises(RouteError, match="required hotspot index 2"):
        validate_route([0, 1], 3, required=[2])


def test_unbounded_range_message_does_not_admit_infinity():
    """An open upper end reads 'inf)': the check wants a finite number, so inf itself is refused."""
    with pytest.raises(ParameterError, match=r"budget_s: expected a finite number in \(0, inf\), got inf$"):
        TSPWPParams(budget_s=float("inf"))
    with pytest.raises(ParameterError, match=r"UAVParams\.speed_mps: expected a finite number in \[0\.001, "):
        UAVParams(speed_mps=0.0)


def test_not_in_equals_setdiff1d():
    """not_in is np.setdiff1d (sorted, distinct, int64) on random inputs, indices outside 0..n-1 in
    ``want`` included; and the route checks built on it name the same index."""
    rng = np.random.default_rng(0)
    for _ in range(2000):
        n = int(rng.integers(0, 12))
        have = rng.choice(n, int(rng.integers(0, n + 1)), replace=False) if n else np.zeros(0, np.int64)
        want = None if rng.random() < 0.3 else rng.integers(-3, n + 3, int(rng.integers(0, 8)))
        got = not_in(n, have, want)
        assert got.dtype == np.int64
        assert np.array_equal(got, np.setdiff1d(np.arange(n) if want is None else want, have))
    with pytest.raises(RouteError, match="index 3 visited twice"):
        validate_route([5, 3, 1, 3, 5], 6)
    with pytest.raises(RouteError, match="required hotspot index 2 not visited"):
        validate_route([0, 1], 4, required=[3, 2, 1])
