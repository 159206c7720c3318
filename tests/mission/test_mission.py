"""The mission simulator: static figures reproduced, events handled, deadline, determinism."""

from __future__ import annotations

import numpy as np
import pytest
from mission_planners import CheapestInsertion

from uavai.errors import ParameterError, RouteError, ScenarioError
from uavai.mission.simulator import (
    DEADLINE,
    SKIPPED,
    TOO_LATE,
    VANISHED,
    VANISHED_DURING,
    MissionParams,
    simulate_mission,
)
from uavai.network.channel import hotspot_sum_rates
from uavai.network.events import APPEAR, DISAPPEAR, USERS, Event, EventSchedule, events_rng, generate_events
from uavai.network.scenario import Scenario, Users, make_maps, random_scenario
from uavai.planners import make_planner
from uavai.routing import Problem, route_metrics


class Recording(CheapestInsertion):
    """Cheapest insertion that remembers every replan call (start, remaining ids, added ids)."""

    def __init__(self) -> None:
        self.calls: list[tuple[np.ndarray, list[str], list[str]]] = []

    def replan(self, scenario, start_xy, route, added):
        self.calls.append((np.array(start_xy), [scenario.ids[i] for i in route],
                           [scenario.ids[i] for i in added]))
        return super().replan(scenario, start_xy, route, added)


@pytest.fixture
def scenario():
    return random_scenario(12, seed=11)


def static(scenario, route):
    return route_metrics(Problem.from_scenario(scenario), route)


def leg_time(scenario, a, b):
    return float(np.hypot(*(np.asarray(a) - np.asarray(b)))) / scenario.uav.speed_mps


@pytest.mark.parametrize("method", ["insertion", "optimizer"])
def test_no_events_reproduces_the_static_plan_exactly(scenario, method):
    planner = CheapestInsertion() if method == "insertion" else make_planner("optimizer", seed=0)
    route = planner.plan(scenario)
    res = simulate_mission(scenario, planner)
    ref = static(scenario, route)
    assert res.distance_m == ref.distance_m
    assert res.completion_time_s == ref.completion_time_s
    assert res.sum_rate_mbps == ref.sum_rate_mbps
    assert res.served == tuple(scenario.ids[i] for i in route)
    assert [e.kind for e in res.events] == ["arrive"] * len(route) + ["return"]
    assert len(res.replan_ms) == 0


def test_visits_follow_the_route_in_time(scenario):
    res = simulate_mission(scenario, CheapestInsertion())
    t, pos = 0.0, scenario.depot
    for v in res.visits:
        i = scenario.ids.index(v.hotspot)
        t += leg_time(scenario, pos, scenario.centres[i])
        assert v.arrive_s == pytest.approx(t, rel=1e-12)
        t += scenario.service_s[i]
        assert v.depart_s == pytest.approx(t, rel=1e-12)
        assert v.sum_rate_mbps == scenario.sum_rate_mbps[i]
        pos = scenario.centres[i]


def test_trajectory_slots_obey_the_paper_constraints(scenario):
    res = simulate_mission(scenario, CheapestInsertion(), params=MissionParams(slot_s=7.0))
    q = res.trajectory()
    np.testing.assert_array_equal(q[0, 1:], scenario.depot)
    np.testing.assert_allclose(q[-1, 1:], scenario.depot, atol=1e-9)      # q(1) = q(M)
    assert q[-1, 0] == res.completion_time_s
    np.testing.assert_allclose(np.diff(q[:-1, 0]), 7.0)
    steps = np.hypot(*np.diff(q[:, 1:], axis=0).T)
    assert steps.max() <= scenario.uav.speed_mps * 7.0 * (1 + 1e-9)     # ||q(t) - q(t-1)|| <= v t
    # in the middle of every hover the UAV is over the hotspot
    for v in res.visits:
        mid = res.trajectory(slot_s=0.5)
        k = np.searchsorted(mid[:, 0], 0.5 * (v.arrive_s + v.depart_s))
        if v.depart_s - v.arrive_s > 1.0:
            np.testing.assert_allclose(mid[k, 1:], scenario.centres[scenario.ids.index(v.hotspot)])
    with pytest.raises(ParameterError, match=r"MissionParams\.slot_s"):
        MissionParams(slot_s=0)


