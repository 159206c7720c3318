"""Shared fleet-planner machinery (docs/fleet.md): not a planner itself.

A fleet planner (:class:`~uavai.planners.base.FleetPlanner`) is a planner with two more methods,
``plan_fleet`` and ``assign``. The built-in ones (``fleet-optimizer``, ``fleet-ain``, ``fleet-ql``) are
:class:`FleetComposite` objects: they split the hotspots among the UAVs by their own rule, let a
single-UAV planner of their method (made by name through the registry, so that no planner module
imports another) plan each UAV's route on that UAV's view of the scenario (its hotspots, its depot),
and replan one UAV at a time with the same single-UAV planner.

With one UAV a composite is its single-UAV planner exactly: the whole scenario goes to UAV 0, whose
view is the scenario itself.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from uavai.network.scenario import Scenario
from uavai.planners.base import Planner, PlannerError
from uavai.planners.registry import make_planner

#: Single-UAV method -> its built-in fleet planner (``--method ain --uavs 3`` flies ``fleet-ain``).
FLEET_METHODS: dict[str, str] = {"optimizer": "fleet-optimizer", "ain": "fleet-ain", "ql": "fleet-ql"}


def uav_view(scenario: Scenario, hotspots: np.ndarray, depot: np.ndarray) -> Scenario:
    """UAV k's scenario: ``hotspots`` (indices, in that order) with their users, and its ``depot``."""
    hotspots = np.asarray(hotspots, dtype=np.int64)
    sub = scenario if (len(hotspots) == scenario.n and np.array_equal(hotspots, np.arange(scenario.n))) \
        else scenario.subset(hotspots)
    depot = np.asarray(depot, dtype=float).reshape(2)
    if np.array_equal(depot, sub.depot):
        return sub
    return dataclasses.replace(sub, depot=depot)


def check_depots(depots: Any) -> np.ndarray:
    d = np.asarray(depots, dtype=float)
    if d.ndim != 2 or d.shape[1] != 2 or len(d) < 1 or not np.isfinite(d).all():
        raise PlannerError(f"plan_fleet: depots must be (K, 2) finite coordinates, got shape {d.shape}")
    return d


def check_assign(name: str, depots: Any, starts: Any, routes: Any, active: Any) -> tuple[np.ndarray, ...]:
    d = check_depots(depots)
    s = np.asarray(starts, dtype=float)
    a = np.asarray(active, dtype=bool).reshape(-1)
    if s.shape != d.shape or len(routes) != len(d) or a.shape != (len(d),):
        raise PlannerError(f"{name}: assign expects one start, one route and one flag per UAV")
    if not a.any():
        raise PlannerError(f"{name}: assign: no UAV can take the hotspot")
    return d, s, a


class FleetComposite:
    """K routes from a hotspot split (:meth:`split`, overridden) and one single-UAV planner per route."""

    name = "fleet"
    single_method = "optimizer"

    def __init__(self, model: Any = None, *, seed: int = 0, **options: Any) -> None:
        self.model = model
        self.seed = seed
        self.single: Planner = make_planner(self.single_method, model, seed=seed, **options)

    # --- one UAV: the single-UAV planner -------------------------------------------------------
    def plan(self, scenario: Scenario) -> np.ndarray:
        return self.single.plan(scenario)

    def replan(self, scenario: Scenario, start_xy: np.ndarray, route: np.ndarray,
               added: np.ndarray) -> np.ndarray:
        return self.single.replan(scenario, start_xy, route, added)

    # --- K UAVs ------------------------------------------------------------------------------------
    def split(self, scenario: Scenario, depots: np.ndarray) -> list[np.ndarray]:
        """The hotspots of each UAV (indices); every hotspot in exactly one list."""
        raise NotImplementedError

    def refine(self, scenario: Scenario, depots: np.ndarray, routes: list[np.ndarray]) -> list[np.ndarray]:
        """Improve the K routes together (default: as they are)."""
        return routes

    def plan_fleet(self, scenario: Scenario, depots: np.ndarray) -> list[np.ndarray]:
        depots = check_depots(depots)
        if len(depots) == 1:
            return [np.asarray(self.single.plan(uav_view(scenario, np.arange(scenario.n), depots[0])),
                               dtype=np.int64)]
        parts = self.split(scenario, depots)
        routes = []
        for k, part in enumerate(parts):
            part = np.asarray(part, dtype=np.int64)
            if len(part) == 0:
                routes.append(part)
                continue
            local = np.asarray(self.single.plan(uav_view(scenario, part, depots[k])), dtype=np.int64)
            routes.append(part[local])
        return self.refine(scenario, depots, routes)


def make_fleet_planner(method: str, model: Any = None, *, seed: int = 0, **options: Any) -> Any:
    """The fleet planner of ``method``: ``optimizer``, ``ain`` and ``ql`` map to their built-in fleet
    planners; any other method (a plug-in included) must itself have ``plan_fleet`` and ``assign``."""
    target = FLEET_METHODS.get(method, method)
    planner = make_planner(target, model, seed=seed, **options)
    missing = [m for m in ("plan_fleet", "assign") if not callable(getattr(planner, m, None))]
    if missing:
        raise PlannerError(f"--method {method}: not a fleet planner (it has no {' or '.join(missing)}); "
                           f"fleet methods: {', '.join(FLEET_METHODS)} or "
                           f"{', '.join(FLEET_METHODS.values())} (docs/fleet.md)")
    return planner


__all__ = ["FLEET_METHODS", "FleetComposite", "check_assign", "make_fleet_planner", "uav_view"]
