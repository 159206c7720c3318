"""Fleet missions in flight: one shared belief, per-UAV filters, re-allocation on surprise (docs/fleet.md)."""

from __future__ import annotations

import numpy as np
import pytest

from uavai.learning.demonstrations import make_demonstrations
from uavai.learning.filtering import calibrate_threshold
from uavai.learning.model_io import ModelBundle
from uavai.learning.qlearning import train_qtable
from uavai.learning.world_model import learn_world_model
from uavai.mission.belief import InFlight, data_before_s
from uavai.mission.fleet import simulate_fleet
from uavai.mission.simulator import MissionParams, simulate_mission
from uavai.network.events import generate_events_for
from uavai.network.fleet import Fleet
from uavai.network.scenario import Scenario, Users, random_scenario
from uavai.planners import make_planner
from uavai.planners.fleet import make_fleet_planner
from uavai.routing import FleetProblem, solve_fleet

TIMING = ("plan_ms", "replan_ms_p50", "replan_ms_max", "method")


@pytest.fixture(scope="module")
def bundle():
    demos = make_demonstrations(300, 4, workers=1, progress=False)
    world = learn_world_model(demos)
    q = train_qtable(demos.words, np.random.default_rng(0), letters=world.letters)
    return ModelBundle(world, {"filter": calibrate_threshold(world, demos), "qtable": q.to_arrays()})


def scaled(sc: Scenario, factor: np.ndarray) -> Scenario:
    users = Users(sc.users.xy, sc.users.hotspot, sc.users.demand_mbit * np.asarray(factor)[sc.users.hotspot])
    return Scenario(sc.depot, sc.ids, sc.centres, users, sc.params, sc.uav, sc.channel, sc.seed)


def perturbed(n: int, seed: int, share: float = 0.3) -> Scenario:
    sc = random_scenario(n, seed)
    rng = np.random.default_rng(seed)
    return scaled(sc, np.where(rng.random(n) < share, np.where(rng.random(n) < 0.5, 2.0, 0.5), 1.0))


def belief(bundle, **kw) -> InFlight:
    return InFlight(bundle.world, threshold=float(bundle.extra["filter"]["threshold"]), **kw)


def _strip(d: dict) -> dict:
    d = {k: v for k, v in d.items() if k not in TIMING}
    d["events"] = [{**e, "replan_ms": e["replan_ms"] is not None} for e in d["events"]]
    return d


@pytest.mark.parametrize(("method", "hidden"), [("ain", True), ("ql", True), ("optimizer", False)])
def test_one_uav_in_flight_is_exactly_the_single_uav_in_flight_mission(bundle, method, hidden):
    sc = perturbed(25, 5)
    sched = generate_events_for(sc, 4, n_appear=3, n_disappear=2, n_users=2)
    policy = "every" if method == "optimizer" else "abnormal"
    for params in (MissionParams(), MissionParams(deadline_s=4000.0)):
        single = simulate_mission(sc, make_planner(method, bundle, seed=0), sched, params,
                                  inflight=belief(bundle, hidden_demand=hidden, replan=policy))
        fleet = simulate_fleet(sc, Fleet.shared(sc.depot, 1), make_fleet_planner(method, bundle, seed=0),
                               sched, params, inflight=belief(bundle, hidden_demand=hidden, replan=policy))
        assert single.abnormalities                                   # the case exercises the replans
        assert _strip(fleet.uavs[0].to_dict()) == _strip(single.to_dict())
        assert np.array_equal(fleet.uavs[0].waypoints, single.waypoints)
        d = fleet.to_dict()
        assert d["observations"] == [{"uav": 0, **o} for o in single.to_dict()["observations"]]
        assert d["abnormalities"] == list(single.abnormalities) and d["reallocations"] == 0


def test_a_surprise_of_one_uav_reallocates_to_the_others(bundle):
    """UAV 0's first hotspot holds 15 times its demand: the fleet sees it (abnormal), hands UAV 0's
    pending hotspots to the other UAVs, and the makespan is shorter than without replanning."""
    sc = random_scenario(24, 11)
    fleet = Fleet.shared(sc.depot, 3)
    planner = make_fleet_planner("ain", bundle, seed=0)
    routes = planner.plan_fleet(sc, fleet.depots)
    first = int(routes[0][0])
    heavy = scaled(sc, np.where(np.arange(sc.n) == first, 15.0, 1.0))
    runs = {}
    for policy in ("abnormal", "never"):
        inf = belief(bundle, hidden_demand=True, replan=policy)
        runs[policy] = simulate_fleet(heavy, fleet, make_fleet_planner("ain", bundle, seed=0), inflight=inf)
    on, off = runs["abnormal"], runs["never"]
    assert sc.ids[first] in on.uavs[0].abnormalities
    assert on.reallocations >= 1 and off.reallocations == 0
    planned0 = {sc.ids[i] for i in routes[0]}
    taken = planned0 & (set(on.uavs[1].served) | set(on.uavs[2].served))
    assert taken                                                      # the others' plans changed
    assert set(off.uavs[0].served) == planned0
    assert on.makespan_s < 0.9 * off.makespan_s
    assert sorted(on.served) == sorted(off.served)                   # every hotspot still served once
    kinds = [e.kind for e in on.uavs[0].events]
    assert "abnormal" in kinds