def test_trajectory_refuses_a_slot_too_short_for_memory(scenario):
    """A tiny slot is a one-line ParameterError, not an out-of-memory traceback from numpy."""
    res = simulate_mission(scenario, CheapestInsertion())
    end = res.completion_time_s
    with pytest.raises(ParameterError, match=r"trajectory: slot_s 1e-07 s gives .* at most 1,000,000"):
        res.trajectory(slot_s=1e-7)
    q = res.trajectory(slot_s=end / 1000)             # well under the cap: still sampled
    assert len(q) in (1001, 1002) and q[-1, 0] == end


def test_appear_mid_flight_replans_from_the_current_position(scenario):
    planner = Recording()
    route = planner.plan(scenario)
    first = scenario.centres[route[0]]
    s = 0.4 * leg_time(scenario, scenario.depot, first)      # on the first leg
    sched = EventSchedule((Event(s, APPEAR, "hzz", np.array([100.0, 1900.0]),
                                 np.array([[110.0, 1890.0], [95.0, 1910.0]]), np.array([400.0, 200.0])),))
    res = simulate_mission(scenario, planner, sched)
    start, remaining, added = planner.calls[0]
    expected = scenario.depot + 0.4 * (first - scenario.depot)
    np.testing.assert_allclose(start, expected, rtol=1e-12)
    assert remaining == [scenario.ids[i] for i in route] and added == ["hzz"]
    assert "hzz" in res.served
    visit = next(v for v in res.visits if v.hotspot == "hzz")
    assert visit.arrive_s > s
    rate = hotspot_sum_rates(np.array([[110.0, 1890.0], [95.0, 1910.0]]), np.zeros(2, int),
                             np.array([[100.0, 1900.0]]), scenario.uav.altitude_m, scenario.channel)[0]
    assert visit.sum_rate_mbps == pytest.approx(rate, rel=1e-12)
    assert visit.depart_s - visit.arrive_s == pytest.approx(600.0 / rate, rel=1e-9)
    ev = [e for e in res.events if e.kind == APPEAR]
    assert ev[0].replan_ms is not None and ev[0].replan_ms >= 0


def test_appear_mid_hover_replans_from_the_hotspot_and_finishes_it(scenario):
    planner = Recording()
    base = simulate_mission(scenario, planner)
    v0 = base.visits[0]
    s = 0.5 * (v0.arrive_s + v0.depart_s)
    sched = EventSchedule((Event(s, APPEAR, "hzz", np.array([1500.0, 500.0]),
                                 np.array([[1500.0, 510.0]]), np.array([400.0])),))
    res = simulate_mission(scenario, planner, sched)
    start, remaining, _ = planner.calls[0]
    np.testing.assert_array_equal(start, scenario.centres[scenario.ids.index(v0.hotspot)])
    assert v0.hotspot not in remaining
    assert res.visits[0] == v0                               # the service under way is not cut


def test_disappear_pending_target_and_in_service(scenario):
    planner = CheapestInsertion()
    base = simulate_mission(scenario, planner)
    v = base.visits
    # a pending hotspot, long before its turn
    res = simulate_mission(scenario, planner, EventSchedule((Event(1.0, DISAPPEAR, v[5].hotspot),)))
    assert (v[5].hotspot, VANISHED) in res.missed and v[5].hotspot not in res.served
    assert res.distance_m < base.distance_m
    # the target, half-way there: the UAV turns at once
    s = v[2].depart_s + 0.5 * (v[3].arrive_s - v[2].depart_s)
    res = simulate_mission(scenario, planner, EventSchedule((Event(s, DISAPPEAR, v[3].hotspot),)))
    assert (v[3].hotspot, VANISHED) in res.missed
    assert res.served == tuple(x.hotspot for x in v if x.hotspot != v[3].hotspot)
    # in service: stopped at once, the hover time so far still counts, no rate collected
    s = v[1].arrive_s + 10.0
    res = simulate_mission(scenario, planner, EventSchedule((Event(s, DISAPPEAR, v[1].hotspot),)))
    assert (v[1].hotspot, VANISHED_DURING) in res.missed
    assert res.sum_rate_mbps == pytest.approx(base.sum_rate_mbps - v[1].sum_rate_mbps)
    c1, c2 = (scenario.centres[scenario.ids.index(v[k].hotspot)] for k in (1, 2))
    assert res.visits[1].hotspot == v[2].hotspot       # cheapest insertion keeps the order
    assert res.visits[1].arrive_s == pytest.approx(s + leg_time(scenario, c1, c2), rel=1e-12)
    # an already served one: nothing changes, no replan
    res = simulate_mission(scenario, planner, EventSchedule((Event(v[0].depart_s + 1, DISAPPEAR,
                                                                   v[0].hotspot),)))
    assert res.served == base.served and res.completion_time_s == base.completion_time_s
    assert res.events[[e.kind for e in res.events].index(DISAPPEAR)].replan_ms is None


