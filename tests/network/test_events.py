"""Event schedules: validation with clear messages, file round trip, generation from a seed."""

from __future__ import annotations

import numpy as np
import pytest

from uavai.errors import ScenarioError
from uavai.network.events import (
    APPEAR,
    DISAPPEAR,
    USERS,
    Event,
    EventSchedule,
    default_window_s,
    events_rng,
    generate_events,
)
from uavai.network.scenario import make_maps, random_scenario

USER = {"x": 10.0, "y": 20.0, "demand_mbit": 400.0}


@pytest.fixture
def scenario():
    return random_scenario(10, seed=3)


@pytest.fixture
def test_map():
    return make_maps()[1]


def test_round_trip_through_the_file_list(scenario, test_map):
    sched = generate_events(scenario, test_map, events_rng(3), n_appear=3, n_disappear=2, n_users=2)
    again = EventSchedule.from_list(sched.to_list(), scenario.ids)
    assert again.to_list() == sched.to_list()
    for a, b in zip(sched, again, strict=True):
        assert (a.time_s, a.kind, a.hotspot) == (b.time_s, b.kind, b.hotspot)
        if a.user_xy is not None:
            np.testing.assert_array_equal(a.user_xy, b.user_xy)
            np.testing.assert_array_equal(a.user_demand_mbit, b.user_demand_mbit)


def test_schedule_is_in_time_order_ties_kept():
    a = Event(5.0, DISAPPEAR, "h001")
    b = Event(1.0, DISAPPEAR, "h002")
    c = Event(5.0, DISAPPEAR, "h003")
    assert [e.hotspot for e in EventSchedule((a, b, c))] == ["h002", "h001", "h003"]


@pytest.mark.parametrize(("events", "match"), [
    ({"time_s": 1}, r"events: expected a list of events, got dict"),
    ([3], r"events\[0\]: expected an object, got int"),
    ([{"time_s": 1, "kind": "vanish", "id": "h001"}], r"events\[0\]\.kind: expected one of appear, "),
    ([{"time_s": 1, "kind": "disappear"}], r"events\[0\]: missing key\(s\) id for a 'disappear' event"),
    ([{"time_s": 1, "kind": "disappear", "id": "h001", "x": 3}],
     r"events\[0\]: unknown key\(s\) x for a 'disappear' event"),
    ([{"time_s": "soon", "kind": "disappear", "id": "h001"}],
     r"events\[0\]\.time_s: expected a finite number, got 'soon'"),
    ([{"time_s": float("nan"), "kind": "disappear", "id": "h001"}],
     r"events\[0\]\.time_s: expected a finite"),
    ([{"time_s": -2, "kind": "disappear", "id": "h001"}], r"events\[0\]: .*time_s must be >= 0, got -2"),
    ([{"time_s": 10**400, "kind": "disappear", "id": "h001"}],          # an integer no float can hold
     r"events\[0\]\.time_s: expected a finite number, got 10{30}"),
    ([{"time_s": 1, "kind": "appear", "id": "h099", "x": -10**400, "y": 2, "users": [USER]}],
     r"events\[0\]\.x: expected a finite number, got -10{30}"),
    ([{"time_s": 1, "kind": "disappear", "id": ""}], r"events\[0\]\.id: expected a non-empty string"),
    ([{"time_s": 1, "kind": "disappear", "id": "depot"}], r"the depot cannot appear"),
    ([{"time_s": 1, "kind": "users", "id": "h001", "users": []}],
     r"events\[0\]\.users: expected a non-empty list of users"),
    ([{"time_s": 1, "kind": "users", "id": "h001", "users": [{"x": 1, "y": 2}]}],
     r"events\[0\]\.users\[0\]: expected an object with keys x, y, demand_mbit"),
    ([{"time_s": 1, "kind": "users", "id": "h001", "users": [{**USER, "demand_mbit": -1}]}],
     r"events\[0\]: .*demand_mbit must be >= 0, got -1"),
    ([{"time_s": 1, "kind": "appear", "id": "h099", "x": "a", "y": 2, "users": [USER]}],
     r"events\[0\]\.x: expected a finite number, got 'a'"),
])
def test_malformed_event_lists_are_one_clear_line(events, match):
    with pytest.raises(ScenarioError, match=match):
        EventSchedule.from_list(events)


def test_impossible_sequences_are_rejected(scenario):
    active = scenario.ids[0]
    inactive = "h999"
    cases = [
        ([{"time_s": 1, "kind": "appear", "id": active, "x": 5, "y": 5, "users": [USER]}],
         rf"at 1 s: hotspot {active} appears but is already active"),
        ([{"time_s": 1, "kind": "disappear", "id": inactive}],
         rf"hotspot {inactive} disappears but is not active"),
        ([{"time_s": 1, "kind": "users", "id": inactive, "users": [USER]}],
         rf"hotspot {inactive} changes users but is not active"),
        # gone at 5 s, so it cannot change users at 9 s (given out of time order on purpose)
        ([{"time_s": 9, "kind": "users", "id": active, "users": [USER]},
          {"time_s": 5, "kind": "disappear", "id": active}],
         rf"events\[0\] at 9 s: hotspot {active} changes users but is not active"),
    ]
    for events, match in cases:
        with pytest.raises(ScenarioError, match=match):
            EventSchedule.from_list(events, scenario.ids)
    # appear, then disappear, then appear again is possible
    ok = [{"time_s": 1, "kind": "appear", "id": inactive, "x": 5, "y": 5, "users": [USER]},
          {"time_s": 2, "kind": "disappear", "id": inactive},
          {"time_s": 3, "kind": "appear", "id": inactive, "x": 6, "y": 6, "users": [USER]}]
    assert len(EventSchedule.from_list(ok, scenario.ids)) == 3


