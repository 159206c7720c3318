"""Planner ``optimizer``: plan = the solver's route; replan = best open path from the UAV, by brute force."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from uavai.network.scenario import random_scenario
from uavai.planners import PlannerError, make_planner
from uavai.routing import Problem, solve


def open_path_objective(problem: Problem, start: np.ndarray, route: tuple[int, ...]) -> float:
    pts = [start, *problem.centres[list(route)], problem.depot]
    km = sum(float(np.hypot(*(b - a))) for a, b in itertools.pairwise(pts)) / 1000.0
    return problem.weights.alpha * km - problem.weights.beta * float(problem.prize_mbps[list(route)].sum())


def test_plan_is_the_default_solvers_route() -> None:
    scen = random_scenario(9, seed=4)
    route = make_planner("optimizer", seed=1).plan(scen)
    assert np.array_equal(route, solve(Problem.from_scenario(scen), "default", seed=1).route)


def test_replan_is_the_best_open_path_over_pending_and_added() -> None:
    scen = random_scenario(9, seed=5)
    problem = Problem.from_scenario(scen)
    start = np.array([300.0, 1700.0])
    pending, added = np.array([6, 1, 3]), np.array([8, 0])
    new = make_planner("optimizer").replan(scen, start, pending, added)
    assert set(new.tolist()) <= {6, 1, 3, 8, 0}
    best = min(open_path_objective(problem, start, p)
               for k in range(0, 6) for sub in itertools.combinations([0, 1, 3, 6, 8], k)
               for p in itertools.permutations(sub))
    assert open_path_objective(problem, start, tuple(new.tolist())) == pytest.approx(best)


def test_replan_edge_cases() -> None:
    scen = random_scenario(4, seed=6)
    planner = make_planner("optimizer")
    none = np.array([], dtype=int)
    assert planner.replan(scen, np.array([0.0, 0.0]), none, none).size == 0
    with pytest.raises(PlannerError, match=r"outside 0\.\.3"):
        planner.replan(scen, np.array([0.0, 0.0]), np.array([7]), none)
    with pytest.raises(PlannerError, match="unknown solver 'nope'"):
        make_planner("optimizer", solver="nope")
