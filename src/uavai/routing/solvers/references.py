"""Reference solvers from the optional extra ``uavai[solvers]``, for benchmarks (docs/model.md §2).

- ``ortools``: OR-Tools routing; profits as disjunction penalties (a skipped hotspot costs beta * R_j),
  guided local search under a time limit (``time_limit_s``, default 1 s): not repeatable exactly.
- ``elkai``: LKH-3 through elkai (TSP only: then the prize-collecting step of
  :mod:`uavai.routing.prize.step`; an open path from ``Problem.start`` is posed as an asymmetric TSP with
  the start and the depot merged into one node); repeatable (LKH's fixed default seed, ``runs``
  default 1). Its licence is for non-commercial use only.
- ``pyvrp``: PyVRP's native prize collecting (optional clients with prizes), ``seed`` and an iteration
  stop (``iterations``, default 2000 + 20 N): repeatable for a seed.
- ``fast-tsp``: near-LKH local search on 16-bit integer distances with a wall-clock budget
  (``time_limit_s``, default 1 s), then the prize-collecting step. No seed, whole budget spent: NOT
  deterministic. No open paths (``Problem.start``): a SolverError.

Costs handed to the integer solvers are scaled: 1 unit = 0.001 of the eq. 2 objective (alpha * metres
for an arc, 1000 beta R_j for a prize); durations in centiseconds, rounded up so that a route they
accept fits the budget. Every route comes back through the one validator in
:func:`uavai.routing.solvers.registry.solve`.
"""

from __future__ import annotations

import importlib.util
import math

import numpy as np

from uavai.errors import SolverError
from uavai.routing.prize.step import extended_dist_m, prize_collect
from uavai.routing.problem import Problem
from uavai.routing.tsp.tour import reorder


def has_module(name: str) -> bool:
    """True when ``name`` can be imported here (checked without importing it)."""
    return importlib.util.find_spec(name) is not None


def _nodes(problem: Problem) -> tuple[np.ndarray, int]:
    """Extended distances (0 depot, 1..N hotspots, N + 1 start) and the origin node."""
    d = extended_dist_m(problem)
    return d, (problem.n + 1 if problem.start is not None else 0)


def _with_prize_step(problem: Problem, route: np.ndarray) -> np.ndarray:
    """Prize collecting after a TSP reference, re-optimising with our local search (no kicks)."""
    d = extended_dist_m(problem)

    def reoptimise(r: np.ndarray) -> np.ndarray:
        return reorder(d, r, problem.n, kicks=0, seed=0, neighbours=10, or_opt=True,
                      has_start=problem.start is not None)

    return prize_collect(problem, route, reoptimise)


def _route_from_tour(tour: np.ndarray) -> np.ndarray:
    """Hotspot route from a closed tour over nodes 0 (depot) .. n."""
    tour = np.asarray(tour, dtype=np.int64)
    return np.roll(tour, -int(np.flatnonzero(tour == 0)[0]))[1:] - 1


