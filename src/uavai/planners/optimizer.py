"""The TSPWP optimizer as a planner (paper §4: the reference every learned planner is compared with).

``plan`` solves the whole scenario with a registered solver (``default``: exact up to 12 hotspots,
then the strongest heuristic). ``replan`` solves the remaining problem: an open path from where the
UAV is, through the pending and the new hotspots, to the depot (``Problem.start``); its solve time
is the replanning time. It needs no world model.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any

import numpy as np

from uavai.network.scenario import Scenario
from uavai.planners.base import PlannerError
from uavai.planners.registry import planner_factory
from uavai.routing import Problem, solve
from uavai.routing.solvers.registry import solvers


def _has_start() -> bool:
    return any(f.name == "start" for f in fields(Problem))


class OptimizerPlanner:
    """Plan = ``solve(Problem.from_scenario(s), solver, seed=seed)``; replan = the open-path re-solve."""

    name = "optimizer"

    def __init__(self, *, seed: int = 0, solver: str = "default", **options: Any) -> None:
        if solver not in solvers():
            raise PlannerError(f"optimizer: unknown solver {solver!r}; expected one of "
                               f"{', '.join(solvers())}")
        self.seed = int(seed)
        self.solver = solver
        self.options = options

    def plan(self, scenario: Scenario) -> np.ndarray:
        """The solver's route over every hotspot of ``scenario`` (indices; skipped ones left out)."""
        return solve(Problem.from_scenario(scenario), self.solver, seed=self.seed, **self.options).route

    def replan(self, scenario: Scenario, start_xy: np.ndarray, route: np.ndarray,
               added: np.ndarray) -> np.ndarray:
        """Re-solve start -> (pending + added hotspots) -> depot; indices into ``scenario``."""
        pending = np.concatenate([np.asarray(route, dtype=np.int64).reshape(-1),
                                  np.asarray(added, dtype=np.int64).reshape(-1)])
        if pending.size and (pending.min() < 0 or pending.max() >= scenario.n):
            raise PlannerError(f"optimizer: replan got hotspot indices outside 0..{scenario.n - 1}")
        pending = np.unique(pending)
        if pending.size == 0:
            return np.zeros(0, dtype=np.int64)
        if not _has_start():
            raise PlannerError("optimizer: replanning needs open-path problems (Problem.start), "
                               "which this version of uavai.routing.problem does not have")
        full = Problem.from_scenario(scenario)
        sub = Problem(full.depot, full.centres[pending], full.prize_mbps[pending],
                      full.service_s[pending], full.speed_mps, full.weights,
                      start=np.asarray(start_xy, dtype=float).reshape(2), airspace=full.airspace)
        sol = solve(sub, self.solver, seed=self.seed, **self.options)
        return pending[sol.route]


@planner_factory(kind="optimizer", needs_model=False,
                 description="TSPWP optimizer (exact up to 12 hotspots, then ILS); replans by re-solving")
def make_optimizer_planner(model: Any = None, *, seed: int = 0, **options: Any) -> OptimizerPlanner:
    """Factory for :data:`uavai.planners.PLANNERS`; ``model`` is ignored (the optimizer needs none)."""
    del model
    return OptimizerPlanner(seed=seed, **options)
