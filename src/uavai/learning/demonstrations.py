"""Demonstrations: training examples solved offline by the TSPWP optimizer (paper §3.1; docs/model.md §3).

The training set D holds M examples; each is ``hotspots`` (5) hotspots drawn from the training map
with their users drawn anew, solved by ``uavai.routing.solvers.registry.solve(problem, solver)`` (the
demonstrator: ``"exact"`` by default, or the paper's ``"two-opt"``). The solution's
visit sequence is a *word* (hotspot ids, depot excluded; the depot is the letter ``"depot"`` at both
ends when the world model builds its matrices).

Canonical orientation: a reversed tour has the same cost, so every word is stored in the orientation
whose first hotspot has a smaller training-map index than its last one (``h003 ... h017``, never
``h017 ... h003``); the per-event data (rates, service times) follow the word.

Fleet demonstrations (``uavs`` K > 1; docs/fleet.md): each example is ``hotspots`` (default 5 per UAV)
hotspots of the training map flown by K UAVs from the depot, solved by the fleet optimizer
(:func:`uavai.routing.solvers.fleet.solve_fleet`, ``default``: least makespan, then each UAV's prize
step); every UAV's route is one word (a row of the arrays below; a UAV left without hotspots writes
no word), so the world model learns from them with the same functions as from single-UAV words.

City demonstrations (``zones``, docs/airspace.md): the training map with no-fly zones; every example
is solved on the flights around them, so its words carry the detours (the world model then learns
each generalized letter's real flight time, :func:`uavai.learning.world_model.learn_world_model`).

Determinism: the examples are cut into chunks of :data:`CHUNK` examples; chunk ``c`` draws from the
``c``-th child of ``SeedSequence(seed)``. Chunks are solved in a process pool and put back in order,
so the result is the same for any number of workers.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uavai.errors import ModelFileError, ParameterError
from uavai.network.fleet import MAX_UAVS
from uavai.params import (
    MAX_EXAMPLES,
    MAX_WORKERS,
    ChannelParams,
    ScenarioParams,
    TSPWPParams,
    UAVParams,
    check_int,
)

#: Examples per chunk (one seed each). Part of the cache key: changing it changes the examples.
CHUNK = 250
DEMO_KIND = "demonstrations"


@dataclass(frozen=True, eq=False)
class Demonstrations:
    """The solved training set.

    ``words[m]``: hotspot ids of example m in visit order (canonical orientation, depot excluded).
    Per example m and position t of its word (padded with -1 / 0 after the word's end):
    ``routes[m, t]`` the training-map index of the t-th visited hotspot, ``rate_mbps[m, t]`` its
    sum-rate R (eq. 1) and ``service_s[m, t]`` its service time tau. ``active[m]`` are the training-map
    indices of the example's hotspots (a hotspot the optimizer dropped is active but not in the word).
    """

    words: list[tuple[str, ...]]
    routes: np.ndarray
    rate_mbps: np.ndarray
    service_s: np.ndarray
    active: np.ndarray
    map_ids: tuple[str, ...]
    map_centres: np.ndarray
    seed: int
    hotspots: int
    scenario: ScenarioParams = field(default_factory=ScenarioParams)
    uav: UAVParams = field(default_factory=UAVParams)
    channel: ChannelParams = field(default_factory=ChannelParams)
    weights: TSPWPParams = field(default_factory=TSPWPParams)
    training_map: dict[str, Any] | None = None    # None: the paper's training map
    solver: str = "exact"                          # the demonstrator
    uavs: int = 1                                  # K > 1: fleet examples, one row per UAV's word
    examples: int | None = None                    # examples drawn (None: one word each, = m)
    zones: tuple = ()                              # no-fly zones of the map (uavai.network.city.Zone)

    @property
    def m(self) -> int:
        return len(self.words)

    @property
    def lengths(self) -> np.ndarray:
        return (self.routes >= 0).sum(axis=1)

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {"routes": self.routes, "rate_mbps": self.rate_mbps, "service_s": self.service_s,
                "active": self.active, "map_ids": np.array(self.map_ids, dtype=str),
                "map_centres": self.map_centres}

    def meta(self) -> dict[str, Any]:
        return _key_dict(self.examples or self.m, self.seed, self.hotspots, self.scenario, self.uav,
                         self.channel, self.weights, self.training_map, self.solver, self.uavs, self.zones)

    def flight_m(self) -> np.ndarray | None:
        """(L, L) flight distances (m) between the letters (the depot, then the map's hotspots) around
        the zones that block the UAV; None without zones (straight lines)."""
        polys = [z.polygon for z in self.zones if z.blocks(self.uav.altitude_m)]
        if not polys:
            return None
        from uavai.network.airspace import airspace_of

        depot = np.array([[self.scenario.depot_x, self.scenario.depot_y]])
        return airspace_of(polys).flights(np.vstack([depot, self.map_centres])).matrix

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> Demonstrations:
        ids = tuple(str(h) for h in arrays["map_ids"])
        routes = np.asarray(arrays["routes"], dtype=np.int64)
        words = [tuple(ids[i] for i in row if i >= 0) for row in routes]
        uavs = int(meta.get("uavs", 1))
        from uavai.network.city import Zone

        zones = tuple(Zone(np.asarray(z["polygon"], dtype=float), z.get("ceiling_m"), z.get("id"))
                      for z in meta.get("zones", ()))
        return cls(words, routes, np.asarray(arrays["rate_mbps"], dtype=float),
                   np.asarray(arrays["service_s"], dtype=float),
                   np.asarray(arrays["active"], dtype=np.int64), ids,
                   np.asarray(arrays["map_centres"], dtype=float), int(meta["seed"]),
                   int(meta["hotspots"]), ScenarioParams.from_dict(meta["scenario"]),
                   UAVParams.from_dict(meta["uav"]), ChannelParams.from_dict(meta["channel"]),
                   TSPWPParams.from_dict(meta["weights"]), meta.get("map"), str(meta.get("solver", "exact")),
                   uavs, int(meta["m"]) if uavs > 1 else None, zones)


def canonical(route: np.ndarray) -> np.ndarray:
    """The route or its reverse, whichever starts with the smaller index (docs/model.md §3 orientation)."""
    route = np.asarray(route)
    if len(route) > 1 and route[0] > route[-1]:
        return route[::-1].copy()
    return route


#: Solvers that may make the demonstrations (``uavai train --demonstrator``): the exact optimum (ours,
#: the default) or the paper's 2-opt (§3.1).
DEMONSTRATORS = ("exact", "two-opt")
#: The demonstrator of fleet examples (K > 1 UAVs): the fleet optimizer's ``default`` solver.
FLEET_DEMONSTRATOR = "fleet-optimizer"
#: Hotspots per UAV in a fleet example (the single-UAV examples' 5, paper §3.1): words as long.
FLEET_HOTSPOTS_PER_UAV = 5


def _key_dict(m: int, seed: int, hotspots: int, scenario: ScenarioParams, uav: UAVParams,
              channel: ChannelParams, weights: TSPWPParams,
              training_map: dict[str, Any] | None = None, solver: str = "exact",
              uavs: int = 1, zones: tuple = ()) -> dict[str, Any]:
    key = {"m": m, "seed": seed, "hotspots": hotspots, "chunk": CHUNK, "solver": solver,
           "scenario": scenario.to_dict(), "uav": uav.to_dict(), "channel": channel.to_dict(),
           "weights": weights.to_dict()}
    if uavs > 1:                       # fleet examples (single-UAV keys stay as they were)
        key["uavs"] = uavs
    if training_map is not None:       # another map than the paper's training map
        key["map"] = training_map
    if zones:                          # a city map with no-fly zones (other keys stay as they were)
        key["zones"] = [z.to_dict() for z in zones]
    return key


def training_map_spec(spec: Any, scenario: ScenarioParams) -> tuple[Any, int, dict[str, Any] | None]:
    """(MapSpec, size, description or None for the paper's training map) of a training map.

    ``spec`` None is the paper's training map (the test map's first ``n_train_hotspots``); a spec
    without a size has ``n_train_hotspots`` (50) hotspots; at most ``MAX_TRAINING_MAP``.
    """
    from uavai.network.maps import MAX_TRAINING_MAP, MapSpec

    spec = spec or MapSpec("train")
    size = spec.size if spec.size is not None else scenario.n_train_hotspots
    if not 1 <= size <= MAX_TRAINING_MAP:
        raise ParameterError(f"training map: expected 1..{MAX_TRAINING_MAP} hotspots, got {size:,}")
    paper = spec.kind in ("train", "test") and size == scenario.n_train_hotspots
    return spec, size, None if paper else {**spec.to_dict(scenario), "size": size}


def _solve_chunk(args: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Draw and solve ``count`` examples from one chunk seed (runs in a worker process): one row per
    example, or with ``uavs`` K > 1 one row per UAV (its word; empty rows are dropped by the caller)."""
    from uavai.network.scenario import draw_scenario
    from uavai.routing import Problem, solve

    seed_seq, count, hotspots, scenario, uav, channel, weights, train, solver, uavs, zones = args
    rng = np.random.default_rng(seed_seq)
    rows = count * uavs
    routes = np.full((rows, hotspots), -1, dtype=np.int64)
    rates = np.zeros((rows, hotspots))
    service = np.zeros((rows, hotspots))
    active = np.zeros((rows, hotspots), dtype=np.int64)
    for k in range(count):
        act = np.sort(rng.choice(train.n_hotspots, size=hotspots, replace=False))
        sc = draw_scenario(train, act, rng, scenario, uav=uav, channel=channel)
        if zones:                                  # a city map: solved on the flights around its zones
            import dataclasses

            sc = dataclasses.replace(sc, zones=zones)
        if uavs == 1:
            words = [solve(Problem.from_scenario(sc, weights), solver).route]
        else:
            from uavai.network.fleet import Fleet
            from uavai.routing import FleetProblem, solve_fleet

            fp = FleetProblem.from_scenario(sc, Fleet.shared(sc.depot, uavs), weights)
            words = list(solve_fleet(fp, "default", seed=int(rng.integers(2 ** 31))).routes)
        for j, word in enumerate(words):
            route = canonical(word)
            n, row = len(route), k * uavs + j
            routes[row, :n] = act[route]
            rates[row, :n] = sc.sum_rate_mbps[route]
            service[row, :n] = sc.service_s[route]
            active[row] = act
    return routes, rates, service, active


def _cache_path(cache_dir: str | os.PathLike, key: dict[str, Any]) -> Path:
    digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:20]
    return Path(cache_dir) / f"demonstrations-{digest}.npz"


def _fits(demos: Demonstrations, m: int, hotspots: int, uavs: int = 1) -> bool:
    """Whether cached demonstrations have the shapes and indices their key promises (fleet examples:
    up to ``uavs`` non-empty words each)."""
    n_map = len(demos.map_ids)
    rows = len(demos.routes)
    if not (rows == m if uavs == 1 else 1 <= rows <= m * uavs and bool(np.all(demos.lengths > 0))):
        return False
    shape = (rows, hotspots)
    return (all(np.shape(a) == shape for a in (demos.routes, demos.rate_mbps, demos.service_s, demos.active))
            and demos.map_centres.shape == (n_map, 2)
            and bool(np.all((demos.routes >= -1) & (demos.routes < n_map)))
            and bool(np.all((demos.active >= 0) & (demos.active < n_map))))


def make_demonstrations(m: int = 5000, seed: int = 0, *, workers: int | None = None,
                        cache_dir: str | os.PathLike | None = None, progress: bool = True,
                        hotspots: int | None = None, scenario: ScenarioParams | None = None,
                        uav: UAVParams | None = None, channel: ChannelParams | None = None,
                        weights: TSPWPParams | None = None, training_map: Any = None,
                        solver: str | None = None, uavs: int = 1,
                        executor: Executor | None = None, zones: Any = ()) -> Demonstrations:
    """Draw and solve the training set D (paper §3.1): ``m`` examples of ``hotspots`` hotspots
    (default 5; 1..12).

    ``solver``: the demonstrator, one of :data:`DEMONSTRATORS` (``"exact"``, ours and the default;
    ``"two-opt"``, the paper's).

    ``uavs`` K > 1: fleet examples (module doc): ``hotspots`` defaults to 5 K (at most the training
    map's size), the demonstrator is the fleet optimizer (:data:`FLEET_DEMONSTRATOR`, the only
    ``solver`` allowed), and each UAV's route is one word: ``m`` examples give up to K ``m`` words.

    ``training_map``: a :class:`uavai.network.maps.MapSpec` (default: the paper's training map, the
    test map's first 50 hotspots); its ``size`` (default 50) hotspots form the training map.

    ``zones``: no-fly zones on the training map (:class:`uavai.network.city.Zone`; module doc): the
    examples are solved on the flights around them.

    ``workers``: processes (None = every core, 1 = in this process); the result does not depend on
    it. ``executor``: run the chunks as tasks of this :class:`concurrent.futures.Executor` instead (it
    is not shut down here; ``workers`` is then unused). ``cache_dir``: reuse (or store) the result
    keyed by every parameter. ``progress``: a tqdm bar on stderr, shown only when stderr is a terminal.
    """
    from tqdm import tqdm

    scenario = scenario or ScenarioParams()
    uav = uav or UAVParams()
    channel = channel or ChannelParams()
    weights = weights or TSPWPParams()
    check_int("examples:", m, 1, hi=MAX_EXAMPLES)
    check_int("seed:", seed)
    spec, map_size, map_key = training_map_spec(training_map, scenario)
    check_int("uavs:", uavs, 1, hi=MAX_UAVS)
    if uavs == 1:
        hotspots = 5 if hotspots is None else hotspots
        top = min(12, map_size)
        solver = "exact" if solver is None else solver
        if solver not in DEMONSTRATORS:
            raise ParameterError(f"demonstrator: expected one of {', '.join(DEMONSTRATORS)}, got {solver!r}")
    else:
        hotspots = min(FLEET_HOTSPOTS_PER_UAV * uavs, map_size) if hotspots is None else hotspots
        top = map_size
        solver = FLEET_DEMONSTRATOR if solver is None else solver
        if solver != FLEET_DEMONSTRATOR:
            raise ParameterError(f"demonstrator: fleet examples ({uavs} UAVs) are solved by the fleet "
                                 f"optimizer ({FLEET_DEMONSTRATOR}), got {solver!r}")
    if isinstance(hotspots, bool) or not isinstance(hotspots, int) or not 1 <= hotspots <= top:
        raise ParameterError(f"hotspots per example: expected 1..{top}, got {hotspots!r}")
    if workers is not None:
        check_int("workers:", workers, 1, hi=MAX_WORKERS)
    zones = tuple(zones or ())
    key = _key_dict(m, seed, hotspots, scenario, uav, channel, weights, map_key, solver, uavs, zones)
    train = spec.build(scenario, map_size)
    cache = _cache_path(cache_dir, key) if cache_dir is not None else None
    if cache is not None and cache.exists():
        from uavai.archive import read_archive

        try:
            arrays, meta = read_archive(cache, DEMO_KIND)
            if {k: meta.get(k) for k in key} == key:
                cached = Demonstrations.from_arrays(arrays, meta)
                if _fits(cached, m, hotspots, uavs):
                    return cached
        except (ModelFileError, KeyError, IndexError, TypeError, ValueError):
            pass  # a broken cache entry, or one that does not fit its key, is recomputed and overwritten
    counts = [min(CHUNK, m - start) for start in range(0, m, CHUNK)]
    seeds = np.random.SeedSequence(seed).spawn(len(counts))
    tasks = [(s, c, hotspots, scenario, uav, channel, weights, train, solver, uavs, zones)
             for s, c in zip(seeds, counts, strict=True)]
    n_workers = min(workers or os.cpu_count() or 1, len(tasks))
    show = progress and sys.stderr.isatty()
    results = []
    with tqdm(total=m, desc="demonstrations", unit="ex", disable=not show, file=sys.stderr) as bar:
        if executor is not None and len(tasks) > 1:
            for task, res in zip(tasks, executor.map(_solve_chunk, tasks), strict=True):
                results.append(res)
                bar.update(task[1])
        elif n_workers == 1 or executor is not None:
            for task in tasks:
                results.append(_solve_chunk(task))
                bar.update(task[1])
        else:
            from uavai.workers import worker_pool

            with worker_pool(n_workers) as pool:
                for task, res in zip(tasks, pool.map(_solve_chunk, tasks), strict=True):
                    results.append(res)
                    bar.update(task[1])
    routes, rates, service, active = (np.concatenate(parts) for parts in zip(*results, strict=True))
    if uavs > 1:                       # a UAV left without hotspots writes no word
        keep = (routes >= 0).any(axis=1)
        routes, rates, service, active = routes[keep], rates[keep], service[keep], active[keep]
    words = [tuple(train.ids[i] for i in row if i >= 0) for row in routes]
    demos = Demonstrations(words, routes, rates, service, active, train.ids, train.centres.copy(), seed,
                           hotspots, scenario, uav, channel, weights, map_key, solver, uavs,
                           m if uavs > 1 else None, zones)
    if cache is not None:
        from uavai.archive import write_archive

        write_archive(cache, DEMO_KIND, demos.to_arrays(), demos.meta())
    return demos
