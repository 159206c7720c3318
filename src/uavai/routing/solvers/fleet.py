"""Fleet solvers behind one interface (docs/fleet.md): ``solve_fleet(fleet_problem, solver, seed=...)``.

Every solver is a function ``(fleet_problem, seed, **options) -> K routes``; its routes go through the one
validator (:func:`uavai.routing.fleet.problem.validate_routes`), then the per-UAV prize step
(:func:`prize_step`) and the budget check. Register more with :func:`register_fleet`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from uavai.errors import SolverError
from uavai.routing.fleet import exact as fleet_exact
from uavai.routing.fleet.problem import FleetMetrics, FleetProblem, fleet_metrics, validate_routes
from uavai.routing.fleet.search import (
    ACCEPT,
    construct,
    default_fleet_kicks,
    default_fleet_stall,
    improve_fleet,
)
from uavai.routing.prize.step import extended_dist_m, prize_collect
from uavai.routing.problem import Problem, not_in
from uavai.routing.solvers import fleet_references
from uavai.routing.solvers.references import has_module
from uavai.routing.solvers.registry import checked_spec, solve
from uavai.routing.tsp.tour import reorder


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
        sub = Problem(fp.depots[j], p.centres[r], p.prize_mbps[r], p.service_s[r], p.speed_mps, p.weights,
                      airspace=p.airspace)
        d = extended_dist_m(sub)

        def reoptimise(x: np.ndarray, d: np.ndarray = d, m: int = len(r)) -> np.ndarray:
            return reorder(d, x, m, kicks=0, seed=0, neighbours=10, or_opt=True, has_start=False)

        out.append(r[prize_collect(sub, np.arange(len(r)), reoptimise)])
    return out


def solve_fleet_ils(fp: FleetProblem, seed: int = 0, *, kicks: int | None = None,
                    accept: float = ACCEPT, stall: int | None = None) -> list[np.ndarray]:
    """Our heuristic (module docstring); one UAV: the single-UAV ``default`` solver exactly.

    Default: up to :func:`default_fleet_kicks` kicks, stopped by :func:`default_fleet_stall`; with
    ``kicks`` given, exactly that many (``stall`` 0) unless ``stall`` is given too."""
    if fp.k == 1:
        return [solve(fp.uav_problem(0), "default", seed=seed).route]
    if stall is None:
        stall = default_fleet_stall(fp.n, fp.k) if kicks is None else 0
    kicks = default_fleet_kicks(fp.n, fp.k) if kicks is None else kicks
    if isinstance(kicks, bool) or not isinstance(kicks, int | np.integer) or kicks < 0:
        raise SolverError(f"ils: expected kicks an integer >= 0, got {kicks!r}")
    if isinstance(stall, bool) or not isinstance(stall, int | np.integer) or stall < 0:
        raise SolverError(f"ils: expected stall an integer >= 0, got {stall!r}")
    c = fp.time_cost
    deps = np.arange(fp.k, dtype=np.int64)
    routes = construct(c, deps, np.arange(fp.k, fp.k + fp.n, dtype=np.int64))
    routes = improve_fleet(c, deps, routes, kicks=int(kicks), seed=seed, accept=float(accept),
                           stall=int(stall))
    return [r - fp.k for r in routes]


def solve_fleet_default(fp: FleetProblem, seed: int = 0, *, kicks: int | None = None) -> list[np.ndarray]:
    """``exact`` for N <= 10 and K <= 3 (K > 1), else ``ils``; one UAV: the single-UAV default."""

    if 1 < fp.k <= fleet_exact.MAX_EXACT_K and fp.n <= fleet_exact.MAX_EXACT_N:
        return fleet_exact.solve_fleet_exact(fp, seed)
    return solve_fleet_ils(fp, seed, kicks=kicks)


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
        return not_in(self.n_hotspots, used)


def solve_fleet(fp: FleetProblem, solver: str = "default", *, seed: int = 0, **options) -> FleetSolution:
    """Solve ``fp`` with the named fleet solver, then the per-UAV prize step; routes validated."""
    spec = checked_spec(_REGISTRY, "fleet solver", solver, fp, seed, options)
    view = fp.problem.energy_view()                 # under a battery: the same search, in joules per UAV
    run = fp if view is None else FleetProblem(view, fp.depots)
    start = time.perf_counter()
    routes = validate_routes(spec.fn(run, seed, **options), fp.n, fp.k)
    if not (fp.k == 1 and solver in ("default", "ils")):       # the single-UAV solver did it already
        routes = prize_step(run, routes)
    elapsed = time.perf_counter() - start
    routes = validate_routes(routes, fp.n, fp.k)
    budget = run.problem.weights.budget_s
    metrics = fleet_metrics(fp, routes)
    if budget is not None and fleet_metrics(run, routes).makespan_s > budget + 1e-9:
        raise SolverError(f"fleet solver {solver!r} returned a route over the budget")
    return FleetSolution(tuple(routes), metrics, solver, elapsed, fp.n)


register_fleet("exact", fleet_exact.solve_fleet_exact,
               f"subset DP: optimal makespan (N <= {fleet_exact.MAX_EXACT_N}, "
               f"K <= {fleet_exact.MAX_EXACT_K})")
register_fleet("ils", solve_fleet_ils,
               "split + inter-route relocate/swap*/2-opt* and intra-route local search on the makespan, "
               "ruin-and-recreate kicks")
register_fleet("default", solve_fleet_default,
               "exact for N <= 10 and K <= 3, else ils (one UAV: the single-UAV default)")
register_fleet("ortools", fleet_references.solve_fleet_ortools,
               "OR-Tools routing, global span cost on time (time limit)",
               available=lambda: has_module("ortools"), requires="ortools")
register_fleet("pyvrp", fleet_references.solve_fleet_pyvrp,
               "PyVRP, bisection on the shift duration (time limit)",
               available=lambda: has_module("pyvrp"), requires="pyvrp")


__all__ = ["FleetMetrics", "FleetSolution", "fleet_solvers", "register_fleet", "solve_fleet"]
