"""Every learned planner's replan checks its inputs the same way (uavai.planners.base.replan_inputs):
indices in range and integer, a route without repeats, a finite start; added hotspots each once."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from uavai.learning.demonstrations import make_demonstrations
from uavai.learning.qlearning import qlearning_generator, train_qtable
from uavai.learning.world_model import learn_world_model
from uavai.network.scenario import random_scenario
from uavai.planners import PlannerError, make_planner
from uavai.routing import validate_route

METHODS = ("ain", "ain-paper", "ql")


@pytest.fixture(scope="module")
def bundle():
    demos = make_demonstrations(100, 4, workers=1, progress=False)
    world = learn_world_model(demos, prior_samples=100)
    table = train_qtable(demos.words, qlearning_generator(4), letters=world.letters)
    return SimpleNamespace(world=world, extra={"qtable": table.to_arrays()}, path="m.npz")


@pytest.mark.parametrize("method", METHODS)
def test_an_added_hotspot_given_twice_is_inserted_once(bundle, method) -> None:
    sc = random_scenario(20, seed=2)
    planner = make_planner(method, bundle, seed=0)
    route = planner.plan(sc.subset(range(15)))
    out = planner.replan(sc, np.array([500.0, 500.0]), route[3:], np.array([17, 17, 18, route[5]]))
    validate_route(out, sc.n)
    assert sorted(out.tolist()) == sorted([*route[3:].tolist(), 17, 18])


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(("route", "added", "start", "message"), [
    (np.array([1, 99]), np.array([2]), (500.0, 500.0), "route: hotspot indices must be in 0..19"),
    (np.array([1, 2]), np.array([-1]), (500.0, 500.0), "added: hotspot indices must be in 0..19"),
    (np.array([1, 2]), np.array([20]), (500.0, 500.0), "added: hotspot indices must be in 0..19"),
    (np.array([1.5]), np.array([2]), (500.0, 500.0), "integer hotspot indices"),
    (np.array([1, 1]), np.array([2]), (500.0, 500.0), "twice"),
    (np.array([1, 3]), np.array([2]), (np.nan, 500.0), "start_xy"),
])
def test_bad_replan_inputs_are_planner_errors(bundle, method, route, added, start, message) -> None:
    sc = random_scenario(20, seed=2)
    planner = make_planner(method, bundle, seed=0)
    with pytest.raises(PlannerError, match=f"{method}: replan .*{message}"):
        planner.replan(sc, np.array(start), route, added)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("seed", [-1, 1.5, "3", True, None])
def test_a_bad_seed_is_refused_when_the_planner_is_made(bundle, method, seed) -> None:
    # not a numpy ValueError/TypeError at the first plan
    with pytest.raises(PlannerError, match=f"{method}: seed expected an integer >= 0"):
        make_planner(method, bundle, seed=seed)


@pytest.mark.parametrize("method", METHODS)
def test_numpy_integer_seeds_are_seeds(bundle, method) -> None:
    sc = random_scenario(12, seed=1)
    a = make_planner(method, bundle, seed=np.int64(5)).plan(sc)
    np.testing.assert_array_equal(a, make_planner(method, bundle, seed=5).plan(sc))
