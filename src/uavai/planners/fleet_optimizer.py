"""``fleet-optimizer``: the fleet TSPWP optimizer as a fleet planner (docs/fleet.md).

``plan_fleet`` solves the fleet problem (:func:`uavai.routing.solve_fleet`, ``default``: exact for
N <= 10 and K <= 3, else our heuristic): least makespan, then the per-UAV prize step. ``assign`` gives a
hotspot that appears to the UAV whose remaining mission would end earliest with it (its completion
time after the cheapest insertion, flight plus hover, plus ``ready_s`` in flight: the makespan grows
least; ties: the least detour).
``replan`` is the single-UAV optimizer's open-path re-solve for that UAV. One UAV: ``optimizer``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uavai.network.airspace import leg_lengths_m, scenario_airspace
from uavai.network.scenario import Scenario
from uavai.planners.base import check_seed
from uavai.planners.fleet import FleetComposite, check_assign, check_depots
from uavai.planners.registry import planner_factory
from uavai.routing import FleetProblem, Problem, solve_fleet


def remaining_time_s(scenario: Scenario, start: np.ndarray, route: np.ndarray, depot: np.ndarray) -> float:
    """Flight start -> route -> depot over v plus the hover times of ``route`` (s)."""
    pts = np.vstack([start, scenario.centres[route], depot])
    space = scenario_airspace(scenario)
    legs = np.hypot(*np.diff(pts, axis=0).T).sum() if space is None else \
        leg_lengths_m(space, pts[:-1], pts[1:]).sum()
    return float(legs / scenario.uav.speed_mps + scenario.service_s[route].sum())


def cheapest_insertion_s(scenario: Scenario, start: np.ndarray, route: np.ndarray, depot: np.ndarray,
                         v: int) -> float:
    """Least added flight time (s) of hotspot ``v`` on the open path start -> route -> depot."""
    pts = np.vstack([start, scenario.centres[route], depot])
    c = scenario.centres[v]
    a, b = pts[:-1], pts[1:]
    space = scenario_airspace(scenario)
    if space is None:
        detour = np.hypot(*(a - c).T) + np.hypot(*(b - c).T) - np.hypot(*(b - a).T)
    else:                                       # around the no-fly zones
        cc = np.broadcast_to(c, a.shape)
        detour = leg_lengths_m(space, a, cc) + leg_lengths_m(space, cc, b) - leg_lengths_m(space, a, b)
    return float(detour.min() / scenario.uav.speed_mps)


class FleetOptimizerPlanner(FleetComposite):
    name = "fleet-optimizer"
    single_method = "optimizer"

    def __init__(self, model: Any = None, *, seed: int = 0, solver: str = "default", **options: Any) -> None:
        self.fleet_solver = solver
        self.fleet_options = options
        super().__init__(model, seed=check_seed(self.name, seed))

    def plan_fleet(self, scenario: Scenario, depots: np.ndarray) -> list[np.ndarray]:
        depots = check_depots(depots)
        fp = FleetProblem(Problem.from_scenario(scenario), depots)
        return list(solve_fleet(fp, self.fleet_solver, seed=self.seed, **self.fleet_options).routes)

    def assign(self, scenario: Scenario, depots: np.ndarray, starts: np.ndarray,
               routes: list[np.ndarray], added: int, active: np.ndarray,
               ready_s: np.ndarray | None = None) -> int:
        depots, starts, active = check_assign(self.name, depots, starts, routes, active)
        ready = np.zeros(len(depots)) if ready_s is None else np.asarray(ready_s, dtype=float)
        best, best_k = (np.inf, np.inf), -1
        for k in np.flatnonzero(active):
            r = np.asarray(routes[k], dtype=np.int64)
            ins = cheapest_insertion_s(scenario, starts[k], r, depots[k], added)
            key = (ready[k] + remaining_time_s(scenario, starts[k], r, depots[k]) + ins
                   + scenario.service_s[added], ins)
            if key < best:
                best, best_k = key, int(k)
        return best_k


@planner_factory(kind="optimizer", needs_model=False,
                 description="the fleet optimizer (least makespan) as a fleet planner (docs/fleet.md)")
def factory(model: Any = None, *, seed: int = 0, **options: Any) -> FleetOptimizerPlanner:
    """``make_planner("fleet-optimizer")``; options ``solver`` (a fleet solver) and its options."""
    del model
    return FleetOptimizerPlanner(seed=seed, **options)
