"""TSPWP optimizers behind one interface (docs/model.md §2).

``solve(problem, solver, seed=...)`` runs a registered solver, validates its route with the one
route validator, and returns a :class:`Solution`. Solvers are functions
``(problem, seed, **options) -> route``; register new ones with :func:`register`.
"""

from __future__ import annotations

import inspect
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uavai.errors import SolverError
from uavai.jit import interpreting
from uavai.params import MAX_DENSE_HOTSPOTS, MAX_ROUTED_HOTSPOTS, TSPWPParams
from uavai.routing.problem import Problem, RouteMetrics, not_in, route_metrics, validate_route, within_budget
from uavai.routing.solvers import references as _refs
from uavai.routing.solvers.exact import MAX_EXACT, solve_exact
from uavai.routing.solvers.heuristics import solve_ils, solve_two_opt

SolverFn = Callable[..., np.ndarray]


@dataclass(frozen=True)
class SolverSpec:
    """A registered solver: its function, a one-line description, whether it can run here."""

    name: str
    fn: SolverFn
    description: str
    available: Callable[[], bool] = field(default=lambda: True)
    max_n: int | None = None
    requires: str | None = None
    jit: bool = False
    dense: bool = False

    @property
    def time_limit(self) -> bool:
        """Whether the solver takes a ``time_limit_s`` option (``uavai solve --time-limit``)."""
        return "time_limit_s" in inspect.signature(self.fn).parameters


_REGISTRY: dict[str, SolverSpec] = {}


def register(name: str, fn: SolverFn, description: str, *,
             available: Callable[[], bool] | None = None, max_n: int | None = None,
             requires: str | None = None, jit: bool = False, dense: bool = False) -> None:
    """Add a solver to the registry under ``name``; ``requires`` names the package it needs, ``jit``
    says that it runs uavai's numba kernels (loaded by :func:`warm_up` before it is timed), ``dense``
    that it needs the (N + 1)^2 distance matrix (then at most ``params.MAX_DENSE_HOTSPOTS`` hotspots)."""
    if dense:
        max_n = MAX_DENSE_HOTSPOTS if max_n is None else min(max_n, MAX_DENSE_HOTSPOTS)
    _REGISTRY[name] = SolverSpec(name, fn, description, available or (lambda: True), max_n, requires, jit,
                                 dense)


_warm: set[str] = set()


def _tiny(n: int, start: bool = False, budget_s: float | None = None) -> Problem:
    rng = np.random.default_rng(0)
    return Problem(np.full(2, 500.0), rng.uniform(0, 1000, (n, 2)), np.full(n, 50.0), np.ones(n),
                   weights=TSPWPParams(budget_s=budget_s), start=np.array([10.0, 10.0]) if start else None)


def _warm_exact() -> None:
    solve_exact(_tiny(3), 0)


def _warm_ils() -> None:
    for start in (False, True):                 # closed tour and open path (the same kernels)
        solve_ils(_tiny(MAX_EXACT + 4, start), 0, kicks=2)


def _warm_prize() -> None:
    solve_ils(_tiny(MAX_EXACT + 4, budget_s=150.0), 0, kicks=2)   # a budget that binds: the prize search


def _warm_alpha() -> None:
    solve_ils(_tiny(MAX_EXACT + 4), 0, kicks=2, candidates="alpha")    # the alpha-nearness kernels


def _warm_two_opt() -> None:
    for start in (False, True):
        solve_two_opt(_tiny(MAX_EXACT + 4, start), 0)


#: The numba kernels of each built-in solver, loaded by :func:`warm_up` on a tiny instance.
_WARMERS: dict[str, Callable[[], None]] = {"exact": _warm_exact, "ils": _warm_ils, "prize": _warm_prize,
                                           "two-opt": _warm_two_opt, "alpha": _warm_alpha}


def kernels_of(solver: str, n: int | None = None, budget: bool = False) -> tuple[str, ...]:
    """Which kernel sets ``solver`` runs on ``n`` hotspots (None: any number), with a completion-time
    budget or without: ``default`` is exact up to 12, else ils; ils under a budget also runs the
    compiled prize search; a solver registered with ``jit=True`` by a user: ils and two-opt."""
    if solver == "default":
        sets = ("exact", "ils") if n is None else ("exact",) if n <= MAX_EXACT else ("ils",)
    elif solver in _WARMERS and solver not in ("prize", "alpha"):
        sets = (solver,)
    else:
        spec = _REGISTRY.get(solver)
        sets = ("ils", "two-opt") if spec is not None and spec.jit else ()
    return (*sets, "prize") if budget and "ils" in sets else sets


def warm_up(solver: str | None = None, n: int | None = None, budget: bool = False,
            candidates: str | None = None) -> None:
    """Load the numba kernels that ``solver`` runs on ``n`` hotspots (under a budget or not), once per
    process (from numba's on-disk cache, or by compiling them), on a tiny instance, so that no
    solver's timed run includes this one-off cost (a first solve took about 930 ms for a 9 ms plan).
    Only those kernels: an exact solve never loads the local search's, a solve without a budget not
    the prize search's. ``solver=None``: the ``ils`` and ``two-opt`` kernels. Nothing to load when the
    kernels run in the interpreter (:func:`uavai.jit.interpreting`)."""
    if interpreting():
        return
    names = ("ils", "two-opt") if solver is None else kernels_of(solver, n, budget)
    if candidates == "alpha" and "ils" in names:
        names = (*names, "alpha")             # ils's option: the alpha-nearness candidate kernels too
    for name in names:
        if name not in _warm:
            _WARMERS[name]()
            _warm.add(name)


