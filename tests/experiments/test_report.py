"""The report's numbers against hand-worked rows; figure helpers."""

from __future__ import annotations

import numpy as np
import pytest

from uavai.experiments.figures import nearest_sizes
from uavai.experiments.report import build_report, compare
from uavai.experiments.runner import summarise


def row(n, i, method, time_s, sim=100.0, rate=100.0, dist=1000.0, skipped=0):
    return {"n_hotspots": n, "instance": i, "seed": 1000 * n + i, "planner_seed": 7, "method": method,
            "sum_rate_mbps": rate,
            "completion_time_s": time_s, "distance_m": dist, "plan_time_ms": 1.0 + i,
            "similarity_pct": sim, "objective": 0.0, "served": n - skipped, "skipped": skipped, "route": ""}


@pytest.fixture
def rows():
    # N = 10: ain 100, 110 vs ql 120, 110 (one win, one tie); N = 100: ain 210, 190 vs ql 200, 200
    return [
        row(10, 0, "optimizer", 100.0), row(10, 0, "ain", 100.0, sim=80.0), row(10, 0, "ql", 120.0, sim=40.0),
        row(10, 1, "optimizer", 100.0), row(10, 1, "ain", 110.0, sim=60.0), row(10, 1, "ql", 110.0, sim=60.0),
        row(100, 0, "optimizer", 10000.0, rate=5000.0),
        row(100, 0, "ain", 21000.0, sim=70.0, rate=5000.0),
        row(100, 0, "ql", 20000.0, sim=10.0, rate=5000.0),
        row(100, 1, "optimizer", 19000.0, rate=4000.0),
        row(100, 1, "ain", 19000.0, sim=90.0, rate=4000.0),
        row(100, 1, "ql", 20000.0, sim=30.0, rate=3000.0, skipped=1),
    ]


def test_summaries_by_hand(rows) -> None:
    s = summarise(rows, "completion_time_s")[("ain", 10)]
    assert (s.count, s.mean, s.median) == (2, 105.0, 105.0)
    assert s.std == pytest.approx(7.0710678)              # sample std of (100, 110)


def test_paired_comparison_by_hand(rows) -> None:
    c = compare(rows, "ain", "ql", "completion_time_s", higher_is_better=False)
    assert c.ns == (10, 100)
    assert c.better_n == (10,)                            # N = 100: ain 20000 = ql 20000, not better
    assert c.rel == pytest.approx(((105 - 115) / 115, 0.0))
    assert c.share == pytest.approx(2 / 4)                # instances (10, 0) and (100, 1)
    assert c.ties == pytest.approx(1 / 4)                 # instance (10, 1)
    s = compare(rows, "ain", "ql", "similarity_pct", higher_is_better=True)
    assert s.diff == pytest.approx((20.0, 60.0)) and s.better_n == (10, 100)
    assert compare(rows, "ain", "nope", "completion_time_s", False) is None


def test_the_same_tour_summed_in_another_order_is_a_tie() -> None:
    # a tour and its reverse: equal completion times up to rounding (a few ulp at 2e4 s), which is
    # neither a win at that N nor a strictly better instance
    t = 20000.0
    u = float(np.nextafter(np.nextafter(t, np.inf), np.inf))      # two ulp more: 7e-12 s
    assert t != u and abs(t - u) > 1e-12
    rows = [row(100, 0, "ain", u), row(100, 0, "ql", t), row(100, 1, "ain", u), row(100, 1, "ql", t)]
    for hib in (False, True):
        c = compare(rows, "ain", "ql", "completion_time_s", higher_is_better=hib)
        assert c.better_n == () and c.share == 0.0 and c.ties == 1.0


def test_report_text_is_computed_from_rows(rows) -> None:
    text = build_report(rows, methods=["optimizer", "ain", "ql"], parameters={"seed": 1}, test_map_size=100)
    assert "at 1 of 2 N (10; not at 100)" in text                       # completion time
    assert "+20.0 to +60.0 points" in text                             # similarity
    assert "| 10 | 105 ± 7 (105) |" not in text                       # optimizer column comes first
    assert "| 10 | 100 ± 0 (100) | 105 ± 7 (105) | 115 ± 7 (115) |" in text
    # anchor at N = 100: optimizer sum-rate mean 4500 inside; ql completion 20000 inside; ain sim 80 inside
    assert "sum-rate 4500 Mbit/s (inside" in text
    assert "similarity 80.0 % (inside" in text
    # ql skipped a hotspot on one of the two N = 100 instances
    assert "visits every hotspot on at least 50 % of the instances at every N" in text
    assert "every hotspot of the test map is active" in text
    assert ("AIn + local search's word is the optimizer's on 0 of 2 instances; on the other 2 its tour is "
            "as long (median; at most 0.00 % longer) while its mean similarity is only 80.0 %") in text
    assert '"seed": 1' in text


def test_nearest_sizes() -> None:
    assert nearest_sizes([10, 20, 50, 100], (20, 50)) == [20, 50]
    assert nearest_sizes([4, 7], (20, 50)) == [7]
    assert nearest_sizes([10, 30, 60], (20, 50)) == [10, 60]
    assert nearest_sizes([], (20,)) == []


def test_a_range_of_one_value_is_said_once(rows) -> None:
    from uavai.experiments.report import build_report

    text = build_report(rows, methods=["optimizer", "ain", "ql"], parameters={"seed": 1}, test_map_size=100)
    assert " % to 100.0 %" not in text and "at least 100 %" not in text
    assert "AIn + local search collects" in text and "visits every hotspot on every instance" in text


def test_report_words_for_shorter_tours_and_rare_ties() -> None:
    from uavai.experiments.report import _longer

    assert _longer(0.0012) == "0.12 % longer" and _longer(-0.0003) == "0.03 % shorter"
    assert _longer(1e-7) == "as long"
