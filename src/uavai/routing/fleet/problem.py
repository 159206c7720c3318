"""The fleet TSPWP: K UAVs serve the hotspots together (docs/fleet.md).

UAV k flies the closed route depot_k -> its hotspots -> depot_k. The routes are disjoint; a hotspot in
none of them is *skipped*. The mission's completion time is the **makespan**, the return of the last
UAV: max over k of (length_k / v + hover time of its hotspots). Total flight distance and total
sum-rate are reported beside it, and each UAV's route keeps the single-UAV figures of paper eq. 2
(:func:`uavai.routing.problem.route_metrics` on that UAV's problem).

The fleet solvers minimise the makespan over routes that serve every hotspot (ties: the total
distance); then each UAV's route goes through the single-UAV prize-collecting step
(:func:`uavai.routing.prize.step.prize_collect`: eq. 2's drop rule and, with ``TSPWPParams.budget_s``, the
completion-time budget, a deadline per UAV). With one UAV, ``default`` and ``ils`` are exactly the
single-UAV ``default`` solver. The solvers: :mod:`uavai.routing.solvers.fleet`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from uavai.errors import RouteError
from uavai.network.fleet import Fleet
from uavai.network.scenario import Scenario
from uavai.params import TSPWPParams
from uavai.routing.problem import Problem, RouteMetrics, check_dense, route_metrics, validate_route


@dataclass(frozen=True, eq=False)
class FleetProblem:
    """The hotspots of ``problem`` (prizes, service times, speed, weights) served by K UAVs whose
    depots are the rows of ``depots`` (K, 2). ``problem.depot`` is not used; ``problem.start`` must be
    None. ``weights.budget_s`` bounds every UAV's completion time (a deadline per UAV)."""

    problem: Problem
    depots: np.ndarray

    def __post_init__(self) -> None:
        depots = np.asarray(self.depots, dtype=float)
        if depots.ndim != 2 or depots.shape[1] != 2 or len(depots) < 1 or not np.isfinite(depots).all():
            raise RouteError(f"fleet problem: depots must be (K, 2) finite coordinates, got {depots.shape}")
        if self.problem.start is not None:
            raise RouteError("fleet problem: the hotspot problem must have no start")
        check_dense(self.problem.n, "fleet problem")        # its solvers work on the (K + N)^2 matrices
        object.__setattr__(self, "depots", depots)

    @classmethod
    def from_scenario(cls, scenario: Scenario, fleet: Fleet | None = None,
                      weights: TSPWPParams | None = None) -> FleetProblem:
        """The scenario's hotspots and the fleet's depots (one UAV at the depot by default)."""
        fleet = fleet or Fleet.shared(scenario.depot, 1)
        return cls(Problem.from_scenario(scenario, weights), fleet.depots)

    @property
    def k(self) -> int:
        return len(self.depots)

    @property
    def n(self) -> int:
        return self.problem.n

    def uav_problem(self, k: int) -> Problem:
        """The single-UAV problem of UAV ``k``: every hotspot, its depot."""
        p = self.problem
        if k == 0 and np.array_equal(self.depots[0], p.depot):
            return p
        return Problem(self.depots[k], p.centres, p.prize_mbps, p.service_s, p.speed_mps, p.weights,
                       energy=p.energy, airspace=p.airspace)

    @cached_property
    def points(self) -> np.ndarray:
        """(K + N, 2): the K depots, then the hotspots (node K + i = hotspot i)."""
        return np.vstack([self.depots, self.problem.centres])

    @cached_property
    def dist_m(self) -> np.ndarray:
        """(K + N)^2 Euclidean distances between the nodes of :attr:`points` (around no-fly zones: the
        shortest flights, ``problem.airspace``)."""
        if self.problem.airspace is not None:
            return self.problem.airspace.flights(self.points).matrix
        diff = self.points[:, None, :] - self.points[None, :, :]
        return np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))

    @cached_property
    def time_cost(self) -> np.ndarray:
        """Symmetric (K + N)^2 edge times c_ab / v + (tau_a + tau_b) / 2 (depots: tau = 0).

        Along a closed route depot_k -> ... -> depot_k they sum to the UAV's completion time exactly
        (each hotspot's hover time counted once, half on each of its two edges)."""
        tau = np.concatenate([np.zeros(self.k), self.problem.service_s])
        cost = self.dist_m / self.problem.speed_mps + 0.5 * (tau[:, None] + tau[None, :])
        np.fill_diagonal(cost, 0.0)
        return np.ascontiguousarray(cost)


def validate_routes(routes: Sequence[Sequence[int] | np.ndarray], n: int, k: int) -> list[np.ndarray]:
    """K routes of hotspot indices: each a valid route (:func:`validate_route`), no hotspot twice."""
    if isinstance(routes, np.ndarray) and routes.dtype != object and routes.ndim == 1:
        raise RouteError("routes: expected one route per UAV (a list of routes), got one route")
    routes = list(routes)
    if len(routes) != k:
        raise RouteError(f"routes: expected {k} routes (one per UAV), got {len(routes)}")
    out = []
    owner: dict[int, int] = {}
    for j, r in enumerate(routes):
        try:
            arr = validate_route(r, n)
        except RouteError as exc:
            raise RouteError(f"UAV {j}: {exc}") from None
        for h in arr.tolist():
            if h in owner:
                raise RouteError(f"routes: hotspot index {h} is in the routes of UAV {owner[h]} and UAV {j}")
            owner[h] = j
        out.append(arr)
    return out


@dataclass(frozen=True)
class FleetMetrics:
    """What K routes achieve: each UAV's single-UAV metrics and the fleet's figures."""

    uavs: tuple[RouteMetrics, ...]
    makespan_s: float
    distance_m: float
    sum_rate_mbps: float
    objective: float
    served: int

    @property
    def completion_time_s(self) -> float:
        """The mission's completion time: the last UAV's return (the makespan)."""
        return self.makespan_s


def fleet_metrics(fp: FleetProblem, routes: Sequence[Sequence[int] | np.ndarray]) -> FleetMetrics:
    """Per-UAV metrics (eq. 2 per UAV), makespan, total distance, total sum-rate, sum of eq. 2."""
    rs = validate_routes(routes, fp.n, fp.k)
    per = tuple(route_metrics(fp.uav_problem(j), r) for j, r in enumerate(rs))
    return FleetMetrics(
        uavs=per,
        makespan_s=max(m.completion_time_s for m in per),
        distance_m=float(sum(m.distance_m for m in per)),
        sum_rate_mbps=float(sum(m.sum_rate_mbps for m in per)),
        objective=float(sum(m.objective for m in per)),
        served=sum(m.served for m in per),
    )


def route_times_s(fp: FleetProblem, routes: Sequence[np.ndarray]) -> np.ndarray:
    """Completion time of each UAV's route (s), from :attr:`FleetProblem.time_cost`."""
    c = fp.time_cost
    out = np.zeros(len(routes))
    for j, r in enumerate(routes):
        if len(r):
            nodes = np.concatenate([[j], np.asarray(r, dtype=np.int64) + fp.k, [j]])
            out[j] = c[nodes[:-1], nodes[1:]].sum()
    return out


__all__ = ["FleetMetrics", "FleetProblem", "fleet_metrics", "route_times_s", "validate_routes"]
