"""Reference fleet solvers from the optional extra ``uavai[solvers]``, for benchmarks (docs/fleet.md).

- ``ortools``: OR-Tools routing with K vehicles from their depots; a time dimension (flight + hover,
  centiseconds rounded up) whose *global span cost* (coefficient 1000 against the distance arc cost)
  makes the makespan the objective; guided local search under ``time_limit_s`` (default 10 s).
- ``pyvrp``: PyVRP has no min-max objective; the makespan is found by bisection on the vehicles'
  ``shift_duration`` (minimise distance subject to every route within the shift), each solve under an
  equal share of ``time_limit_s`` (default 10 s, ``steps`` default 8); the best feasible routes are kept.

Both serve every hotspot (the fleet problem of :mod:`uavai.routing.fleet.problem`); the per-UAV prize
step runs after them in :func:`uavai.routing.solve_fleet` as after ours. Not repeatable exactly (time limits).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from uavai.errors import SolverError
from uavai.routing.fleet.problem import FleetProblem, route_times_s
from uavai.routing.solvers.references import ortools_search_parameters

#: OR-Tools: weight of the span (centiseconds) against the arc cost (alpha * metres).
SPAN_COEFFICIENT = 1000


def _centiseconds(fp: FleetProblem) -> np.ndarray:
    """(K + N)^2 transit times in centiseconds, rounded up: flight a -> b plus the hover at a."""
    tau = np.concatenate([np.zeros(fp.k), fp.problem.service_s])
    return np.ceil((fp.dist_m / fp.problem.speed_mps + tau[:, None]) * 100.0).astype(np.int64)


def solve_fleet_ortools(fp: FleetProblem, seed: int = 0, *, time_limit_s: float = 10.0) -> list[np.ndarray]:
    """OR-Tools routing, global span cost on the time dimension (time-limited)."""
    del seed                                                              # no seed in OR-Tools routing
    from ortools.constraint_solver import pywrapcp

    k, n = fp.k, fp.n
    if n == 0:
        return [np.zeros(0, dtype=np.int64) for _ in range(k)]
    size = k + n
    arc = np.rint(fp.problem.weights.alpha * fp.dist_m).astype(np.int64)
    manager = pywrapcp.RoutingIndexManager(size, k, list(range(k)), list(range(k)))
    routing = pywrapcp.RoutingModel(manager)
    routing.SetArcCostEvaluatorOfAllVehicles(routing.RegisterTransitMatrix(arc.tolist()))
    cs = _centiseconds(fp)
    time_cb = routing.RegisterTransitMatrix(cs.tolist())
    horizon = int(cs.sum(axis=1).max() * 2 + cs.max() * size + 1)
    routing.AddDimension(time_cb, 0, horizon, True, "time")
    routing.GetDimensionOrDie("time").SetGlobalSpanCostCoefficient(SPAN_COEFFICIENT)
    sol = routing.SolveWithParameters(ortools_search_parameters(time_limit_s))
    if sol is None:
        raise SolverError("ortools: no solution found")
    routes = []
    for v in range(k):
        route = []
        index = sol.Value(routing.NextVar(routing.Start(v)))
        while not routing.IsEnd(index):
            route.append(manager.IndexToNode(index) - k)
            index = sol.Value(routing.NextVar(index))
        routes.append(np.array(route, dtype=np.int64))
    return routes


def _pyvrp_solve(fp: FleetProblem, shift: int | None, seed: int, runtime_s: float) -> list[np.ndarray] | None:
    from pyvrp import Model
    from pyvrp.stop import MaxRuntime

    k, n = fp.k, fp.n
    model = Model()
    pts = fp.points
    locs = [model.add_location(float(x), float(y)) for x, y in pts]
    depots = [model.add_depot(locs[j]) for j in range(k)]
    for i in range(n):
        model.add_client(locs[k + i], service_duration=math.ceil(fp.problem.service_s[i] * 100.0))
    dist = np.rint(fp.problem.weights.alpha * fp.dist_m).astype(np.int64)
    dur = np.ceil(fp.dist_m / fp.problem.speed_mps * 100.0).astype(np.int64)
    for a, la in enumerate(locs):
        for b, lb in enumerate(locs):
            if a != b:
                model.add_edge(la, lb, distance=int(dist[a, b]), duration=int(dur[a, b]))
    limit = np.iinfo(np.int64).max if shift is None else int(shift)
    for j in range(k):
        model.add_vehicle_type(num_available=1, start_depot=depots[j], end_depot=depots[j],
                               shift_duration=limit)
    with warnings.catch_warnings():      # an infeasible bisection step warns about its penalties: expected
        warnings.simplefilter("ignore")
        res = model.solve(stop=MaxRuntime(runtime_s), seed=int(seed), display=False)
    if not res.best.is_feasible():
        return None
    routes = [np.zeros(0, dtype=np.int64) for _ in range(k)]
    for r in res.best.routes():
        routes[r.vehicle_type()] = np.array([a.idx for a in r if a.is_client()], dtype=np.int64)
    return routes


def solve_fleet_pyvrp(fp: FleetProblem, seed: int = 0, *, time_limit_s: float = 10.0,
                      steps: int = 8) -> list[np.ndarray]:
    """PyVRP: bisection on the shift duration for the least makespan (time-limited)."""
    k, n = fp.k, fp.n
    if n == 0:
        return [np.zeros(0, dtype=np.int64) for _ in range(k)]
    share = time_limit_s / (steps + 1)
    best = _pyvrp_solve(fp, None, seed, share)
    if best is None:                                                      # pragma: no cover
        raise SolverError("pyvrp: no feasible solution")
    hi = route_times_s(fp, best).max()
    tau = fp.problem.service_s
    c0 = fp.dist_m[: k, k:].min(axis=0) / fp.problem.speed_mps
    lo = max(float((tau.sum()) / k), float((2 * c0 + tau).max()))
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        routes = _pyvrp_solve(fp, math.floor(mid * 100.0), seed, share)
        if routes is None:
            lo = mid
            continue
        t = route_times_s(fp, routes).max()
        if t < route_times_s(fp, best).max():
            best = routes
        hi = min(mid, t)
    return best
