"""The fleet TSPWP: K UAVs serve the hotspots together (docs/fleet.md).

UAV k flies the closed route depot_k -> its hotspots -> depot_k. The routes are disjoint; a hotspot in
none of them is *skipped*. The mission's completion time is the **makespan**, the return of the last
UAV: max over k of (length_k / v + hover time of its hotspots). Total flight distance and total
sum-rate are reported beside it, and each UAV's route keeps the single-UAV figures of paper eq. 2
(:func:`uavai.routing.tspwp.route_metrics` on that UAV's problem).

The fleet solvers minimise the makespan over routes that serve every hotspot (ties: the total
distance); then each UAV's route goes through the single-UAV prize-collecting step
(:func:`uavai.routing.prize.prize_collect`: eq. 2's drop rule and, with ``TSPWPParams.budget_s``, the
completion-time budget, a deadline per UAV). With one UAV, ``default`` and ``ils`` are exactly the
single-UAV ``default`` solver.
"""

from __future__ import annotations

import inspect
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from uavai.errors import RouteError, SolverError
from uavai.network.fleet import Fleet
from uavai.network.scenario import Scenario
from uavai.params import TSPWPParams
from uavai.routing.heuristics import reorder
from uavai.routing.prize import extended_dist_m, prize_collect
from uavai.routing.tspwp import Problem, RouteMetrics, route_metrics, validate_route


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
        return Problem(self.depots[k], p.centres, p.prize_mbps, p.service_s, p.speed_mps, p.weights)

    @cached_property
    def points(self) -> np.ndarray:
        """(K + N, 2): the K depots, then the hotspots (node K + i = hotspot i)."""
        return np.vstack([self.depots, self.problem.centres])

    @cached_property
    def dist_m(self) -> np.ndarray:
        """(K + N)^2 Euclidean distances between the nodes of :attr:`points`."""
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


def prize_step(fp: FleetProblem, routes: Sequence[np.ndarray]) -> list[np.ndarray]:
    """The single-UAV prize-collecting step on each UAV's route (drop rule of eq. 2; the budget per UAV),
    re-ordering with local search after each change. Hotspots it drops are skipped."""
    p = fp.problem
    out = []
    for j, r in enumerate(routes):
        r = np.asarray(r, dtype=np.int64)
        if len(r) == 0:
            out.append(r)
            continue
        sub = Problem(fp.depots[j], p.centres[r], p.prize_mbps[r], p.service_s[r], p.speed_mps, p.weights)
        d = extended_dist_m(sub)

        def reoptimise(x: np.ndarray, d: np.ndarray = d, m: int = len(r)) -> np.ndarray:
            return reorder(d, x, m, kicks=0, seed=0, neighbours=10, or_opt=True, has_start=False)

        out.append(r[prize_collect(sub, np.arange(len(r)), reoptimise)])
    return out


# -------------------------------------------------------------------------------------------- solvers
FleetSolverFn = Callable[..., list[np.ndarray]]


@dataclass(frozen=True)
class FleetSolverSpec:
    name: str
    fn: FleetSolverFn
    description: str
    available: Callable[[], bool] = field(default=lambda: True)
    requires: str | None = None


_REGISTRY: dict[str, FleetSolverSpec] = {}


def register_fleet(name: str, fn: FleetSolverFn, description: str, *,
                   available: Callable[[], bool] | None = None, requires: str | None = None) -> None:
    """Add a fleet solver ``fn(fleet_problem, seed, **options) -> routes`` under ``name``."""
    _REGISTRY[name] = FleetSolverSpec(name, fn, description, available or (lambda: True), requires)


def fleet_solvers() -> dict[str, FleetSolverSpec]:
    """Every registered fleet solver, available here or not."""
    _load()
    return dict(_REGISTRY)


@dataclass(frozen=True, eq=False)
class FleetSolution:
    routes: tuple[np.ndarray, ...]
    metrics: FleetMetrics
    solver: str
    time_s: float
    n_hotspots: int

    @property
    def skipped(self) -> np.ndarray:
        """Hotspot indices no UAV visits."""
        used = np.concatenate([np.zeros(0, dtype=np.int64), *self.routes])
        return np.setdiff1d(np.arange(self.n_hotspots), used)


def solve_fleet(fp: FleetProblem, solver: str = "default", *, seed: int = 0, **options) -> FleetSolution:
    """Solve ``fp`` with the named fleet solver, then the per-UAV prize step; routes validated."""
    _load()
    spec = _REGISTRY.get(solver)
    if spec is None:
        raise SolverError(f"unknown fleet solver {solver!r}; expected one of {', '.join(_REGISTRY)}")
    if not spec.available():
        needs = f" (needs the {spec.requires} package)" if spec.requires else ""
        raise SolverError(f"fleet solver {solver!r} is not installed{needs}: pip install 'uavai[solvers]'")
    try:
        inspect.signature(spec.fn).bind(fp, seed, **options)
    except TypeError:
        allowed = ", ".join(p.name for p in inspect.signature(spec.fn).parameters.values()
                            if p.kind is p.KEYWORD_ONLY) or "none"
        raise SolverError(f"fleet solver {solver!r}: unknown option(s) {', '.join(sorted(options))}; "
                          f"expected: {allowed}") from None
    start = time.perf_counter()
    routes = validate_routes(spec.fn(fp, seed, **options), fp.n, fp.k)
    if not (fp.k == 1 and solver in ("default", "ils")):       # the single-UAV solver did it already
        routes = prize_step(fp, routes)
    elapsed = time.perf_counter() - start
    routes = validate_routes(routes, fp.n, fp.k)
    budget = fp.problem.weights.budget_s
    metrics = fleet_metrics(fp, routes)
    if budget is not None and metrics.makespan_s > budget + 1e-9:
        raise SolverError(f"fleet solver {solver!r} returned a route over the budget")
    return FleetSolution(tuple(routes), metrics, solver, elapsed, fp.n)


_LOADED = False


def _load() -> None:
    """Register the built-in fleet solvers (imported lazily: they import this module)."""
    global _LOADED
    if _LOADED:
        return
    _LOADED = True
    from uavai.routing import fleet_exact, fleet_references, fleet_search
    from uavai.routing.references import has_module

    register_fleet("exact", fleet_exact.solve_fleet_exact,
                   f"subset DP: optimal makespan (N <= {fleet_exact.MAX_EXACT_N}, K <= "
                   f"{fleet_exact.MAX_EXACT_K})")
    register_fleet("ils", fleet_search.solve_fleet_ils,
                   "split + inter-route relocate/swap/2-opt* and intra-route local search on the makespan, "
                   "ruin-and-recreate kicks")
    register_fleet("default", fleet_search.solve_fleet_default,
                   "exact for N <= 10 and K <= 3, else ils (one UAV: the single-UAV default)")
    register_fleet("ortools", fleet_references.solve_fleet_ortools,
                   "OR-Tools routing, global span cost on time (time limit)",
                   available=lambda: has_module("ortools"), requires="ortools")
    register_fleet("pyvrp", fleet_references.solve_fleet_pyvrp,
                   "PyVRP, bisection on the shift duration (time limit)",
                   available=lambda: has_module("pyvrp"), requires="pyvrp")


__all__ = ["FleetMetrics", "FleetProblem", "FleetSolution", "fleet_metrics", "fleet_solvers",
           "prize_step", "register_fleet", "route_times_s", "solve_fleet", "validate_routes"]