# ------------------------------------------------------------------------------------------ OR-Tools
def ortools_search_parameters(time_limit_s: float):
    """OR-Tools routing's search: cheapest arc first, then guided local search for ``time_limit_s``."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    params.time_limit.FromMilliseconds(max(1, int(time_limit_s * 1000)))
    return params


def solve_ortools(problem: Problem, seed: int = 0, *, time_limit_s: float = 1.0) -> np.ndarray:
    """OR-Tools routing with disjunction penalties and guided local search (time-limited)."""
    del seed                                                              # no seed in OR-Tools routing
    from ortools.constraint_solver import pywrapcp

    n = problem.n
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    d, origin = _nodes(problem)
    size = n + 2 if problem.start is not None else n + 1
    w = problem.weights
    arc = np.rint(w.alpha * d[:size, :size]).astype(np.int64)
    manager = pywrapcp.RoutingIndexManager(size, 1, [origin], [0])
    routing = pywrapcp.RoutingModel(manager)
    transit = routing.RegisterTransitMatrix(arc.tolist())
    routing.SetArcCostEvaluatorOfAllVehicles(transit)
    required = set() if problem.required is None else {int(i) for i in problem.required}
    for j in range(n):
        if j not in required:
            penalty = round(1000.0 * w.beta * problem.prize_mbps[j])
            routing.AddDisjunction([manager.NodeToIndex(j + 1)], penalty)
    if w.budget_s is not None:
        service = np.zeros(size)
        service[1: n + 1] = problem.service_s
        cs = np.ceil((d[:size, :size] / problem.speed_mps + service[:, None]) * 100.0).astype(np.int64)
        time_cb = routing.RegisterTransitMatrix(cs.tolist())
        routing.AddDimension(time_cb, 0, math.floor(w.budget_s * 100.0), True, "time")
    sol = routing.SolveWithParameters(ortools_search_parameters(time_limit_s))
    if sol is None:
        raise SolverError("ortools: no solution found (required hotspots over the budget?)")
    route = []
    index = sol.Value(routing.NextVar(routing.Start(0)))
    while not routing.IsEnd(index):
        route.append(manager.IndexToNode(index) - 1)
        index = sol.Value(routing.NextVar(index))
    return np.array(route, dtype=np.int64)


# --------------------------------------------------------------------------------------------- elkai
def solve_elkai(problem: Problem, seed: int = 0, *, runs: int = 1) -> np.ndarray:
    """LKH-3 (elkai) on the TSP over every hotspot, then the prize-collecting step."""
    del seed                                                              # LKH's own fixed seed
    import elkai

    n = problem.n
    has_start = problem.start is not None
    if n < 3:
        from uavai.routing.solvers.exact import solve_exact
        return solve_exact(problem)
    d = extended_dist_m(problem)
    unit = max(0.01, float(d.max()) / 1e6)       # centimetres; coarser for huge areas (LKH: int costs)
    m = np.rint(d[: n + 1, : n + 1] / unit).astype(np.int64)
    if has_start:
        # node 0 = start on the way out and the depot on the way back: an asymmetric TSP whose
        # closed tours are exactly the open paths start -> ... -> depot
        m[0, 1:] = np.rint(d[n + 1, 1: n + 1] / unit)
    tour = np.array(elkai.DistanceMatrix(m.tolist()).solve_tsp(runs=int(runs))[:-1])
    tour = np.roll(tour, -int(np.flatnonzero(tour == 0)[0]))
    return _with_prize_step(problem, tour[1:] - 1)


# --------------------------------------------------------------------------------------------- PyVRP
def solve_pyvrp(problem: Problem, seed: int = 0, *, iterations: int | None = None) -> np.ndarray:
    """PyVRP prize collecting: optional clients with prize 1000 beta R_j, iteration stop, seed."""
    from pyvrp import Model
    from pyvrp.stop import MaxIterations

    n = problem.n
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    d, _ = _nodes(problem)
    w = problem.weights
    has_start = problem.start is not None
    required = np.zeros(n, dtype=bool)
    if problem.required is not None and len(problem.required):
        required[np.asarray(problem.required, dtype=np.int64)] = True
    model = Model()
    pts = problem.points
    locs = [model.add_location(float(pts[0, 0]), float(pts[0, 1]))]
    depot = model.add_depot(locs[0])
    start_depot = depot
    order = [0]
    if has_start:
        locs.append(model.add_location(float(problem.start[0]), float(problem.start[1])))
        start_depot = model.add_depot(locs[1])
        order.append(n + 1)
    for j in range(n):
        loc = model.add_location(float(pts[j + 1, 0]), float(pts[j + 1, 1]))
        locs.append(loc)
        model.add_client(loc, service_duration=math.ceil(problem.service_s[j] * 100.0),
                         prize=round(1000.0 * w.beta * problem.prize_mbps[j]),
                         required=bool(required[j]))
        order.append(j + 1)
    order = np.array(order)
    dist = np.rint(w.alpha * d[np.ix_(order, order)]).astype(np.int64)
    dur = np.ceil(d[np.ix_(order, order)] / problem.speed_mps * 100.0).astype(np.int64)
    for a, la in enumerate(locs):
        for b, lb in enumerate(locs):
            if a != b:
                model.add_edge(la, lb, distance=int(dist[a, b]), duration=int(dur[a, b]))
    shift = math.floor(w.budget_s * 100.0) if w.budget_s is not None else np.iinfo(np.int64).max
    model.add_vehicle_type(num_available=1, start_depot=start_depot, end_depot=depot, shift_duration=shift)
    iters = 2000 + 20 * n if iterations is None else int(iterations)
    res = model.solve(stop=MaxIterations(iters), seed=int(seed), display=False)
    if not res.best.is_feasible():
        raise SolverError("pyvrp: no feasible solution (required hotspots over the budget?)")
    routes = res.best.routes()
    if not routes:
        return np.zeros(0, dtype=np.int64)
    return np.array([a.idx for a in routes[0] if a.is_client()], dtype=np.int64)


# ------------------------------------------------------------------------------------------ fast-tsp
def solve_fast_tsp(problem: Problem, seed: int = 0, *, time_limit_s: float = 1.0) -> np.ndarray:
    """fast-tsp on 16-bit integer distances (time budget, not deterministic), then prize collecting."""
    del seed                                                              # fast-tsp has no seed
    import fast_tsp

    if problem.start is not None:
        raise SolverError("fast-tsp: open paths (Problem.start) are not supported: its 16-bit "
                          "distances leave no room to force the start edge; use ils or elkai")
    n = problem.n
    if n < 3:
        from uavai.routing.solvers.exact import solve_exact
        return solve_exact(problem)
    d = problem.dist_m
    scale = 65535.0 / max(float(d.max()), 1e-9) / 1.001
    m = np.floor(d * scale).astype(np.int64)
    tour = fast_tsp.find_tour(m.tolist(), duration_seconds=float(time_limit_s))
    return _with_prize_step(problem, _route_from_tour(np.array(tour)))