def test_a_plug_in_without_ready_s_reallocates_too(bundle):
    from pathlib import Path

    spec = str(Path(__file__).resolve().parents[2] / "examples" / "nearest_neighbour.py") + ":fleet_factory"
    sc = random_scenario(24, 11)
    fleet = Fleet.shared(sc.depot, 3)
    routes = make_fleet_planner(spec).plan_fleet(sc, fleet.depots)
    heavy = scaled(sc, np.where(np.arange(sc.n) == int(routes[0][0]), 15.0, 1.0))
    r = simulate_fleet(heavy, fleet, make_fleet_planner(spec), inflight=belief(bundle, hidden_demand=True))
    assert r.reallocations >= 1 and sorted(r.served) == sorted(sc.ids)


def test_the_fleet_shares_one_belief(bundle):
    sc = perturbed(18, 3)
    inf = belief(bundle, hidden_demand=True)
    r = simulate_fleet(sc, Fleet.shared(sc.depot, 3), make_fleet_planner("ain", bundle, seed=0), inflight=inf)
    assert inf.revealed == set(r.served)                             # UAV 0's belief knows every UAV's
    per = [set(o.hotspot for o in u.observations) for u in r.uavs]
    assert all(per) and set().union(*per) == set(r.served)
    d = r.to_dict()
    assert {o["uav"] for o in d["observations"]} == {0, 1, 2}
    assert d["hidden_demand"] and d["filtering"] and d["replan_on"] == "abnormal"
    for u in d["uavs"]:                                               # per UAV as the single-UAV JSON
        assert {"observations", "abnormalities", "hidden_demand", "abnormality_threshold"} <= set(u)


@pytest.mark.parametrize("method", ["ain", "optimizer"])
def test_open_loop_fleet_misses_the_deadline_that_filtering_meets(bundle, method):
    """Doubled demand everywhere: the open-loop fleet believes its predictions and comes back late; the
    filtered fleet sees the delay, cuts and re-allocates."""
    sc = random_scenario(30, 8)
    heavy = scaled(sc, np.full(sc.n, 2.0))
    fleet = Fleet.shared(sc.depot, 3)
    deadline = 0.8 * solve_fleet(FleetProblem.from_scenario(sc, fleet), "default").metrics.makespan_s
    params = MissionParams(deadline_s=deadline)
    runs = {}
    for filtering in (True, False):
        inf = belief(bundle, hidden_demand=True, filtering=filtering,
                     replan="every" if method == "optimizer" else "abnormal")
        runs[filtering] = simulate_fleet(heavy, fleet, make_fleet_planner(method, bundle, seed=0),
                                         params=params, inflight=inf)
    assert runs[True].deadline_met
    assert not runs[False].deadline_met
    assert sum(data_before_s(u, deadline) for u in runs[True].uavs) > 0
    assert runs[True].reallocations >= 1


def test_in_flight_fleet_missions_are_deterministic(bundle):
    sc = perturbed(22, 7, 0.4)
    sched = generate_events_for(sc, 7, n_appear=3, n_disappear=2, n_users=2)
    runs = [simulate_fleet(sc, Fleet.shared(sc.depot, 3), make_fleet_planner("optimizer", bundle, seed=0),
                           sched, MissionParams(deadline_s=2000.0),
                           inflight=belief(bundle, hidden_demand=True, replan="every")) for _ in range(2)]
    a, b = (r.to_dict() for r in runs)
    for d in (a, b):
        d.pop("plan_ms"), d.pop("replan_ms_p50"), d.pop("replan_ms_max"), d.pop("assignments")
        d["uavs"] = [_strip(u) for u in d["uavs"]]
    assert a == b and runs[0].reallocations >= 1
    lives = sc.n + sum(e.kind == "appear" for e in sched)
    assert len(runs[0].served) + len(runs[0].missed) == lives