def test_users_change_updates_rate_and_service_time(scenario):
    planner = CheapestInsertion()
    base = simulate_mission(scenario, planner)
    target = base.visits[4]
    i = scenario.ids.index(target.hotspot)
    xy = scenario.centres[i] + np.array([[0.0, 0.0], [50.0, 0.0], [0.0, -80.0]])
    demand = np.array([100.0, 300.0, 500.0])
    res = simulate_mission(scenario, planner, EventSchedule((Event(5.0, USERS, target.hotspot, None,
                                                                   xy, demand),)))
    rate = hotspot_sum_rates(xy, np.zeros(3, int), scenario.centres[i:i + 1], scenario.uav.altitude_m,
                             scenario.channel)[0]
    visit = next(v for v in res.visits if v.hotspot == target.hotspot)
    assert visit.sum_rate_mbps == pytest.approx(rate, rel=1e-12)
    assert visit.depart_s - visit.arrive_s == pytest.approx(900.0 / rate, rel=1e-9)
    assert res.sum_rate_mbps == pytest.approx(base.sum_rate_mbps - target.sum_rate_mbps + rate)
    # during its own service: the service under way keeps its users
    s = target.arrive_s + 1.0
    res = simulate_mission(scenario, planner, EventSchedule((Event(s, USERS, target.hotspot, None,
                                                                   xy, demand),)))
    assert res.visits == base.visits


def test_deadline_is_met_and_leftovers_listed(scenario):
    planner = CheapestInsertion()
    base = simulate_mission(scenario, planner)
    exact = simulate_mission(scenario, planner, params=MissionParams(deadline_s=base.completion_time_s))
    assert exact.served == base.served and exact.deadline_met
    short = 0.5 * base.completion_time_s
    res = simulate_mission(scenario, planner, params=MissionParams(deadline_s=short))
    assert res.deadline_met and res.completion_time_s <= short
    late = [h for h, r in res.missed if r == DEADLINE]
    assert late and set(late) | set(res.served) == set(base.served)
    # every hotspot served before the first one given up, in plan order: a prefix of the plan
    assert res.served == base.served[:len(res.served)]
    assert simulate_mission(scenario, planner).deadline_met is None


def test_every_hotspot_is_served_or_missed_with_a_reason():
    scn = random_scenario(30, seed=4)
    sched = generate_events(scn, make_maps()[1], events_rng(4), n_appear=6, n_disappear=5, n_users=4)
    sched = EventSchedule((*sched.events, Event(1e7, APPEAR, "hlate", np.array([5.0, 5.0]),
                                                np.array([[5.0, 5.0]]), np.array([1.0]))))
    res = simulate_mission(scn, CheapestInsertion(), sched)
    everyone = set(scn.ids) | {e.hotspot for e in sched if e.kind == APPEAR}
    missed = dict(res.missed)
    assert set(res.served) | set(missed) == everyone and not set(res.served) & set(missed)
    assert set(missed.values()) <= {SKIPPED, VANISHED, VANISHED_DURING, TOO_LATE, DEADLINE}
    assert missed["hlate"] == TOO_LATE
    gone = {e.hotspot for e in sched if e.kind == DISAPPEAR}
    for h, reason in missed.items():
        assert (h in gone) == (reason in (VANISHED, VANISHED_DURING))
    appeared = sum(e.kind == APPEAR for e in sched if e.time_s < res.completion_time_s)
    vanished = sum(r in (VANISHED, VANISHED_DURING) for r in missed.values())
    users = sum(e.kind == USERS and e.time_s < next((v.arrive_s for v in res.visits
                                                     if v.hotspot == e.hotspot), 0.0) for e in sched)
    assert len(res.replan_ms) == appeared + vanished + users


