"""Hotspot maps and scenarios (docs/model.md §1): determinism, user disks, counts, train map inside the
test map."""

from __future__ import annotations

import numpy as np
import pytest

from uavai.errors import ParameterError, ScenarioError
from uavai.network.channel import hotspot_sum_rates
from uavai.network.scenario import DEPOT_ID, Scenario, Users, draw_users, make_maps, random_scenario
from uavai.params import ScenarioParams


def test_same_seed_same_scenario() -> None:
    a, b = random_scenario(30, seed=9), random_scenario(30, seed=9)
    assert a.ids == b.ids
    for name in ("xy", "hotspot", "demand_mbit"):
        np.testing.assert_array_equal(getattr(a.users, name), getattr(b.users, name))
    np.testing.assert_array_equal(a.sum_rate_mbps, b.sum_rate_mbps)
    c = random_scenario(30, seed=10)
    assert a.ids != c.ids or not np.array_equal(a.users.xy, c.users.xy)


def test_train_map_is_a_prefix_of_the_test_map() -> None:
    train, test = make_maps()
    assert (train.n_hotspots, test.n_hotspots) == (50, 100)
    assert test.ids[:50] == train.ids
    np.testing.assert_array_equal(test.centres[:50], train.centres)
    assert test.ids[0] == "h000" and test.ids[-1] == "h099"
    assert len(set(test.ids)) == 100


def test_maps_depend_on_map_seed_only() -> None:
    _, a = make_maps()
    _, b = make_maps(ScenarioParams(users_mean=3.0))
    _, c = make_maps(ScenarioParams(map_seed=1))
    np.testing.assert_array_equal(a.centres, b.centres)
    assert not np.array_equal(a.centres, c.centres)


def test_hotspot_disks_lie_inside_the_area() -> None:
    p = ScenarioParams()
    _, test = make_maps(p)
    r = p.user_radius_m
    assert np.all((test.centres >= r) & (test.centres <= [p.width_m - r, p.height_m - r]))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_users_inside_their_disks_and_at_least_one(seed: int) -> None:
    s = random_scenario(100, seed=seed)
    offsets = np.hypot(*(s.users.xy - s.centres[s.users.hotspot]).T)
    assert np.all(offsets <= s.params.user_radius_m)
    assert np.all(s.user_counts >= 1)
    assert np.all(np.diff(s.users.hotspot) >= 0)     # users grouped by hotspot
    area = np.array([s.params.width_m, s.params.height_m])
    assert np.all((s.users.xy >= 0) & (s.users.xy <= area))


def test_counts_at_least_one_even_with_no_users_expected() -> None:
    users = draw_users(np.zeros((50, 2)) + 500, np.random.default_rng(0), ScenarioParams(users_mean=0.0))
    np.testing.assert_array_equal(np.bincount(users.hotspot), np.ones(50))


def test_poisson_statistics() -> None:
    centres = np.full((4000, 2), 1000.0)
    users = draw_users(centres, np.random.default_rng(1))
    counts = np.bincount(users.hotspot, minlength=4000)
    assert counts.mean() == pytest.approx(25.0, abs=0.3)        # Poisson(25): sd of the mean 0.08
    requests = users.demand_mbit / 20.0
    np.testing.assert_array_equal(requests, np.round(requests))  # whole 20-Mbit requests
    assert requests.mean() == pytest.approx(20.0, abs=0.1)
    r = np.hypot(*(users.xy - 1000.0).T)
    assert np.mean(r <= 50.0) == pytest.approx(0.25, abs=0.01)  # uniform in the disk: P(r <= R/2) = 1/4


def test_fixed_counts() -> None:
    centres = np.array([[300.0, 300.0], [900.0, 900.0], [1500.0, 400.0]])
    users = draw_users(centres, np.random.default_rng(2), counts=np.array([3, 0, 5]))
    np.testing.assert_array_equal(np.bincount(users.hotspot, minlength=3), [3, 0, 5])


def test_scenario_rates_come_from_the_channel_model() -> None:
    s = random_scenario(10, seed=4)
    expect = hotspot_sum_rates(s.users.xy, s.users.hotspot, s.centres, 200.0, s.channel)
    np.testing.assert_array_equal(s.sum_rate_mbps, expect)
    np.testing.assert_allclose(s.service_s * s.sum_rate_mbps, s.demand_mbit)
    np.testing.assert_array_equal(s.depot, [1000.0, 1000.0])


def test_subset_keeps_each_hotspots_users() -> None:
    s = random_scenario(10, seed=5)
    sub = s.subset([7, 2])
    assert sub.ids == (s.ids[7], s.ids[2])
    np.testing.assert_array_equal(sub.sum_rate_mbps, s.sum_rate_mbps[[7, 2]])


def test_random_scenario_rejects_bad_arguments() -> None:
    with pytest.raises(ScenarioError, match=r"hotspots: expected 1\.\.50 for the train map, got 51"):
        random_scenario(51, seed=0, which="train")
    with pytest.raises(ScenarioError, match=r"map: expected one of test, train, uniform, clustered, got 'd"):
        random_scenario(5, seed=0, which="dev")


def test_scenario_rejects_duplicate_and_reserved_ids() -> None:
    with pytest.raises(ScenarioError, match="duplicate hotspot id"):
        Scenario(np.zeros(2), ("a", "a"), np.zeros((2, 2)), Users.empty())
    with pytest.raises(ScenarioError, match="reserved for the depot"):
        Scenario(np.zeros(2), (DEPOT_ID,), np.zeros((1, 2)), Users.empty())


@pytest.mark.parametrize(("field", "value"), [("users_mean", 1e12), ("requests_mean", 1e30),
                                              ("width_m", 1e308), ("height_m", 1e200)])
def test_params_refuse_means_that_cannot_be_drawn(field, value):
    """Absurd means and areas are a ParameterError at construction, not a MemoryError/ValueError when
    drawing, or infinite distances (1e308 m squared) that crashed a planner."""
    with pytest.raises(ParameterError, match=rf"ScenarioParams\.{field}: expected a finite number in .0, "):
        ScenarioParams(**{field: value})
