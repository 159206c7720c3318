"""The travelling salesman problem with profits (paper eq. 2; docs/model.md §2), its routes and their metrics.

A *route* is a 1-D integer array of hotspot indices (0..N-1) in visit order; the depot is implied at
both ends and never appears in it. Hotspots not in the route are *skipped*. Every route is checked
by :func:`validate_route` before it is scored.

With ``Problem.start`` set (online replanning from where the UAV is), a route is the OPEN path
start -> route -> depot instead: its length counts the leg from the start to the first hotspot (or,
for an empty route, straight back to the depot) and never a leg from the depot.

With ``Problem.airspace`` set (a city with no-fly zones, :mod:`uavai.network.airspace`), every
distance is the shortest flight around the zones instead of the straight line: :attr:`Problem.dist_m`
and :attr:`Problem.start_dist_m` come from its table of flights, and the solvers plan on that matrix.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from uavai.errors import RouteError, SolverError
from uavai.network.airspace import Airspace, Flights, scenario_airspace
from uavai.network.energy import energy_per_metre_j, hover_power_w, usable_j
from uavai.network.scenario import Scenario
from uavai.params import MAX_DENSE_HOTSPOTS, MAX_ROUTED_HOTSPOTS, TSPWPParams


@dataclass(frozen=True)
class EnergyModel:
    """The energy of a route (docs/energy.md): joules per metre flown at the UAV's speed (P(v) / v),
    the hover power (W) while serving, and ``budget_j``, what a route may spend (the battery less its
    reserve; None: no battery)."""

    j_per_m: float
    hover_w: float
    budget_j: float | None = None

    @classmethod
    def of(cls, uav) -> EnergyModel:
        """The model of a :class:`~uavai.params.UAVParams` (its speed, airframe and battery)."""
        return cls(energy_per_metre_j(uav), hover_power_w(uav), usable_j(uav))


@dataclass(frozen=True, eq=False)
class Problem:
    """A TSPWP instance: depot, hotspot centres (m), prizes R_n (Mbit/s), service times (s).

    ``required`` marks hotspots that every route must visit (none by default). ``start`` (x, y) in
    metres, default None (= the depot, a closed tour), is where the route begins: the route is then the
    open path start -> route -> depot. ``airspace`` (default None: straight lines): the no-fly
    obstacles that every flight goes around (:class:`uavai.network.airspace.Airspace`); the distances
    are then its shortest flights (:attr:`flights`), at most ``MAX_FLIGHT_POINTS`` nodes.
    """

    depot: np.ndarray
    centres: np.ndarray
    prize_mbps: np.ndarray
    service_s: np.ndarray
    speed_mps: float = 10.0
    weights: TSPWPParams = field(default_factory=TSPWPParams)
    required: np.ndarray | None = None
    start: np.ndarray | None = None
    energy: EnergyModel | None = None
    airspace: Airspace | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "depot", np.asarray(self.depot, dtype=float).reshape(2))
        object.__setattr__(self, "centres", np.asarray(self.centres, dtype=float).reshape(-1, 2))
        object.__setattr__(self, "prize_mbps", np.asarray(self.prize_mbps, dtype=float))
        object.__setattr__(self, "service_s", np.asarray(self.service_s, dtype=float))
        n = len(self.centres)
        if self.prize_mbps.shape != (n,) or self.service_s.shape != (n,):
            raise RouteError(f"problem: prize and service arrays must have shape ({n},)")
        if n > MAX_ROUTED_HOTSPOTS:        # run time of the search from the coordinates (docs/limits.md)
            raise RouteError(f"problem: {n:,} hotspots; routes are planned over at most"
                             f" {MAX_ROUTED_HOTSPOTS:,} (docs/limits.md)")
        if self.start is not None:
            start = np.asarray(self.start, dtype=float).reshape(-1)
            if start.shape != (2,) or not np.isfinite(start).all():
                raise RouteError(f"problem: start must be a finite (x, y) pair, got {self.start!r}")
            object.__setattr__(self, "start", start)

    @classmethod
    def from_scenario(cls, scenario: Scenario, weights: TSPWPParams | None = None) -> Problem:
        """The scenario's TSPWP; on a city map with blocking polygons (no-fly zones, buildings taller
        than the flight altitude) its distances are the flights around them."""
        return cls(scenario.depot, scenario.centres, scenario.sum_rate_mbps, scenario.service_s,
                   scenario.uav.speed_mps, weights or TSPWPParams(), energy=EnergyModel.of(scenario.uav),
                   airspace=scenario_airspace(scenario))

    @cached_property
    def flights(self) -> Flights | None:
        """The shortest flights between :attr:`points` around :attr:`airspace` (None without one)."""
        if self.airspace is None:
            return None
        return self.airspace.flights(self.points)

    def energy_view(self) -> Problem | None:
        """Under a battery (``energy.budget_j``): the same problem in joules, for every solver as it is:
        speed 1 / (J per metre), service "times" hover_w * tau_n (J), budget_s = budget_j. Its
        completion "time" of a route is the route's energy, so the time-budgeted search plans under
        the battery unchanged (docs/energy.md). None without a battery. A completion-time budget
        together with a battery is refused (one SolverError): one search holds one budget."""
        e = self.energy
        if e is None or e.budget_j is None:
            return None
        if self.weights.budget_s is not None:
            raise SolverError("a completion-time budget and a battery together: plan under one of them"
                              " (docs/energy.md)")
        return Problem(self.depot, self.centres, self.prize_mbps, self.service_s * e.hover_w,
                       1.0 / e.j_per_m, replace(self.weights, budget_s=float(e.budget_j)), self.required,
                       self.start, airspace=self.airspace)

    @property
    def n(self) -> int:
        return len(self.centres)

    @cached_property
    def points(self) -> np.ndarray:
        """(N + 1, 2): the depot at row 0, then the hotspots."""
        return np.vstack([self.depot[None, :], self.centres])

    @cached_property
    def dist_m(self) -> np.ndarray:
        """(N + 1, N + 1) Euclidean distances c_ij in metres; node 0 is the depot. Refused (RouteError)
        above ``params.MAX_DENSE_HOTSPOTS`` hotspots: 800 MB at N = 10,000 (docs/limits.md)."""
        check_dense(self.n)
        if self.flights is not None:
            return self.flights.matrix
        diff = self.points[:, None, :] - self.points[None, :, :]
        return np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))

    @cached_property
    def start_dist_m(self) -> np.ndarray | None:
        """(N + 1,) distances from ``start`` to every node (node 0 = the depot); None without a start."""
        if self.start is None:
            return None
        if self.flights is not None:
            return self.flights.from_point(self.start)
        diff = self.points - self.start[None, :]
        return np.sqrt(np.einsum("ij,ij->i", diff, diff))

    def length_m(self, route: np.ndarray) -> float:
        """Flight distance of ``route``: closed depot tour, or the open path from ``start``.

        Computed from the points (the same values as :func:`route_length_m` on :attr:`dist_m`),
        so that scoring a route never builds the (N + 1)^2 matrix.
        """
        route = np.asarray(route, dtype=np.int64)
        if self.airspace is not None:                # around the zones: the table of flights
            return route_length_m(self.dist_m, route, self.start_dist_m)
        k = len(route)
        if k == 0:
            return 0.0 if self.start is None else _legs(np.vstack([self.start, self.depot]))[0]
        pts = np.empty((k + 2, 2))          # (origin, the route, depot), filled without np.vstack
        pts[0] = self.depot if self.start is None else self.start
        pts[1:-1] = self.centres[route]
        pts[-1] = self.depot
        legs = _legs(pts)
        if self.start is None:
            return float(legs.sum())
        return float(legs[0] + legs[1:].sum())


def check_dense(n: int, what: str = "the distance matrix") -> None:
    """RouteError when ``n`` hotspots exceed :data:`uavai.params.MAX_DENSE_HOTSPOTS` for a dense
    (N + 1)^2 table (``what`` names who needs it)."""
    if n > MAX_DENSE_HOTSPOTS:
        raise RouteError(f"{what}: {n:,} hotspots; a dense (N + 1)^2 distance matrix is built for at most"
                         f" {MAX_DENSE_HOTSPOTS:,} (docs/limits.md; the single-UAV ils solver works from"
                         f" the coordinates up to {MAX_ROUTED_HOTSPOTS:,})")


def is_table(pts: np.ndarray) -> bool:
    """Whether a node array of the kernels is a table of distances (:func:`extended_table`), not points."""
    return pts.shape[1] != 2


def take_nodes(pts: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """The node array of the nodes ``nodes`` (points, or the sub-table with its spare column)."""
    if not is_table(pts):
        return pts[nodes]
    m = len(nodes)
    t = np.zeros((m, m + 1))
    t[:, :m] = pts[np.ix_(nodes, nodes)]
    return t


def _legs(pts: np.ndarray) -> np.ndarray:
    """Lengths of the legs of the polyline ``pts`` (as the entries of :attr:`Problem.dist_m`)."""
    diff = pts[:-1] - pts[1:]
    return np.sqrt(np.einsum("ij,ij->i", diff, diff))


def validate_route(route: Sequence[int] | np.ndarray, n: int,
                   required: Sequence[int] | np.ndarray | None = None) -> np.ndarray:
    """Check a route and return it as an int64 array.

    Valid: integer hotspot indices in [0, n), no repeats, every ``required`` index present. The
    depot is implied at both ends and must not appear.
    """
    arr = np.asarray(route)
    if arr.size == 0:
        arr = np.zeros(0, dtype=np.int64)
    if arr.ndim != 1:
        raise RouteError(f"route: expected a 1-D sequence of hotspot indices, got shape {arr.shape}")
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        raise RouteError(f"route: expected integer hotspot indices, got dtype {arr.dtype}")
    arr = arr.astype(np.int64)
    bad = arr[(arr < 0) | (arr >= n)]
    if bad.size:
        raise RouteError(f"route: hotspot index {int(bad[0])} outside 0..{n - 1}")
    counts = np.bincount(arr, minlength=n)
    if arr.size and counts.max() > 1:
        raise RouteError(f"route: hotspot index {int(np.flatnonzero(counts > 1)[0])} visited twice")
    if required is not None:
        missing = not_in(n, arr, required)
        if missing.size:
            raise RouteError(f"route: required hotspot index {int(missing[0])} not visited")
    return arr


def not_in(n: int, have: np.ndarray, want: np.ndarray | None = None) -> np.ndarray:
    """Sorted distinct indices of ``want`` (default: every index 0..n-1) that are not in ``have``, whose
    indices lie in 0..n-1: ``np.setdiff1d(want, have)`` without its ``np.unique``, whose first call
    imports ``numpy.ma`` (10 ms of a CLI call)."""
    mask = np.zeros(n, dtype=bool)
    outside = np.zeros(0, dtype=np.int64)
    if want is None:
        mask[:] = True
    else:
        w = np.asarray(want, dtype=np.int64).reshape(-1)
        inside = (w >= 0) & (w < n)
        mask[w[inside]] = True
        outside = w[~inside]
    mask[np.asarray(have, dtype=np.int64)] = False
    found = np.flatnonzero(mask).astype(np.int64)
    return np.union1d(found, outside) if outside.size else found


def route_length_m(dist_m: np.ndarray, route: np.ndarray, start_dist_m: np.ndarray | None = None) -> float:
    """Closed tour length depot -> route -> depot on a node distance matrix (node = index + 1).

    With ``start_dist_m`` ((N + 1,) distances from a start point to every node, see
    :attr:`Problem.start_dist_m`), the open path start -> route -> depot instead.
    """
    route = np.asarray(route, dtype=np.int64)
    if start_dist_m is not None:
        if len(route) == 0:
            return float(start_dist_m[0])
        nodes = np.concatenate([route + 1, [0]])
        return float(start_dist_m[nodes[0]] + dist_m[nodes[:-1], nodes[1:]].sum())
    if len(route) == 0:
        return 0.0
    nodes = np.concatenate([[0], route + 1, [0]])
    return float(dist_m[nodes[:-1], nodes[1:]].sum())


def objective(problem: Problem, route: np.ndarray) -> float:
    """Eq. 2: alpha * (km flown) - beta * (sum of R_j over visited hotspots, Mbit/s).

    km flown: the closed tour from the depot, or the open path from ``problem.start``.
    """
    w = problem.weights
    return (w.alpha * problem.length_m(route) / 1000.0
            - w.beta * float(problem.prize_mbps[route].sum()))


@dataclass(frozen=True)
class RouteMetrics:
    """What a route achieves (docs/model.md §6)."""

    distance_m: float
    completion_time_s: float
    sum_rate_mbps: float
    objective: float
    served: int
    energy_j: float | None = None


def route_energy_j(problem: Problem, route: np.ndarray) -> float | None:
    """Flight plus hover energy of ``route`` (J): j_per_m * length + hover_w * sum of tau_n; None when
    the problem has no energy model."""
    e = problem.energy
    if e is None:
        return None
    route = np.asarray(route, dtype=np.int64)
    return e.j_per_m * problem.length_m(route) + e.hover_w * float(problem.service_s[route].sum())


def route_metrics(problem: Problem, route: Sequence[int] | np.ndarray) -> RouteMetrics:
    """Distance, completion time (flight / v + service), total sum-rate and eq. 2 of a route."""
    r = validate_route(route, problem.n, problem.required)
    dist = problem.length_m(r)
    rate = float(problem.prize_mbps[r].sum())
    w = problem.weights
    return RouteMetrics(
        distance_m=dist,
        completion_time_s=dist / problem.speed_mps + float(problem.service_s[r].sum()),
        sum_rate_mbps=rate,
        objective=w.alpha * dist / 1000.0 - w.beta * rate,        # objective(problem, r), the same sums
        served=len(r),
        energy_j=route_energy_j(problem, r),
    )


def within_budget(problem: Problem, route: np.ndarray) -> bool:
    """True when the completion time fits its budget and the energy the battery (each when there is one)."""
    e = problem.energy
    if e is not None and e.budget_j is not None:
        if route_energy_j(problem, route) > e.budget_j * (1.0 + 1e-12) + 1e-9:
            return False
    budget = problem.weights.budget_s
    if budget is None:
        return True
    dist = problem.length_m(route)
    return dist / problem.speed_mps + float(problem.service_s[route].sum()) <= budget + 1e-9
