"""Fleet missions: K UAVs with the same events; one UAV = today's single-UAV mission (docs/fleet.md)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from uavai.learning.demonstrations import make_demonstrations
from uavai.learning.qlearning import train_qtable
from uavai.learning.world_model import learn_world_model
from uavai.mission.fleet import simulate_fleet
from uavai.mission.simulator import MissionParams, simulate_mission
from uavai.network.events import generate_events_for
from uavai.network.fleet import Fleet
from uavai.network.scenario import random_scenario
from uavai.planners import make_planner
from uavai.planners.fleet import make_fleet_planner
from uavai.routing import FleetProblem, fleet_metrics
from uavai.viewer.fleet import animate_fleet_mission, plot_fleet_mission

TIMING = ("plan_ms", "replan_ms_p50", "replan_ms_max", "method")


@pytest.fixture(scope="module")
def bundle():
    demos = make_demonstrations(300, 0, workers=1, progress=False)
    world = learn_world_model(demos, prior_samples=200)
    q = train_qtable(demos.words, np.random.default_rng(0), letters=world.letters)
    return SimpleNamespace(world=world, extra={"qtable": q.to_arrays()}, path="m.npz")


def _strip(d: dict) -> dict:
    d = {k: v for k, v in d.items() if k not in TIMING}
    d["events"] = [{**e, "replan_ms": e["replan_ms"] is not None} for e in d["events"]]
    return d


@pytest.mark.parametrize("method", ["optimizer", "ain", "ql"])
def test_one_uav_is_exactly_the_single_uav_mission(bundle, method):
    s = random_scenario(25, 4)
    sched = generate_events_for(s, 4, n_appear=4, n_disappear=3, n_users=2)
    for params in (MissionParams(), MissionParams(deadline_s=2500.0)):
        single = simulate_mission(s, make_planner(method, bundle, seed=0), sched, params)
        fleet = simulate_fleet(s, Fleet.shared(s.depot, 1), make_fleet_planner(method, bundle, seed=0),
                               sched, params)
        assert _strip(fleet.uavs[0].to_dict()) == _strip(single.to_dict())
        assert fleet.makespan_s == single.completion_time_s
        assert np.array_equal(fleet.uavs[0].waypoints, single.waypoints)


@pytest.mark.parametrize("method", ["optimizer", "ain", "ql"])
def test_fleet_mission_accounts_for_every_hotspot(bundle, method):
    s = random_scenario(30, 6)
    sched = generate_events_for(s, 6, n_appear=5, n_disappear=3, n_users=2)
    r = simulate_fleet(s, Fleet.shared(s.depot, 3), make_fleet_planner(method, bundle, seed=0), sched)
    lives = s.n + sum(e.kind == "appear" for e in sched)
    assert len(r.served) + len(r.missed) == lives
    assert len(set(r.served)) == len(r.served)
    assert r.makespan_s == max(u.completion_time_s for u in r.uavs)
    assert r.distance_m == pytest.approx(sum(u.distance_m for u in r.uavs))
    assert len(r.assignments) == 5 and {a.uav for a in r.assignments} <= {0, 1, 2}
    for k, u in enumerate(r.uavs):
        assert np.allclose(u.waypoints[0, 1:], r.depots[k]) and np.allclose(u.waypoints[-1, 1:], r.depots[k])
    d = r.to_dict()
    assert d["n_uavs"] == 3 and len(d["uavs"]) == 3 and d["completion_time_s"] == r.makespan_s


def test_without_events_the_figures_are_the_plans(bundle):
    s = random_scenario(40, 8)
    fleet = Fleet(np.array([[200.0, 200.0], [1800.0, 1800.0]]))
    p = make_fleet_planner("optimizer")
    r = simulate_fleet(s, fleet, p, None)
    m = fleet_metrics(FleetProblem.from_scenario(s, fleet), p.plan_fleet(s, fleet.depots))
    assert r.makespan_s == pytest.approx(m.makespan_s, rel=1e-12)
    assert r.distance_m == pytest.approx(m.distance_m, rel=1e-12)


def test_an_idle_uav_waits_then_takes_an_appearing_hotspot(bundle):
    s = random_scenario(1, 2)
    sched = generate_events_for(s, 2, n_appear=3)
    r = simulate_fleet(s, Fleet.shared(s.depot, 4), make_fleet_planner("optimizer"), sched)
    assert len(r.served) + len(r.missed) == 4
    assert any(u.takeoff_s > 0 for u in r.uavs)


def test_pictures(bundle, tmp_path):
    s = random_scenario(15, 3)
    sched = generate_events_for(s, 3, n_appear=2, n_disappear=1)
    r = simulate_fleet(s, Fleet.shared(s.depot, 2), make_fleet_planner("ain", bundle), sched)
    plot_fleet_mission(tmp_path / "f.png", s, r, sched)
    assert animate_fleet_mission(tmp_path / "f.gif", s, r, sched, frames=5) == 5
    assert (tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "f.gif").read_bytes()[:3] == b"GIF"
