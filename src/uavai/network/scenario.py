"""Scenarios drawn on hotspot maps (paper §2, §4; docs/model.md §1).

A *map* is a fixed set of hotspot centres with ids (:mod:`uavai.network.maps`: the paper's training
and test maps, uniform and clustered maps of any size). A *scenario* is one
realisation: the depot plus the active hotspots, each with its users (Poisson count, at least 1,
uniform in a disk) and their demands.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from uavai.errors import ScenarioError
from uavai.network.channel import check_link_budget, hotspot_sum_rates, service_times_s
from uavai.network.maps import MAX_MAP_HOTSPOTS, HotspotMap, MapSpec, hotspot_id, make_maps
from uavai.params import MAX_TIME_S, ChannelParams, ScenarioParams, UAVParams

if TYPE_CHECKING:  # pragma: no cover
    from uavai.network.city import Building, Zone

DEPOT_ID = "depot"


def reach_m(params: ScenarioParams) -> float:
    """Farthest horizontal user-UAV distance over a hotspot of the area: its diagonal grown by the
    user radius on every side (explicit users may lie anywhere in the area grown by the radius)."""
    r = params.user_radius_m
    return float(np.hypot(params.width_m + 2 * r, params.height_m + 2 * r))


@dataclass(frozen=True, eq=False)
class Users:
    """Ground users: position (U, 2) m, hotspot index (U,), demand (U,) Mbit."""

    xy: np.ndarray
    hotspot: np.ndarray
    demand_mbit: np.ndarray

    @staticmethod
    def empty() -> Users:
        return Users(np.zeros((0, 2)), np.zeros(0, dtype=np.int64), np.zeros(0))


def user_counts(rng: np.random.Generator, users_mean: float, n: int,
                intensity: np.ndarray | None = None) -> np.ndarray:
    """K_n = max(1, Poisson(users_mean lambda_n)) for ``n`` hotspots (lambda: their demand intensity,
    docs/model.md §1b; None or all ones: the paper's Poisson(users_mean), the same draws)."""
    if intensity is None or bool(np.all(np.asarray(intensity) == 1.0)):
        return np.maximum(1, rng.poisson(users_mean, n))
    lam = np.asarray(intensity, dtype=float).reshape(n)
    return np.maximum(1, rng.poisson(users_mean * lam))


def draw_users(centres: np.ndarray, rng: np.random.Generator,
               params: ScenarioParams | None = None, *, counts: np.ndarray | None = None,
               intensity: np.ndarray | None = None) -> Users:
    """Users of every hotspot: K_n = max(1, Poisson(users_mean lambda_n)), uniform in a disk of radius
    ``user_radius_m`` around the centre, each with Poisson(requests_mean) requests of
    ``request_mbit`` Mbit. ``intensity`` lambda (N,): the hotspots' persistent demand intensity
    (default 1, the paper's world).

    ``counts`` (N,), when given, fixes K_n and no count is drawn from ``rng``; positions and
    demands are then drawn as usual."""
    p = params or ScenarioParams()
    n = len(centres)
    if counts is None:
        counts = user_counts(rng, p.users_mean, n, intensity)
    else:
        counts = np.asarray(counts, dtype=np.int64).reshape(n)
    hotspot = np.repeat(np.arange(n, dtype=np.int64), counts)
    u = len(hotspot)
    radius = p.user_radius_m * np.sqrt(rng.random(u))
    angle = 2.0 * np.pi * rng.random(u)
    offsets = np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])
    xy = np.repeat(centres, counts, axis=0) + offsets
    demand = rng.poisson(p.requests_mean, u) * p.request_mbit
    return Users(xy, hotspot, demand.astype(float))


