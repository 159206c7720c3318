"""Routing: the TSPWP (paper eq. 2) for one UAV and for a fleet, and their solvers.

Import from here (names load on first use, so ``import uavai.routing`` stays fast)::

    from uavai.routing import Problem, solve, validate_route
    from uavai.routing import FleetProblem, solve_fleet

The packages, by problem, each importing only from those above it in this list:

- :mod:`.problem`: the TSPWP - the problem, route validator, objective and metrics;
- :mod:`.kernels`: what every problem shares, on arrays only - tours as arrays, candidate lists, the
  LK step, the iterated local search, Held-Karp;
- :mod:`.tsp`: the tour of a route (re-ordering its hotspots) and the rules of its search;
- :mod:`.prize`: prize collecting - which hotspots a route visits (never imports :mod:`.tsp`);
- :mod:`.fleet`: K UAVs - the fleet problem, its least-makespan search and exact DP (never imports
  :mod:`.tsp` or :mod:`.prize`);
- :mod:`.solvers`: the top, composing them - the solver registries (:func:`solve`,
  :func:`solve_fleet`), the TSPWP heuristics (a tour, then the prize step), the exact solver, the fleet's
  per-UAV prize step and the optional reference solvers.
"""

from __future__ import annotations

from uavai._lazy import lazy_names

#: public name -> module that defines it
_EXPORTS: dict[str, str] = {
    "EnergyModel": "uavai.routing.problem",
    "Problem": "uavai.routing.problem",
    "RouteMetrics": "uavai.routing.problem",
    "objective": "uavai.routing.problem",
    "route_energy_j": "uavai.routing.problem",
    "route_length_m": "uavai.routing.problem",
    "route_metrics": "uavai.routing.problem",
    "validate_route": "uavai.routing.problem",
    "within_budget": "uavai.routing.problem",
    "Solution": "uavai.routing.solvers.registry",
    "SolverSpec": "uavai.routing.solvers.registry",
    "available_solvers": "uavai.routing.solvers.registry",
    "register": "uavai.routing.solvers.registry",
    "solve": "uavai.routing.solvers.registry",
    "warm_up": "uavai.routing.solvers.registry",
    "FleetMetrics": "uavai.routing.fleet.problem",
    "FleetProblem": "uavai.routing.fleet.problem",
    "fleet_metrics": "uavai.routing.fleet.problem",
    "route_times_s": "uavai.routing.fleet.problem",
    "validate_routes": "uavai.routing.fleet.problem",
    "improve_fleet": "uavai.routing.fleet.search",
    "FleetSolution": "uavai.routing.solvers.fleet",
    "FleetSolverSpec": "uavai.routing.solvers.fleet",
    "fleet_solvers": "uavai.routing.solvers.fleet",
    "prize_step": "uavai.routing.solvers.fleet",
    "register_fleet": "uavai.routing.solvers.fleet",
    "solve_fleet": "uavai.routing.solvers.fleet",
    "prize_collect": "uavai.routing.prize.step",
    "improve_path": "uavai.routing.kernels.local_search",
    "improve_tour": "uavai.routing.kernels.local_search",
    "nearest_neighbour_tour": "uavai.routing.kernels.local_search",
    "optimise_points": "uavai.routing.kernels.local_search",
    "tour_length": "uavai.routing.kernels.local_search",
    "tour_length_xy": "uavai.routing.kernels.local_search",
}

__all__ = list(_EXPORTS)


__getattr__, __dir__ = lazy_names(__name__, _EXPORTS, globals(), __all__)
