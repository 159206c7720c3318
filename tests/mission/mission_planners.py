"""An honest small planner for the mission tests: cheapest insertion (no world model needed)."""

from __future__ import annotations

import numpy as np

from uavai.network.scenario import Scenario


def _insert(points: np.ndarray, path: list[int], new: int, start: np.ndarray, depot: np.ndarray) -> None:
    """Insert ``new`` into the open path start -> path -> depot at the cheapest position."""
    xy = [start, *(points[i] for i in path), depot]
    p = points[new]
    best, best_k = np.inf, 0
    for k in range(len(xy) - 1):
        a, b = xy[k], xy[k + 1]
        cost = np.hypot(*(a - p)) + np.hypot(*(p - b)) - np.hypot(*(a - b))
        if cost < best - 1e-12:
            best, best_k = cost, k
    path.insert(best_k, new)


class CheapestInsertion:
    """plan: cheapest insertion of every hotspot in index order; replan: keep the remaining order
    and insert the added hotspots at their cheapest position of the open path."""

    name = "insertion"

    def plan(self, scenario: Scenario) -> np.ndarray:
        path: list[int] = []
        for i in range(scenario.n):
            _insert(scenario.centres, path, i, scenario.depot, scenario.depot)
        return np.array(path, dtype=np.int64)

    def replan(self, scenario: Scenario, start_xy: np.ndarray, route: np.ndarray,
               added: np.ndarray) -> np.ndarray:
        path = [int(i) for i in route]
        for i in added:
            _insert(scenario.centres, path, int(i), np.asarray(start_xy, float), scenario.depot)
        return np.array(path, dtype=np.int64)