@dataclass(frozen=True, eq=False)
class Scenario:
    """The depot plus the active hotspots with their users, for one realisation.

    Derived quantities (sum-rate R_n, service time tau_n) are computed once with the channel model.
    ``intensity`` (N,): each hotspot's persistent demand intensity lambda (docs/model.md §1b), the
    truth about the place that its users were drawn from; None is 1 everywhere (the paper's world).
    Planners never read it: only the oracle of the learning experiments and the scenario file do.

    ``buildings`` and ``zones`` (:mod:`uavai.network.city`, docs/city.md): the city's building prisms and
    no-fly zones; empty (the default) is the paper's open field. A hotspot centre inside a building or
    inside a zone that blocks the UAV at its altitude, or the depot inside any zone or building, is
    refused with one :class:`ScenarioError` naming the feature.
    """

    depot: np.ndarray
    ids: tuple[str, ...]
    centres: np.ndarray
    users: Users
    params: ScenarioParams = field(default_factory=ScenarioParams)
    uav: UAVParams = field(default_factory=UAVParams)
    channel: ChannelParams = field(default_factory=ChannelParams)
    seed: int | None = None
    intensity: np.ndarray | None = None
    buildings: tuple[Building, ...] = ()
    zones: tuple[Zone, ...] = ()

    def __repr__(self) -> str:
        p = self.params
        city = (f", {len(self.buildings)} buildings, {len(self.zones)} zones"
                if self.buildings or self.zones else "")
        return (f"Scenario({self.n} hotspots, {len(self.users.hotspot)} users, area {p.width_m:g} x "
                f"{p.height_m:g} m, depot ({self.depot[0]:g}, {self.depot[1]:g}){city}, seed {self.seed})")

    def __post_init__(self) -> None:
        object.__setattr__(self, "depot", np.asarray(self.depot, dtype=float).reshape(2))
        object.__setattr__(self, "centres", np.asarray(self.centres, dtype=float).reshape(-1, 2))
        object.__setattr__(self, "ids", tuple(self.ids))
        if len(self.ids) != len(self.centres):
            raise ScenarioError(f"{len(self.ids)} ids for {len(self.centres)} hotspot centres")
        if len(set(self.ids)) != len(self.ids):
            dup = sorted({h for h in self.ids if self.ids.count(h) > 1})
            raise ScenarioError(f"duplicate hotspot id(s): {', '.join(dup[:5])}")
        if DEPOT_ID in self.ids:
            raise ScenarioError(f"hotspot id {DEPOT_ID!r} is reserved for the depot")
        if not (np.all(np.isfinite(self.centres)) and np.all(np.isfinite(self.depot))):
            raise ScenarioError("hotspot and depot coordinates must be finite numbers")
        if self.intensity is not None:
            lam = np.asarray(self.intensity, dtype=float).reshape(-1)
            if len(lam) != len(self.ids) or not np.all(np.isfinite(lam) & (lam > 0)):
                raise ScenarioError(f"demand intensity: expected {len(self.ids)} finite numbers > 0")
            object.__setattr__(self, "intensity", None if np.all(lam == 1.0) else lam)
        if self.buildings or self.zones:
            from uavai.network.city import as_features, check_city
            b, z = as_features(self.buildings, self.zones)
            object.__setattr__(self, "buildings", b)
            object.__setattr__(self, "zones", z)
            check_city(self.depot, self.ids, self.centres, b, z, self.uav.altitude_m)
        else:
            object.__setattr__(self, "buildings", ())
            object.__setattr__(self, "zones", ())
        p = self.params
        check_link_budget(self.uav.altitude_m, self.channel, reach_m(p))

    def check_service(self) -> None:
        """Raise :class:`ScenarioError` naming the first hotspot whose sum-rate R_n or hover time tau_n
        the model cannot compute with: not finite, tau_n above MAX_TIME_S, or demand with R_n = 0."""
        rate, demand = self.sum_rate_mbps, self.demand_mbit
        with np.errstate(all="ignore"):
            tau = np.where(rate > 0, demand / np.where(rate > 0, rate, 1.0), 0.0)
        bad = ~(np.isfinite(rate) & np.isfinite(demand) & (tau <= MAX_TIME_S)
                & ((rate > 0) | (demand <= 0)))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ScenarioError(
                f"hotspot {self.ids[i]!r}: sum-rate R_n = {float(rate[i]):g} Mbit/s for a demand of"
                f" {float(demand[i]):g} Mbit gives a hover time of {float(tau[i]):g} s; expected a finite"
                f" R_n > 0 and tau_n <= {MAX_TIME_S:g} s (see the channel and users of this hotspot)")

    @property
    def n(self) -> int:
        return len(self.ids)

    @property
    def intensities(self) -> np.ndarray:
        """lambda of every hotspot (ones in the paper's world)."""
        return np.ones(self.n) if self.intensity is None else self.intensity.copy()

    @cached_property
    def sum_rate_mbps(self) -> np.ndarray:
        """R_n of each hotspot (eq. 1), Mbit/s."""
        return hotspot_sum_rates(self.users.xy, self.users.hotspot, self.centres,
                                 self.uav.altitude_m, self.channel, self.buildings)

    @cached_property
    def demand_mbit(self) -> np.ndarray:
        """Total demand of each hotspot's users, Mbit."""
        return np.bincount(self.users.hotspot, weights=self.users.demand_mbit, minlength=self.n)

    @cached_property
    def service_s(self) -> np.ndarray:
        """Hover time tau_n = demand / R_n of each hotspot, s."""
        return service_times_s(self.demand_mbit, self.sum_rate_mbps)

    @cached_property
    def user_counts(self) -> np.ndarray:
        return np.bincount(self.users.hotspot, minlength=self.n)

    def subset(self, keep: Sequence[int] | np.ndarray) -> Scenario:
        """The scenario restricted to hotspots ``keep`` (indices, in that order), users kept."""
        keep = np.asarray(keep, dtype=np.int64)
        remap = np.full(self.n, -1, dtype=np.int64)
        remap[keep] = np.arange(len(keep))
        mask = remap[self.users.hotspot] >= 0
        users = Users(self.users.xy[mask], remap[self.users.hotspot[mask]],
                      self.users.demand_mbit[mask])
        lam = None if self.intensity is None else self.intensity[keep]
        return Scenario(self.depot, tuple(self.ids[i] for i in keep), self.centres[keep], users,
                        self.params, self.uav, self.channel, self.seed, lam, self.buildings, self.zones)