def solvers() -> dict[str, SolverSpec]:
    """Every registered solver, available here or not."""
    return dict(_REGISTRY)


def available_solvers() -> list[str]:
    return [name for name, spec in _REGISTRY.items() if spec.available()]


@dataclass(frozen=True, eq=False)
class Solution:
    route: np.ndarray
    metrics: RouteMetrics
    solver: str
    time_s: float
    n_hotspots: int

    @property
    def skipped(self) -> np.ndarray:
        """Hotspot indices the route does not visit."""
        return not_in(self.n_hotspots, self.route)


def checked_spec(registry: dict[str, Any], kind: str, solver: str, subject: Any, seed: int,
                 options: dict[str, Any]) -> Any:
    """The spec of ``solver`` in ``registry`` (of a ``kind``: "solver", "fleet solver"), checked: an
    unknown name, a solver whose package is missing or an option it does not take is one SolverError."""
    spec = registry.get(solver)
    if spec is None:
        raise SolverError(f"unknown {kind} {solver!r}; expected one of {', '.join(registry)}")
    if not spec.available():
        needs = f" (needs the {spec.requires} package)" if spec.requires else ""
        raise SolverError(f"{kind} {solver!r} is not installed{needs}: pip install 'uavai[solvers]'")
    try:
        inspect.signature(spec.fn).bind(subject, seed, **options)
    except TypeError:
        params = [p for p in inspect.signature(spec.fn).parameters.values()
                  if p.kind is p.KEYWORD_ONLY]
        allowed = ", ".join(p.name for p in params) or "none"
        raise SolverError(f"{kind} {solver!r}: unknown option(s) {', '.join(sorted(options))}; "
                          f"expected: {allowed}") from None
    return spec


def solve(problem: Problem, solver: str = "default", *, seed: int = 0, **options) -> Solution:
    """Solve ``problem`` with the named solver; the route is validated and checked for the budget."""
    spec = checked_spec(_REGISTRY, "solver", solver, problem, seed, options)
    if spec.max_n is not None and problem.n > spec.max_n:
        why = (f" (it needs the dense (N + 1)^2 distance matrix; ils works from the coordinates up to"
               f" {MAX_ROUTED_HOTSPOTS:,})" if spec.dense and spec.max_n == MAX_DENSE_HOTSPOTS else "")
        raise SolverError(f"solver {solver!r}: at most {spec.max_n:,} hotspots, got {problem.n:,}{why}")
    run = problem.energy_view() or problem        # under a battery: the same search, in joules
    if spec.jit:
        # one-off kernel loading is never part of the solver's time
        warm_up(solver, problem.n, run.weights.budget_s is not None, options.get("candidates"))
    start = time.perf_counter()
    route = spec.fn(run, seed, **options)
    elapsed = time.perf_counter() - start
    route = validate_route(route, problem.n, problem.required)
    if not within_budget(problem, route):
        raise SolverError(f"solver {solver!r} returned a route over the budget")
    return Solution(route, route_metrics(problem, route), solver, elapsed, problem.n)


def _solve_default(problem: Problem, seed: int = 0, *, kicks: int | None = None,
                   time_limit_s: float | None = None) -> np.ndarray:
    """Exact below its size limit, else ``ils`` (options go to ``ils``; docs/optimizer.md says why)."""
    if problem.n <= MAX_EXACT:
        return solve_exact(problem, seed)
    return solve_ils(problem, seed, kicks=kicks, time_limit_s=time_limit_s)


register("exact", solve_exact, "Held-Karp dynamic programming, prize collecting (N <= 12)",
         max_n=MAX_EXACT, jit=True)
register("default", _solve_default, "exact up to 12 hotspots, else iterated local search (ils)", jit=True)
register("two-opt", solve_two_opt, "the paper's optimizer: nearest neighbour + 2-opt, prize collecting",
         jit=True, dense=True)
register("ils", solve_ils, "2-opt + Or-opt with neighbour lists, double-bridge kicks, prize collecting",
         jit=True)
register("ortools", _refs.solve_ortools, "OR-Tools routing, disjunction penalties, guided local search "
         "(time limit)", available=lambda: _refs.has_module("ortools"), requires="ortools", dense=True)
register("elkai", _refs.solve_elkai, "LKH-3 via elkai (non-commercial licence), then prize collecting",
         available=lambda: _refs.has_module("elkai"), requires="elkai", dense=True)
register("pyvrp", _refs.solve_pyvrp, "PyVRP native prize collecting, iteration stop",
         available=lambda: _refs.has_module("pyvrp"), requires="pyvrp", dense=True)
register("fast-tsp", _refs.solve_fast_tsp, "fast-tsp (16-bit distances, time budget, not deterministic), "
         "then prize collecting", available=lambda: _refs.has_module("fast_tsp"), requires="fast-tsp",
         dense=True)
