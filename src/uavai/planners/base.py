"""The planner protocol (STYLE practice 4): the experiment runner and the mission simulator know
only this.

Routes are hotspot indices into the scenario given (depot implied at both ends, see
:mod:`uavai.tspwp`).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from uavai.errors import UavaiError
from uavai.scenario import Scenario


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