def test_same_seed_same_dynamic_mission():
    def run(seed):
        scn = random_scenario(25, seed=seed)
        sched = generate_events(scn, make_maps()[1], events_rng(seed), n_appear=5, n_disappear=4,
                                n_users=3)
        d = simulate_mission(scn, CheapestInsertion(), sched).to_dict()
        for key in ("plan_ms", "replan_ms_p50", "replan_ms_max"):
            d.pop(key)
        for e in d["events"]:
            e["replan_ms"] = e["replan_ms"] is not None
        return d

    assert run(8) == run(8)
    assert run(8) != run(9)


def test_a_planner_that_breaks_the_rules_is_reported(scenario):
    class Revisits(CheapestInsertion):
        name = "revisits"

        def replan(self, scenario, start_xy, route, added):
            done = np.setdiff1d(np.arange(scenario.n), np.concatenate([route, added]))
            return np.concatenate([done[:1], route, added]).astype(np.int64)   # a served hotspot

    base = simulate_mission(scenario, CheapestInsertion())
    sched = EventSchedule((Event(base.visits[1].arrive_s + 1.0, APPEAR, "hzz", np.array([9.0, 9.0]),
                                 np.array([[9.0, 9.0]]), np.array([1.0])),))
    with pytest.raises(RouteError, match=r"planner revisits: replan returned hotspot h\d+, which is not"):
        simulate_mission(scenario, Revisits(), sched)

    class Repeats(CheapestInsertion):
        name = "repeats"

        def replan(self, scenario, start_xy, route, added):
            return np.concatenate([route, route]).astype(np.int64)

    with pytest.raises(RouteError, match=r"planner repeats: replan returned an invalid route: .*twice"):
        simulate_mission(scenario, Repeats(), sched)


def test_schedule_must_fit_the_scenario(scenario):
    with pytest.raises(ScenarioError, match="disappears but is not active"):
        simulate_mission(scenario, CheapestInsertion(), EventSchedule((Event(1.0, DISAPPEAR, "h999"),)))


def test_a_mission_whose_hotspots_all_appear_later_waits_for_them():
    empty = Scenario(np.array([1000.0, 1000.0]), (), np.zeros((0, 2)), Users.empty())
    user = (np.array([[1500.0, 1000.0]]), np.array([400.0]))
    sched = EventSchedule((Event(50.0, APPEAR, "a", np.array([1500.0, 1000.0]), *user),
                           Event(60.0, APPEAR, "b", np.array([1500.0, 1600.0]),
                                 np.array([[1500.0, 1600.0]]), np.array([400.0]))))
    res = simulate_mission(empty, CheapestInsertion(), sched)
    assert res.takeoff_s == 50.0 and res.served == ("a", "b") and res.missed == ()
    assert res.visits[0].arrive_s == pytest.approx(50.0 + 500.0 / 10.0)
    hover = sum(v.depart_s - v.arrive_s for v in res.visits)
    assert res.completion_time_s == pytest.approx(50.0 + res.distance_m / 10.0 + hover)
    assert res.distance_m == pytest.approx(500.0 + 600.0 + np.hypot(500.0, 600.0))
    q = res.trajectory(slot_s=10.0)
    np.testing.assert_array_equal(q[q[:, 0] <= 50.0, 1:], [[1000.0, 1000.0]] * 6)   # on the ground
    # nothing ever to do: it never takes off
    res = simulate_mission(empty, CheapestInsertion(), EventSchedule())
    assert res.completion_time_s == 0.0 and res.distance_m == 0.0 and res.served == ()