def test_event_objects_check_their_fields():
    with pytest.raises(ScenarioError, match="an appearing hotspot needs its centre"):
        Event(1.0, APPEAR, "h001", None, np.zeros((1, 2)), np.ones(1))
    with pytest.raises(ScenarioError, match="only an appearing hotspot has a centre"):
        Event(1.0, USERS, "h001", np.zeros(2), np.zeros((1, 2)), np.ones(1))
    with pytest.raises(ScenarioError, match="users need one"):
        Event(1.0, USERS, "h001", None, np.zeros((2, 2)), np.ones(3))
    with pytest.raises(ScenarioError, match="a disappearing hotspot has no users"):
        Event(1.0, DISAPPEAR, "h001", None, np.zeros((1, 2)), np.ones(1))


def test_generation_draws_from_the_documented_pools(scenario, test_map):
    sched = generate_events(scenario, test_map, events_rng(3), n_appear=4, n_disappear=3, n_users=2)
    kinds = [e.kind for e in sched]
    assert kinds.count(APPEAR) == 4 and kinds.count(DISAPPEAR) == 3 and kinds.count(USERS) == 2
    appear = [e for e in sched if e.kind == APPEAR]
    assert not {e.hotspot for e in appear} & set(scenario.ids)
    for e in appear:  # a hotspot of the test map, at its place there, users within the disk
        i = test_map.ids.index(e.hotspot)
        np.testing.assert_array_equal(e.centre, test_map.centres[i])
        assert np.all(np.hypot(*(e.user_xy - e.centre).T) <= scenario.params.user_radius_m + 1e-9)
    changed = [e.hotspot for e in sched if e.kind != APPEAR]
    assert set(changed) <= set(scenario.ids) and len(set(changed)) == len(changed)
    lo, hi = default_window_s(scenario)
    assert hi == pytest.approx(scenario.service_s.sum())
    assert all(lo <= e.time_s <= hi for e in sched)
    times = [e.time_s for e in sched]
    assert times == sorted(times)


def test_generation_same_seed_same_schedule(scenario, test_map):
    def draw(seed):
        return generate_events(scenario, test_map, events_rng(seed), n_appear=3, n_disappear=2,
                               n_users=1, window_s=(10.0, 500.0)).to_list()

    assert draw(5) == draw(5)
    assert draw(5) != draw(6)
    assert all(10.0 <= e["time_s"] <= 500.0 for e in draw(5))


def test_generation_refuses_impossible_counts(scenario, test_map):
    with pytest.raises(ScenarioError, match=r"disappear: 11 events asked for but only 10"):
        generate_events(scenario, test_map, events_rng(0), n_disappear=11)
    with pytest.raises(ScenarioError, match=r"appear: 91 events asked for but only 90 inactive"):
        generate_events(scenario, test_map, events_rng(0), n_appear=91)
    with pytest.raises(ScenarioError, match=r"appear: expected an integer >= 0, got -1"):
        generate_events(scenario, test_map, events_rng(0), n_appear=-1)
    with pytest.raises(ScenarioError, match=r"event window: expected 0 <= start <= end"):
        generate_events(scenario, test_map, events_rng(0), n_appear=1, window_s=(5.0, 1.0))


def test_fresh_hotspots_are_on_no_map(test_map):
    everything = random_scenario(100, seed=2)          # every test-map hotspot is active
    with pytest.raises(ScenarioError, match=r"appear: 1 events asked for but only 0 inactive"):
        generate_events(everything, test_map, events_rng(2), n_appear=1)
    sched = generate_events(everything, test_map, events_rng(2), n_fresh=4, n_disappear=2)
    fresh = [e for e in sched if e.kind == APPEAR]
    assert sorted(e.hotspot for e in fresh) == ["new000", "new001", "new002", "new003"]
    r, p = everything.params.user_radius_m, everything.params
    for e in fresh:
        assert r <= e.centre[0] <= p.width_m - r and r <= e.centre[1] <= p.height_m - r
        assert len(e.user_xy) >= 1
    assert EventSchedule.from_list(sched.to_list(), everything.ids).to_list() == sched.to_list()


def test_absurd_numbers_of_fresh_hotspots_are_refused(test_map):
    """--appear 10**12 is one error line, not an out-of-memory traceback while drawing the users."""
    from uavai.network.events import MAX_FRESH, generate_events_for

    scenario = random_scenario(5, seed=0)
    with pytest.raises(ScenarioError, match=r"appear: 1000000000000 hotspots asked for, but the test map has"
                                            r" 95 inactive ones and at most 1000 fresh ones"):
        generate_events_for(scenario, 0, n_appear=10**12)
    with pytest.raises(ScenarioError, match=r"fresh: 1001 events asked for but only 1000"):
        generate_events(scenario, test_map, events_rng(0), n_fresh=MAX_FRESH + 1)
    sched = generate_events_for(scenario, 0, n_appear=95 + 3)       # the map's 95, then 3 fresh: fine
    assert sum(e.hotspot.startswith("new") for e in sched) == 3