def draw_scenario(hmap: HotspotMap, active: Sequence[int] | np.ndarray, rng: np.random.Generator,
                  params: ScenarioParams | None = None, *, uav: UAVParams | None = None,
                  channel: ChannelParams | None = None, seed: int | None = None) -> Scenario:
    """One realisation over the map's hotspots ``active`` (indices), users drawn with ``rng``."""
    p = params or ScenarioParams()
    active = np.asarray(active, dtype=np.int64)
    centres = hmap.centres[active]
    lam = None if hmap.intensity is None else hmap.intensity[active]
    return Scenario(
        depot=np.array([p.depot_x, p.depot_y]),
        ids=tuple(hmap.ids[i] for i in active),
        centres=centres,
        users=draw_users(centres, rng, p, intensity=lam),
        params=p,
        uav=uav or UAVParams(),
        channel=channel or ChannelParams(),
        seed=seed,
        intensity=lam,
    )


def random_scenario(n_hotspots: int, seed: int, *, which: str | MapSpec = "test",
                    params: ScenarioParams | None = None) -> Scenario:
    """``n_hotspots`` hotspots drawn without replacement from a map, users drawn anew; everything
    from ``seed`` (the map itself comes from ``params.map_seed``).

    ``which``: a map kind (``"test"``, ``"train"``, ``"uniform"``, ``"clustered"``) or a
    :class:`MapSpec`. The map has ``MapSpec.size_for(n_hotspots)`` hotspots: the test map's 100 (grown
    to ``n_hotspots`` beyond), the train map's 50, or exactly ``n_hotspots`` for uniform and clustered
    maps without a size (every hotspot active), at most ``MAX_MAP_HOTSPOTS``.
    """
    p = params or ScenarioParams()
    spec = which if isinstance(which, MapSpec) else MapSpec(kind=which)
    if isinstance(n_hotspots, bool) or not isinstance(n_hotspots, int | np.integer) or n_hotspots < 1:
        raise ScenarioError(f"hotspots: expected an integer >= 1, got {n_hotspots!r}")
    size = spec.size_for(int(n_hotspots), p)
    if n_hotspots > MAX_MAP_HOTSPOTS:
        raise ScenarioError(f"hotspots: at most {MAX_MAP_HOTSPOTS:,}, got {n_hotspots:,}")
    if n_hotspots > size:
        raise ScenarioError(
            f"hotspots: expected 1..{size} for the {spec.kind} map, got {n_hotspots}")
    hmap = spec.build(p, size)
    rng = np.random.default_rng(seed)
    active = np.sort(rng.choice(hmap.n_hotspots, size=n_hotspots, replace=False))
    return draw_scenario(hmap, active, rng, p, seed=seed)


__all__ = ["DEPOT_ID", "MAX_MAP_HOTSPOTS", "HotspotMap", "MapSpec", "Scenario", "Users", "draw_scenario",
           "draw_users", "hotspot_id", "make_maps", "random_scenario", "user_counts"]
