"""The planner protocol (one small ``Protocol``, plan and replan): the experiment runner and the mission
simulator know only this.

Routes are hotspot indices into the scenario given (depot implied at both ends, see
:mod:`uavai.routing.problem`).
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from uavai.errors import UavaiError
from uavai.network.scenario import Scenario
from uavai.params import check_int


class PlannerError(UavaiError):
    """A planner cannot plan this scenario (for example, no world model loaded)."""


@runtime_checkable
class Planner(Protocol):
    """Plan a mission; replan after an event."""

    name: str

    def plan(self, scenario: Scenario) -> np.ndarray:
        """A closed route depot -> hotspots -> depot over ``scenario``'s hotspots (indices)."""
        ...

    def replan(self, scenario: Scenario, start_xy: np.ndarray, route: np.ndarray,
               added: np.ndarray) -> np.ndarray:
        """The route still to fly after an event.

        ``scenario`` holds every hotspot currently known (served, pending and new); ``start_xy`` is
        where the UAV is; ``route`` is the remaining planned route (indices into ``scenario``, served
        and vanished hotspots already removed); ``added`` are the indices of hotspots that appeared
        and must be inserted. Returns the new remaining route: an open path start -> ... -> depot.
        """
        ...


@runtime_checkable
class FleetPlanner(Planner, Protocol):
    """A planner that also plans for K UAVs (docs/fleet.md): ``plan`` / ``replan`` are one UAV's."""

    def plan_fleet(self, scenario: Scenario, depots: np.ndarray) -> list[np.ndarray]:
        """K disjoint closed routes (hotspot indices), route k from and to ``depots[k]``."""
        ...

    def assign(self, scenario: Scenario, depots: np.ndarray, starts: np.ndarray,
               routes: list[np.ndarray], added: int, active: np.ndarray) -> int:
        """The UAV (index) that takes hotspot ``added``, which just appeared: ``starts[k]`` is where
        UAV k is, ``routes[k]`` what it has left (indices into ``scenario``), ``active[k]`` whether it
        can still take work. The chosen UAV then replans with :meth:`replan` on its own view.

        In-flight fleet missions (docs/fleet.md) also pass ``ready_s=`` (K,): the believed time (s)
        from now until UAV k is free at ``starts[k]`` (the rest of its service), to an ``assign``
        that accepts that keyword."""
        ...


def check_seed(name: str, seed: Any) -> int:
    """A planner's seed as a Python int; PlannerError unless an integer >= 0 (numpy integers too)."""
    return check_int(f"{name}: seed", seed, error=PlannerError, numpy=True)


def _indices(name: str, values: Any, n: int, what: str) -> np.ndarray:
    arr = np.asarray(values).reshape(-1)
    if arr.size == 0:
        return np.zeros(0, dtype=np.int64)
    if not np.issubdtype(arr.dtype, np.integer):
        raise PlannerError(f"{name}: replan {what}: expected integer hotspot indices, got dtype {arr.dtype}")
    arr = arr.astype(np.int64)
    if arr.min() < 0 or arr.max() >= n:
        raise PlannerError(f"{name}: replan {what}: hotspot indices must be in 0..{n - 1}")
    return arr


def replan_inputs(name: str, n: int, start_xy: Any, route: Any, added: Any
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The checked arguments of :meth:`Planner.replan` for a scenario of ``n`` hotspots:
    ``(start, route, added)`` with ``added`` reduced to the hotspots not in ``route``, each once (in
    the order given). Raises PlannerError for indices that are not integers in 0..n-1, a route that
    visits a hotspot twice, or a start that is not two finite coordinates.
    """
    route = _indices(name, route, n, "route")
    added = _indices(name, added, n, "added")
    if len(np.unique(route)) != len(route):
        raise PlannerError(f"{name}: replan got a route that visits a hotspot twice")
    start = np.asarray(start_xy, dtype=float).reshape(-1)
    if start.shape != (2,) or not np.all(np.isfinite(start)):
        raise PlannerError(f"{name}: replan start_xy: expected two finite coordinates, got {start_xy!r}")
    planned = set(route.tolist())
    added = np.array([a for a in dict.fromkeys(added.tolist()) if a not in planned], dtype=np.int64)
    return start, route, added
