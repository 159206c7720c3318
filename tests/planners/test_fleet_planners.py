"""Fleet planners: the protocol, one UAV = the single-UAV planner, allocation rules (docs/fleet.md)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from uavai.errors import ParameterError
from uavai.learning.demonstrations import make_demonstrations
from uavai.learning.qlearning import train_qtable
from uavai.learning.world_model import learn_world_model
from uavai.network.fleet import Fleet
from uavai.network.scenario import random_scenario
from uavai.planners import PlannerError, make_planner
from uavai.planners.base import FleetPlanner
from uavai.planners.fleet import make_fleet_planner, uav_view
from uavai.planners.fleet_ql import sweep_split
from uavai.routing import FleetProblem, fleet_metrics, solve_fleet, validate_routes


@pytest.fixture(scope="module")
def bundle():
    demos = make_demonstrations(300, 0, workers=1, progress=False)
    world = learn_world_model(demos, prior_samples=200)
    q = train_qtable(demos.words, np.random.default_rng(0), letters=world.letters)
    return SimpleNamespace(world=world, extra={"qtable": q.to_arrays()}, path="m.npz")


@pytest.mark.parametrize("method", ["optimizer", "ain", "ql"])
def test_one_uav_is_the_single_uav_planner(bundle, method):
    s = random_scenario(25, 3)
    fleet = make_fleet_planner(method, bundle, seed=2)
    single = make_planner(method, bundle, seed=2)
    assert isinstance(fleet, FleetPlanner)
    routes = fleet.plan_fleet(s, Fleet.shared(s.depot, 1).depots)
    assert len(routes) == 1 and np.array_equal(routes[0], single.plan(s))
    start, route, added = np.array([700.0, 900.0]), single.plan(s)[3:], np.array([1, 0])
    route = np.setdiff1d(route, added)
    assert np.array_equal(fleet.replan(s, start, route, added), single.replan(s, start, route, added))


@pytest.mark.parametrize("method", ["optimizer", "ain", "ql"])
@pytest.mark.parametrize("own", [False, True])
def test_fleet_plans_are_valid_and_deterministic(bundle, method, own):
    s = random_scenario(40, 5)
    depots = np.array([[300.0, 300.0], [1700.0, 1700.0], [300.0, 1700.0]]) if own else \
        Fleet.shared(s.depot, 3).depots
    p = make_fleet_planner(method, bundle, seed=1)
    a = validate_routes(p.plan_fleet(s, depots), s.n, 3)
    b = p.plan_fleet(s, depots)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert sum(len(r) for r in a) >= s.n - 2 and all(len(r) for r in a)


def test_fleet_ain_is_close_to_the_fleet_optimizer(bundle):
    s = random_scenario(50, 7)
    fp = FleetProblem.from_scenario(s, Fleet.shared(s.depot, 3))
    best = solve_fleet(fp, "default").metrics.makespan_s
    ain = fleet_metrics(fp, make_fleet_planner("ain", bundle).plan_fleet(s, fp.depots)).makespan_s
    ql = fleet_metrics(fp, make_fleet_planner("ql", bundle).plan_fleet(s, fp.depots)).makespan_s
    assert best <= ain <= 1.05 * best
    assert ql >= ain


def test_assign_rules(bundle):
    s = random_scenario(30, 2)
    depots = Fleet.shared(s.depot, 3).depots
    starts = np.array([s.centres[0], s.centres[10], s.centres[20]])
    routes = [np.array([1, 2, 3, 4, 5, 6, 7, 8]), np.array([11]), np.array([21, 22])]
    active = np.array([True, True, True])
    new = 25
    # nearest UAV for ql
    d = np.hypot(*(starts - s.centres[new]).T)
    ql = make_fleet_planner("ql", bundle)
    assert ql.assign(s, depots, starts, routes, new, active) == int(np.argmin(d))
    # the optimizer: least completion time with the hotspot; the heavily loaded UAV 0 never
    opt = make_fleet_planner("optimizer")
    k = opt.assign(s, depots, starts, routes, new, active)
    assert k in (1, 2)
    assert opt.assign(s, depots, starts, routes, new, np.array([True, False, False])) == 0
    # fleet-ain: the surprise growth of the loaded UAV 0 is the largest
    assert make_fleet_planner("ain", bundle).assign(s, depots, starts, routes, new, active) != 0
    with pytest.raises(PlannerError, match="no UAV can take"):
        opt.assign(s, depots, starts, routes, new, np.zeros(3, dtype=bool))


def test_sweep_and_view():
    s = random_scenario(20, 1)
    parts = sweep_split(s.centres, s.depot, 3)
    assert sorted(np.concatenate(parts).tolist()) == list(range(20)) and [len(p) for p in parts] == [7, 7, 6]
    v = uav_view(s, np.array([3, 1]), np.array([10.0, 20.0]))
    assert v.ids == (s.ids[3], s.ids[1]) and np.array_equal(v.depot, [10, 20])
    assert uav_view(s, np.arange(20), s.depot) is s


def test_not_a_fleet_method(bundle):
    with pytest.raises(PlannerError, match="--method ain-paper: not a fleet planner"):
        make_fleet_planner("ain-paper", bundle)


def test_fleet_ain_without_the_fleet_refinement_keeps_its_words(bundle):
    s = random_scenario(30, 6)
    depots = Fleet.shared(s.depot, 3).depots
    raw = make_fleet_planner("ain", bundle, seed=0, fleet_refine=False)
    words = raw.plan_fleet(s, depots)
    # steps 1-2 only: each UAV's word is ain's plan of its view of the split
    parts = raw.split(s, depots)
    for part, word in zip(parts, words, strict=True):
        local = raw.single.plan(uav_view(s, part, depots[0]))
        assert np.array_equal(word, np.asarray(part)[local])
    full = make_fleet_planner("ain", bundle, seed=0).plan_fleet(s, depots)
    fp = FleetProblem.from_scenario(s, Fleet.shared(s.depot, 3))
    assert fleet_metrics(fp, full).makespan_s <= fleet_metrics(fp, words).makespan_s * 1.02
    with pytest.raises(ParameterError, match="fleet_refine expected true or false"):
        make_fleet_planner("ain", bundle, fleet_refine="no")
