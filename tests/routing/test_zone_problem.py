"""The routing problem on the flights around no-fly zones (docs/airspace.md): every solver plans on the
flight matrix, a route's length is its polyline's, the coordinate kernels read the table."""

from __future__ import annotations

import numpy as np
import pytest

from uavai.errors import SolverError
from uavai.experiments.zoned import zoned_scenario
from uavai.network.airspace import polyline_length_m, route_polyline, scenario_airspace
from uavai.network.fleet import Fleet
from uavai.params import TSPWPParams
from uavai.routing import FleetProblem, Problem, solve, solve_fleet
from uavai.routing.prize.step import extended_dist_m, extended_points, extended_table
from uavai.routing.solvers.registry import available_solvers


@pytest.fixture(scope="module")
def city():
    return zoned_scenario(11, 20, 4)


def test_the_problem_s_distances_are_the_flights(city):
    p = Problem.from_scenario(city)
    assert p.airspace is scenario_airspace(city)
    diff = p.points[:, None, :] - p.points[None, :, :]
    euclid = np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))
    assert (p.dist_m >= euclid - 1e-9).all() and (p.dist_m > euclid + 1.0).any()
    np.testing.assert_array_equal(p.dist_m, p.flights.matrix)
    t = extended_points(p)
    assert t.shape == (p.n + 2, p.n + 3)
    np.testing.assert_array_equal(t[:, :-1], extended_dist_m(p))
    np.testing.assert_array_equal(extended_table(p), t)


@pytest.mark.parametrize("budget", [None, 0.5])
def test_every_solver_plans_on_the_flights(city, budget):
    full = solve(Problem.from_scenario(city), "default").metrics.completion_time_s
    weights = TSPWPParams(budget_s=None if budget is None else budget * full)
    p = Problem.from_scenario(city, weights)
    best = solve(p, "exact")                  # the optimum on the flight matrix (Held-Karp)
    for name in ("default", "ils", "two-opt", *[s for s in ("pyvrp", "ortools") if s in available_solvers()]):
        sol = solve(p, name, seed=1)
        poly = route_polyline(city, sol.route)
        assert p.airspace.polyline_clear(poly)
        assert polyline_length_m(poly) == pytest.approx(sol.metrics.distance_m, rel=1e-9)
        if name in ("default", "ils"):
            assert sol.metrics.objective == pytest.approx(best.metrics.objective, abs=1e-9)


def test_an_open_path_from_mid_flight_and_a_battery_view(city):
    space = scenario_airspace(city)
    start = np.array([city.depot[0] + 300.0, city.depot[1] - 200.0])
    assert space.inside(start)[0] < 0
    base = Problem.from_scenario(city)
    p = Problem(base.depot, base.centres, base.prize_mbps, base.service_s, base.speed_mps, base.weights,
                start=start, airspace=base.airspace)
    sol = solve(p, "default", seed=0)
    poly = route_polyline(city, sol.route, start=start)
    assert space.polyline_clear(poly)
    assert polyline_length_m(poly) == pytest.approx(sol.metrics.distance_m, rel=1e-9)
    ev = base.energy_view()
    assert ev is None or ev.airspace is base.airspace


def test_alpha_candidates_need_straight_lines(city):
    big = zoned_scenario(30, 10, 1)
    with pytest.raises(SolverError, match="alpha-nearness"):
        solve(Problem.from_scenario(big), "ils", candidates="alpha")


def test_the_fleet_plans_on_the_flights(city):
    depots = np.array([city.depot, city.centres[0]])           # a hotspot centre: outside the zones
    fp = FleetProblem.from_scenario(city, Fleet(depots))
    assert (fp.dist_m > np.hypot(*(fp.points[:, None] - fp.points[None]).transpose(2, 0, 1)) + 1.0).any()
    sol = solve_fleet(fp, "default", seed=0)
    for k, r in enumerate(sol.routes):
        poly = route_polyline(city, r, depot=depots[k])
        assert fp.problem.airspace.polyline_clear(poly)
        assert polyline_length_m(poly) == pytest.approx(sol.metrics.uavs[k].distance_m, rel=1e-9)
