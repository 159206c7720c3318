"""A battery (docs/energy.md): the optimizer plans under it with the time-budget search in joules, and the
mission simulator never lets the state of charge cross the reserve (a property over 10,000 missions)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uavai.errors import SolverError
from uavai.mission.simulator import BATTERY, simulate_mission
from uavai.network.energy import energy_per_metre_j, hover_power_w, usable_j
from uavai.network.events import APPEAR, DISAPPEAR, USERS, Event, EventSchedule
from uavai.network.scenario import Scenario, Users, random_scenario
from uavai.params import TSPWPParams, UAVParams
from uavai.routing import Problem, route_energy_j, route_metrics, solve


class InOrder:
    """Plan every hotspot in index order; replan: the remaining order, then the added hotspots."""

    name = "in-order"

    def plan(self, scenario: Scenario) -> np.ndarray:
        return np.arange(scenario.n, dtype=np.int64)

    def replan(self, scenario, start_xy, route, added) -> np.ndarray:
        return np.concatenate([np.asarray(route, dtype=np.int64), np.asarray(added, dtype=np.int64)])


def _scenario(n: int, seed: int, uav: UAVParams) -> Scenario:
    s = random_scenario(n, seed)
    return Scenario(s.depot, s.ids, s.centres, s.users, s.params, uav, s.channel, s.seed)


def _users(rng: np.random.Generator, centre: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    xy = centre + rng.uniform(-70, 70, (k, 2))
    return xy, rng.poisson(20, k) * 20.0


@settings(max_examples=10_000, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(1, 6), seed=st.integers(0, 10_000), wh=st.floats(0.2, 40.0),
       reserve=st.floats(0.0, 0.6), speed=st.floats(2.0, 30.0), n_events=st.integers(0, 4),
       event_seed=st.integers(0, 2**31))
def test_state_of_charge_never_crosses_the_reserve(n, seed, wh, reserve, speed, n_events, event_seed) -> None:
    uav = UAVParams(speed_mps=speed, battery_wh=wh, reserve_frac=reserve)
    rng = np.random.default_rng(seed)
    centres = rng.uniform(100, 1900, (n, 2))
    counts = rng.integers(0, 4, n)
    hot = np.repeat(np.arange(n), counts)
    xy = centres[hot] + rng.uniform(-70, 70, (len(hot), 2))
    scn = Scenario(np.array([1000.0, 1000.0]), tuple(f"h{i}" for i in range(n)), centres,
                   Users(xy, hot, rng.poisson(20, len(hot)) * 20.0), uav=uav)
    erng = np.random.default_rng(event_seed)
    events, fresh = [], 0
    for _ in range(n_events):                # appearances, disappearances, new users (longer services)
        t = float(erng.uniform(0, 3000))
        kind = erng.choice([APPEAR, DISAPPEAR, USERS])
        if kind == APPEAR:
            c = erng.uniform(100, 1900, 2)
            events.append(Event(t, APPEAR, f"new{fresh}", c, *_users(erng, c, int(erng.integers(1, 4)))))
            fresh += 1
        elif kind == DISAPPEAR:
            events.append(Event(t, DISAPPEAR, f"h{int(erng.integers(n))}"))
        else:
            i = int(erng.integers(n))
            events.append(Event(t, USERS, f"h{i}", None, *_users(erng, centres[i], int(erng.integers(1, 6)))))
    try:
        schedule = EventSchedule(tuple(events))
        schedule.check(scn.ids, scn)
    except Exception:                        # e.g. a hotspot disappearing twice: not a mission
        schedule = EventSchedule()
    res = simulate_mission(scn, InOrder(), schedule)
    reserve_j = wh * 3600.0 * reserve
    assert res.battery_j == wh * 3600.0
    assert res.state_of_charge_j >= reserve_j - 1e-9 * res.battery_j
    assert res.state_of_charge_j >= 0.0
    flown = energy_per_metre_j(uav) * res.distance_m
    assert res.energy_j == pytest.approx(flown + res.hover_energy_j, rel=1e-12)
    hover_s = sum(v.depart_s - v.arrive_s for v in res.visits)
    assert res.hover_energy_j >= hover_power_w(uav) * hover_s * (1 - 1e-12)


def test_a_small_battery_misses_hotspots_for_it() -> None:
    big, small = UAVParams(battery_wh=1000.0), UAVParams(battery_wh=20.0, reserve_frac=0.1)
    free = simulate_mission(_scenario(12, 3, UAVParams()), InOrder())
    assert simulate_mission(_scenario(12, 3, big), InOrder()).served == free.served   # never binds
    res = simulate_mission(_scenario(12, 3, small), InOrder())
    reasons = dict(res.missed)
    assert 0 < len(res.served) < 12 and BATTERY in reasons.values()
    assert res.state_of_charge_j >= 0.1 * 20.0 * 3600.0 - 1e-6
    d = res.to_dict()
    assert d["energy_j"] == res.energy_j and d["state_of_charge_j"] == res.state_of_charge_j
    assert free.to_dict()["battery_j"] is None and free.to_dict()["state_of_charge_j"] is None


def _best_by_enumeration(problem: Problem, budget_j: float) -> float:
    """The least eq. 2 over every subset and order whose energy (flight + hover, J) fits the battery."""
    best = math.inf
    for k in range(problem.n + 1):
        for subset in itertools.combinations(range(problem.n), k):
            for order in itertools.permutations(subset):
                r = np.array(order, dtype=np.int64)
                if route_energy_j(problem, r) <= budget_j + 1e-9:
                    best = min(best, route_metrics(problem, r).objective)
    return best


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_exact_under_a_battery_is_optimal(seed: int) -> None:
    """The energy view makes the time-budget search a battery search: the exact solver's route is the
    best of every route whose energy fits, enumerated directly in joules."""
    uav = UAVParams(battery_wh=12.0)
    problem = Problem.from_scenario(_scenario(6, seed, uav))
    sol = solve(problem, "exact")
    budget = usable_j(uav)
    assert sol.metrics.energy_j <= budget + 1e-6
    assert len(sol.route) < 6                                  # the battery binds
    assert sol.metrics.objective == pytest.approx(_best_by_enumeration(problem, budget), abs=1e-9)


@pytest.mark.parametrize("solver", ["default", "ils", "two-opt"])
def test_solvers_respect_the_battery(solver: str) -> None:
    uav = UAVParams(battery_wh=60.0, reserve_frac=0.2)
    problem = Problem.from_scenario(_scenario(40, 5, uav))
    sol = solve(problem, solver, seed=1)
    assert 0 < len(sol.route) < 40
    assert sol.metrics.energy_j <= usable_j(uav) * (1 + 1e-12)


def test_no_battery_leaves_routes_as_they_were() -> None:
    s = _scenario(30, 4, UAVParams())
    with_model = Problem.from_scenario(s)
    bare = Problem(s.depot, s.centres, s.sum_rate_mbps, s.service_s, s.uav.speed_mps, TSPWPParams())
    a, b = solve(with_model, "default", seed=2), solve(bare, "default", seed=2)
    np.testing.assert_array_equal(a.route, b.route)
    assert a.metrics.energy_j == pytest.approx(
        energy_per_metre_j(s.uav) * a.metrics.distance_m
        + hover_power_w(s.uav) * float(s.service_s[a.route].sum()))
    assert b.metrics.energy_j is None


def test_time_budget_and_battery_together_is_one_error() -> None:
    s = _scenario(5, 1, UAVParams(battery_wh=10.0))
    with pytest.raises(SolverError, match="a completion-time budget and a battery together"):
        solve(Problem.from_scenario(s, TSPWPParams(budget_s=1000.0)), "default")


def test_fleet_plans_and_flies_under_a_battery_per_uav() -> None:
    from uavai.mission.fleet import simulate_fleet
    from uavai.network.fleet import Fleet
    from uavai.planners.fleet_optimizer import FleetOptimizerPlanner
    from uavai.routing import FleetProblem, fleet_metrics, solve_fleet

    uav = UAVParams(battery_wh=50.0, reserve_frac=0.1)
    s = _scenario(24, 6, uav)
    fleet = Fleet.shared(s.depot, 3)
    fp = FleetProblem.from_scenario(s, fleet)
    sol = solve_fleet(fp, "default", seed=0)
    per = fleet_metrics(fp, list(sol.routes)).uavs
    assert sum(m.served for m in per) < 24
    assert all(m.energy_j <= usable_j(uav) * (1 + 1e-12) for m in per)
    res = simulate_fleet(s, fleet, FleetOptimizerPlanner())
    assert all(u.state_of_charge_j >= 0.1 * 50 * 3600 - 1e-6 for u in res.uavs)
    assert res.to_dict()["energy_j"] == pytest.approx(sum(u.energy_j for u in res.uavs))


class _Belief:
    """A stand-in for the in-flight belief with hidden demand that believes every service takes a tenth
    of its time until the UAV arrives (what makes a service at arrival too long for the battery)."""

    hidden_demand, filtering, replan_policy = True, False, "never"

    class filter:          # read as inflight.filter.threshold by the result
        threshold = 0.0

    def __init__(self) -> None:
        self.deadline_s, self.now_s, self.event_end_s, self.skipped = None, 0.0, 0.0, []

    def know(self, ids, centres) -> None:
        pass

    def service_s(self, hid: str, true_s: float) -> float:
        return 0.1 * true_s

    def observe(self, hid, t, flight_s, rate, service):
        class Event:
            abnormal = False

            def to_dict(self):
                return {"hotspot": hid}
        return Event()

    def wants_replan(self, event) -> bool:
        return False

    def skip_service(self, t, rate, service) -> None:
        self.skipped.append(t)

    def take_off(self, t) -> None:
        pass


def test_a_service_longer_than_believed_is_refused_at_arrival() -> None:
    s0 = _scenario(6, 2, UAVParams())
    need = simulate_mission(s0, InOrder()).energy_j
    uav = UAVParams(battery_wh=0.35 * need / 3600.0, reserve_frac=0.05)
    belief = _Belief()
    res = simulate_mission(_scenario(6, 2, uav), InOrder(), inflight=belief)
    assert belief.skipped, "no service was refused at an arrival"
    assert BATTERY in dict(res.missed).values()
    assert res.state_of_charge_j >= 0.05 * res.battery_j - 1e-6