@pytest.fixture(scope="module")
def small_bundle():
    """A world model and Q-table learned from 200 demonstrations (seconds)."""
    from uavai.learning.demonstrations import make_demonstrations
    from uavai.learning.model_io import ModelBundle
    from uavai.learning.qlearning import train_qtable
    from uavai.learning.world_model import learn_world_model

    demos = make_demonstrations(200, 2, workers=1, progress=False)
    world = learn_world_model(demos)
    qtable = train_qtable(demos.words, np.random.default_rng(0), letters=world.letters)
    return ModelBundle(world, {"qtable": qtable.to_arrays()})


@pytest.mark.parametrize("method", ["ain", "ain-paper", "ql"])
def test_learned_planners_fly_dynamic_missions(small_bundle, method):
    scn = random_scenario(30, seed=12)
    planner = make_planner(method, small_bundle, seed=3)
    static_res = simulate_mission(scn, planner)
    ref = static(scn, make_planner(method, small_bundle, seed=3).plan(scn))
    assert (static_res.distance_m, static_res.completion_time_s, static_res.sum_rate_mbps) == \
        (ref.distance_m, ref.completion_time_s, ref.sum_rate_mbps)
    sched = generate_events(scn, make_maps()[1], events_rng(12), n_appear=4, n_fresh=2, n_disappear=4,
                            n_users=2)

    def fly():
        return simulate_mission(scn, make_planner(method, small_bundle, seed=3), sched)

    res = fly()
    everyone = set(scn.ids) | {e.hotspot for e in sched if e.kind == APPEAR}
    assert set(res.served) | {h for h, _ in res.missed} == everyone
    assert not set(res.served) & {h for h, _ in res.missed}
    assert len(res.replan_ms) >= sum(e.kind == APPEAR for e in sched)
    again = fly()
    assert (again.served, again.missed, again.distance_m) == (res.served, res.missed, res.distance_m)


def test_a_hotspot_that_appears_again_is_accounted_once_per_life():
    """Each life (active at take-off, or one appear event) ends in served or missed: a first life that
    vanished is not hidden by a second one that is served, and served + missed = lives."""
    s = random_scenario(4, seed=3)
    first = simulate_mission(s, CheapestInsertion()).visits[0]
    h = first.hotspot
    i = s.ids.index(h)
    mine = s.users.hotspot == i
    back = Event(2.0, APPEAR, h, s.centres[i], s.users.xy[mine], s.users.demand_mbit[mine])
    # vanishes while the UAV flies to it, appears again at once: missed once, then served
    res = simulate_mission(s, CheapestInsertion(), EventSchedule((Event(1.0, DISAPPEAR, h), back)))
    assert res.served.count(h) == 1
    assert res.missed == ((h, VANISHED),)
    assert len(res.served) + len(res.missed) == s.n + 1
    # served, vanishes, appears again after the UAV went home: served once, then missed as too late
    end = simulate_mission(s, CheapestInsertion()).completion_time_s
    late = Event(end + 2.0, APPEAR, h, s.centres[i], s.users.xy[mine], s.users.demand_mbit[mine])
    res = simulate_mission(s, CheapestInsertion(), EventSchedule((Event(end + 1.0, DISAPPEAR, h), late)))
    assert res.served.count(h) == 1 and res.missed == ((h, TOO_LATE),)


def test_slot_too_short_error_carries_its_numbers_and_pickles() -> None:
    import pickle

    from uavai.mission.simulator import MAX_SLOTS, SlotTooShortError

    exc = SlotTooShortError(1e-7, 4000.0)
    assert isinstance(exc, ParameterError) and str(exc) == f"trajectory: slot_s {exc.problem}"
    assert exc.problem.startswith("1e-07 s gives 4e+10 slots over the 4000 s mission; at most 1,000,000")
    again = pickle.loads(pickle.dumps(exc))
    assert (type(again), str(again), again.slot_s) == (SlotTooShortError, str(exc), 1e-7)
    assert float(exc.problem.rsplit(">= ", 1)[1].split()[0]) >= 4000.0 / (MAX_SLOTS - 2) * 0.999
