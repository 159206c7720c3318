"""Fleet TSPWP: exact against brute force, the heuristic, metrics and the registry."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from uavai.errors import RouteError, SolverError
from uavai.network.fleet import Fleet
from uavai.network.scenario import random_scenario
from uavai.params import TSPWPParams
from uavai.routing import (
    FleetProblem,
    Problem,
    fleet_metrics,
    improve_fleet,
    route_times_s,
    solve,
    solve_fleet,
    validate_routes,
)
from uavai.routing.fleet.exact import solve_fleet_exact
from uavai.routing.fleet.search import construct, default_fleet_kicks, default_fleet_stall


def _problem(n: int, k: int, seed: int, own_depots: bool = False) -> FleetProblem:
    rng = np.random.default_rng(seed)
    centres = rng.uniform(0, 2000, (n, 2))
    prize = rng.uniform(200, 400, n)          # every hotspot worth its detour
    service = rng.uniform(20, 400, n)
    depots = rng.uniform(0, 2000, (k, 2)) if own_depots else np.tile([[1000.0, 1000.0]], (k, 1))
    return FleetProblem(Problem(depots[0], centres, prize, service, 10.0), depots)


def _brute_force(fp: FleetProblem) -> tuple[float, float]:
    """Least (makespan, total distance) over every assignment and every order of each route."""
    n, k = fp.n, fp.k
    best_tour: dict[tuple[int, int], tuple[float, float]] = {}

    def tour(j: int, members: tuple[int, ...]) -> tuple[float, float]:
        key = (j, sum(1 << m for m in members))
        if key not in best_tour:
            p = fp.uav_problem(j)
            if not members:
                best_tour[key] = (0.0, 0.0)
            else:
                d = min(p.length_m(np.array(perm)) for perm in itertools.permutations(members))
                best_tour[key] = (d / p.speed_mps + float(p.service_s[list(members)].sum()), d)
        return best_tour[key]

    best = (np.inf, np.inf)
    for assign in itertools.product(range(k), repeat=n):
        parts = [tour(j, tuple(i for i in range(n) if assign[i] == j)) for j in range(k)]
        key = (max(t for t, _ in parts), sum(d for _, d in parts))
        if key[0] < best[0] - 1e-9 or (abs(key[0] - best[0]) <= 1e-9 and key[1] < best[1] - 1e-9):
            best = key
    return best


@pytest.mark.parametrize(("n", "k", "seed", "own"), [(5, 2, 0, False), (6, 3, 1, False), (7, 2, 2, True),
                                                     (6, 3, 3, True), (4, 3, 4, False), (7, 3, 5, False)])
def test_exact_matches_brute_force(n, k, seed, own):
    fp = _problem(n, k, seed, own)
    routes = solve_fleet_exact(fp)
    times = route_times_s(fp, routes)
    dist = sum(fp.uav_problem(j).length_m(r) for j, r in enumerate(routes))
    ms, d = _brute_force(fp)
    assert times.max() == pytest.approx(ms, rel=1e-9)
    assert dist == pytest.approx(d, rel=1e-9)
    assert sorted(np.concatenate(routes).tolist()) == list(range(n))


@pytest.mark.parametrize(("n", "k", "own"), [(10, 3, False), (10, 2, True), (9, 3, True)])
def test_heuristic_reaches_exact_on_small_cases(n, k, own):
    for seed in range(3):
        fp = _problem(n, k, 10 + seed, own)
        exact = solve_fleet(fp, "exact").metrics.makespan_s
        ils = solve_fleet(fp, "ils", seed=seed).metrics.makespan_s
        assert ils >= exact - 1e-6
        assert ils <= exact * 1.02
        assert solve_fleet(fp, "default").metrics.makespan_s == pytest.approx(exact)


def test_one_uav_is_the_single_uav_default():
    s = random_scenario(30, 4)
    fp = FleetProblem.from_scenario(s)
    single = solve(Problem.from_scenario(s), "default", seed=3)
    for name in ("default", "ils"):
        sol = solve_fleet(fp, name, seed=3)
        assert np.array_equal(sol.routes[0], single.route)
        assert sol.metrics.uavs[0] == single.metrics
        assert sol.metrics.makespan_s == single.metrics.completion_time_s


def test_metrics_per_uav_and_fleet():
    s = random_scenario(40, 2)
    fleet = Fleet.shared(s.depot, 3)
    fp = FleetProblem.from_scenario(s, fleet)
    sol = solve_fleet(fp, "ils", seed=0)
    m = fleet_metrics(fp, sol.routes)
    assert m.served == 40 and len(sol.skipped) == 0
    assert m.makespan_s == max(u.completion_time_s for u in m.uavs)
    assert m.completion_time_s == m.makespan_s
    assert m.distance_m == pytest.approx(sum(u.distance_m for u in m.uavs))
    assert m.sum_rate_mbps == pytest.approx(float(s.sum_rate_mbps.sum()))
    assert np.allclose(route_times_s(fp, sol.routes), [u.completion_time_s for u in m.uavs])
    # the heuristic is far better than one UAV doing everything
    assert m.makespan_s < 0.5 * solve(Problem.from_scenario(s)).metrics.completion_time_s


def test_heuristic_is_deterministic_and_never_worse_than_construction():
    fp = _problem(60, 4, 7)
    c, deps = fp.time_cost, np.arange(4)
    start = construct(c, deps, np.arange(4, 64))
    t0 = route_times_s(fp, [r - 4 for r in start]).max()
    a = improve_fleet(c, deps, start, kicks=50, seed=1)
    b = improve_fleet(c, deps, start, kicks=50, seed=1)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert route_times_s(fp, [r - 4 for r in a]).max() <= t0 + 1e-9
    assert sorted(np.concatenate(a).tolist()) == list(range(4, 64))


def test_stall_stops_the_kicks_and_grows_with_n_and_k():
    assert default_fleet_stall(50, 3) == 1500 and default_fleet_stall(100, 4) == 4000
    assert default_fleet_stall(50, 1) == 0 and default_fleet_kicks(50, 1) == 0
    assert default_fleet_kicks(50, 3) > default_fleet_stall(50, 3)
    fp = _problem(30, 3, 9)
    c, deps = fp.time_cost, np.arange(3)
    start = construct(c, deps, np.arange(3, 33))
    a = improve_fleet(c, deps, start, kicks=100_000, stall=40, seed=2)       # stops long before the cap
    b = improve_fleet(c, deps, start, kicks=100_000, stall=40, seed=2)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    t0 = route_times_s(fp, [r - 3 for r in start]).max()
    assert route_times_s(fp, [r - 3 for r in a]).max() <= t0 + 1e-9
    with pytest.raises(SolverError, match="stall"):
        solve_fleet(fp, "ils", stall=-1)


def test_own_depots_routes_start_at_their_depot():
    fp = _problem(30, 3, 8, own_depots=True)
    sol = solve_fleet(fp, "ils", seed=0)
    for j, r in enumerate(sol.routes):
        assert sol.metrics.uavs[j].distance_m == pytest.approx(fp.uav_problem(j).length_m(r))


def test_budget_per_uav_drops_hotspots():
    fp = _problem(20, 2, 9)
    free = solve_fleet(fp, "ils").metrics.makespan_s
    tight = FleetProblem(Problem(fp.problem.depot, fp.problem.centres, fp.problem.prize_mbps,
                                 fp.problem.service_s, 10.0, TSPWPParams(budget_s=0.7 * free)), fp.depots)
    sol = solve_fleet(tight, "ils")
    assert sol.metrics.makespan_s <= 0.7 * free + 1e-9
    assert len(sol.skipped) > 0


def test_validation_and_errors():
    with pytest.raises(RouteError, match="in the routes of UAV 0 and UAV 1"):
        validate_routes([[0, 1], [1]], 3, 2)
    with pytest.raises(RouteError, match="expected 2 routes"):
        validate_routes([[0, 1]], 3, 2)
    with pytest.raises(RouteError, match="UAV 1: route: hotspot index 5"):
        validate_routes([[0], [5]], 3, 2)
    fp = _problem(12, 2, 0)
    with pytest.raises(SolverError, match="at most 10 hotspots"):
        solve_fleet(fp, "exact")
    with pytest.raises(SolverError, match="unknown fleet solver"):
        solve_fleet(fp, "nope")
    with pytest.raises(SolverError, match="unknown option"):
        solve_fleet(fp, "ils", budget=3)
    empty = FleetProblem(Problem([0, 0], np.zeros((0, 2)), np.zeros(0), np.zeros(0)), np.zeros((2, 2)))
    assert [len(r) for r in solve_fleet(empty).routes] == [0, 0]


@pytest.mark.parametrize("name", ["ortools", "pyvrp"])
def test_references_serve_every_hotspot(name):
    pytest.importorskip(name)
    fp = _problem(12, 3, 1)
    opts = {"time_limit_s": 0.5} if name == "ortools" else {"time_limit_s": 1.0, "steps": 2}
    sol = solve_fleet(fp, name, **opts)
    assert sorted(np.concatenate(sol.routes).tolist()) == list(range(12))
    assert sol.metrics.makespan_s >= solve_fleet(fp, "ils").metrics.makespan_s * (1 - 0.2)


def test_remembered_route_orders_are_the_searched_ones() -> None:
    """The fleet local search's memory of improved routes gives the orders the search gives."""
    from uavai.routing.fleet import search as fleet_search

    rng = np.random.default_rng(5)
    pts = rng.uniform(0, 2000, (40, 2))
    c = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1)) / 10.0
    deps = np.array([0, 1, 2], dtype=np.int64)
    memo: dict = {}
    for _ in range(3):                      # the same routes again: from the memory the second time
        rt = np.zeros((3, 37), dtype=np.int64)
        ln = np.array([12, 13, 12])
        order = rng.permutation(np.arange(3, 40))
        rt[0, :12], rt[1, :13], rt[2, :12] = order[:12], order[12:25], order[25:]
        for _ in range(2):
            fresh = [rt.copy(), ln.copy(), np.zeros(3)]
            fleet_search._intra(c, deps, *fresh, np.ones(3, dtype=np.bool_))
            kept = [rt.copy(), ln.copy(), np.zeros(3)]
            fleet_search._intra(c, deps, *kept, np.ones(3, dtype=np.bool_), memo)
            assert np.array_equal(fresh[0], kept[0]) and np.array_equal(fresh[2], kept[2])
    assert len(memo) == 9



def test_pairs_without_a_move_skipped_give_the_same_routes(monkeypatch) -> None:
    """The inter-route search skips a pair of routes it met before without an improving move: the
    routes are those of the search that scans every pair every time."""
    from uavai.routing.fleet import search as fleet_search

    rng = np.random.default_rng(7)
    pts = rng.uniform(0, 2000, (45, 2))
    c = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1)) / 10.0
    deps = np.array([0, 1, 2], dtype=np.int64)
    start = construct(c, deps, np.arange(3, 45))
    remembered = fleet_search.improve_fleet(c, deps, start, kicks=150, seed=3)
    monkeypatch.setattr(fleet_search._Scratch, "MAX_QUIET", 0)         # nothing remembered
    scanned = fleet_search.improve_fleet(c, deps, start, kicks=150, seed=3)
    assert all(np.array_equal(a, b) for a, b in zip(remembered, scanned, strict=True))
