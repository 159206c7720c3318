"""``fleet-ql``: the modified Q-learning baseline for K UAVs (docs/fleet.md).

Per UAV, the ``ql`` planner on that UAV's view (its hotspots and its depot): each UAV's mission
Q-matrix is the learned table restricted to its own letters and depot (docs/qlearning.md). Q-learning
has no model of time, so the hotspots are allocated by a documented geometric rule instead of a
prediction:

- **plan** (one shared depot): the *sweep* rule: hotspots sorted by their angle around the depot
  (from the positive x axis, counter-clockwise; ties by distance), cut into K sectors of equal count
  (the first N mod K sectors one more); UAV k takes sector k. Own depots: each hotspot goes to the
  nearest depot (ties: the lower UAV index);
- **online**: an appearing hotspot goes to the nearest UAV that can still take work (its current
  position, or the hotspot it is serving; ties: the lower index); that UAV replans with ``ql``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uavai.network.airspace import leg_lengths_m, scenario_airspace
from uavai.network.scenario import Scenario
from uavai.planners.base import check_seed
from uavai.planners.fleet import FleetComposite, check_assign
from uavai.planners.registry import planner_factory


def sweep_split(centres: np.ndarray, depot: np.ndarray, k: int) -> list[np.ndarray]:
    """K sectors of (nearly) equal count by angle around ``depot`` (indices, in angle order)."""
    d = centres - depot[None, :]
    angle = np.mod(np.arctan2(d[:, 1], d[:, 0]), 2 * np.pi)
    order = np.lexsort((np.hypot(d[:, 0], d[:, 1]), angle))
    return [np.asarray(p, dtype=np.int64) for p in np.array_split(order, k)]


class FleetQLPlanner(FleetComposite):
    name = "fleet-ql"
    single_method = "ql"

    def __init__(self, bundle: Any, *, seed: int = 0, **options: Any) -> None:
        super().__init__(bundle, seed=check_seed(self.name, seed), **options)

    def split(self, scenario: Scenario, depots: np.ndarray) -> list[np.ndarray]:
        k = len(depots)
        if np.all(depots == depots[0]):
            return sweep_split(scenario.centres, depots[0], k)
        space = scenario_airspace(scenario)
        if space is None:
            dist = np.hypot(*(scenario.centres[:, None, :] - depots[None, :, :]).transpose(2, 0, 1))
        else:                                   # around the no-fly zones
            dist = np.column_stack([leg_lengths_m(space, scenario.centres,
                                                  np.broadcast_to(d, (scenario.n, 2))) for d in depots])
        owner = np.argmin(dist, axis=1)
        return [np.flatnonzero(owner == j) for j in range(k)]

    def assign(self, scenario: Scenario, depots: np.ndarray, starts: np.ndarray,
               routes: list[np.ndarray], added: int, active: np.ndarray,
               ready_s: np.ndarray | None = None) -> int:
        """The nearest active UAV (by flight distance; ``ready_s`` is not used)."""
        del ready_s
        _, starts, active = check_assign(self.name, depots, starts, routes, active)
        dist = leg_lengths_m(scenario_airspace(scenario), starts,
                             np.broadcast_to(scenario.centres[added], starts.shape))
        dist[~active] = np.inf
        return int(np.argmin(dist))


@planner_factory(kind="learned", needs_model=True,
                 description="fleet modified-QL: sweep allocation, nearest UAV online (docs/fleet.md)")
def factory(bundle: Any, *, seed: int = 0, **options: Any) -> FleetQLPlanner:
    """``make_planner("fleet-ql", bundle)``; options as ``ql``'s."""
    return FleetQLPlanner(bundle, seed=seed, **options)
