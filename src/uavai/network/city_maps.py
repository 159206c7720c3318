"""Generated city maps: a Manhattan grid of buildings and streets, hotspots and users in the streets,
optional no-fly zones (docs/city.md, "Generated cities").

The layout is the statistical built-up area of Recommendation ITU-R P.1410-5 (2012, §2.1.5), the one
Al-Hourani, Kandeepan and Jamalipour (IEEE Globecom 2014) fit their air-to-ground LoS law on: buildings
of one square footprint on a regular grid, described by three parameters,

* alpha, the ratio of the land area covered by buildings to the total land area,
* beta, the mean number of buildings per km^2,
* gamma, the scale (m) of the Rayleigh distribution of the building heights,

so that a building is W = 1000 sqrt(alpha / beta) m wide and the streets between them are
S = 1000 / sqrt(beta) - W m wide. The four environments of Al-Hourani et al. (2014) are
:data:`CITY_ENVIRONMENTS`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import shapely

from uavai.errors import ScenarioError
from uavai.network.city import MAX_HEIGHT_M, Building, Zone
from uavai.network.events import (
    APPEAR,
    MAX_FRESH,
    Event,
    EventSchedule,
    active_events,
    check_event_counts,
    event_window,
    events_rng,
    fresh_ids,
)
from uavai.network.maps import hotspot_id
from uavai.network.scenario import Scenario, Users, draw_users
from uavai.params import (
    MAX_HOTSPOTS,
    ChannelParams,
    ScenarioParams,
    UAVParams,
    is_finite_number,
)


@dataclass(frozen=True)
class BuiltUp:
    """ITU-R P.1410 built-up parameters: alpha (built-up share of the land), beta (buildings per km^2),
    gamma (Rayleigh scale of the building heights, m)."""

    alpha: float
    beta: float
    gamma_m: float

    def __post_init__(self) -> None:
        if not (is_finite_number(self.alpha) and 0.0 < self.alpha < 1.0):
            raise ScenarioError(f"city alpha: expected a number in (0, 1), got {self.alpha!r}")
        if not (is_finite_number(self.beta) and 0.01 <= self.beta <= 1e5):
            raise ScenarioError(f"city beta: expected buildings per km^2 in [0.01, 1e5], got {self.beta!r}")
        if not (is_finite_number(self.gamma_m) and 0.0 < self.gamma_m <= MAX_HEIGHT_M / 10):
            raise ScenarioError(f"city gamma: expected a height scale in (0, {MAX_HEIGHT_M / 10:g}] m,"
                                f" got {self.gamma_m!r}")

    @property
    def building_m(self) -> float:
        """W = 1000 sqrt(alpha / beta): the side of a building's square footprint, m."""
        return 1000.0 * math.sqrt(self.alpha / self.beta)

    @property
    def street_m(self) -> float:
        """S = 1000 / sqrt(beta) - W: the width of a street, m."""
        return 1000.0 / math.sqrt(self.beta) - self.building_m


#: (alpha, beta, gamma) of the four environments of Al-Hourani, Kandeepan and Jamalipour, "Modeling
#: air-to-ground path loss for low altitude platforms in urban environments", IEEE Globecom 2014 (from
#: ITU-R P.1410): the built-up areas whose LoS law is each ``los_model`` of the same name (docs/channel.md).
CITY_ENVIRONMENTS: dict[str, BuiltUp] = {
    "suburban": BuiltUp(0.1, 750.0, 8.0),
    "urban": BuiltUp(0.3, 500.0, 15.0),
    "dense-urban": BuiltUp(0.5, 300.0, 20.0),
    "high-rise": BuiltUp(0.5, 300.0, 50.0),
}
#: Lowest building drawn, m (our choice: one storey; a Rayleigh draw below it is raised to it).
MIN_BUILDING_M = 3.0
#: Hotspot centres keep this distance from every building, m (our choice: a pavement).
STREET_MARGIN_M = 1.0
#: Stream tags of a city's random draws (independent of the other maps' streams).
_STREAM_LAYOUT, _STREAM_PEOPLE = 7, 8


@dataclass(frozen=True)
class CitySpec:
    """A generated city: its built-up ``environment`` (a :data:`CITY_ENVIRONMENTS` name) or explicit
    ``built_up`` parameters, ``zones`` no-fly zones of 1 to ``zone_blocks`` x 1 to ``zone_blocks`` blocks
    each, with a ceiling ``zone_ceiling_m`` (None: unbounded)."""

    environment: str = "urban"
    zones: int = 0
    zone_ceiling_m: float | None = None
    zone_blocks: int = 3
    built_up: BuiltUp | None = field(default=None)

    def __post_init__(self) -> None:
        if self.built_up is None and self.environment not in CITY_ENVIRONMENTS:
            raise ScenarioError(f"city environment: expected one of {', '.join(CITY_ENVIRONMENTS)},"
                                f" got {self.environment!r}")
        if isinstance(self.zones, bool) or not isinstance(self.zones, int | np.integer) or self.zones < 0:
            raise ScenarioError(f"zones: expected an integer >= 0, got {self.zones!r}")
        if self.zone_ceiling_m is not None and not (is_finite_number(self.zone_ceiling_m)
                                                    and 0 < self.zone_ceiling_m <= MAX_HEIGHT_M):
            raise ScenarioError(f"zone ceiling: expected a number of metres in (0, {MAX_HEIGHT_M:g}],"
                                f" got {self.zone_ceiling_m!r}")
        if not (isinstance(self.zone_blocks, int | np.integer) and 1 <= self.zone_blocks <= 100):
            raise ScenarioError(f"zone blocks: expected an integer in 1..100, got {self.zone_blocks!r}")

    @property
    def parameters(self) -> BuiltUp:
        return self.built_up if self.built_up is not None else CITY_ENVIRONMENTS[self.environment]


def _streams(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    layout = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(_STREAM_LAYOUT,)))
    people = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(_STREAM_PEOPLE,)))
    return layout, people


def _grid(size: float, centre: float, pitch: float, street: float, building: float) -> np.ndarray:
    """Lower edges of the building cells along one axis: street midlines at centre + k pitch, a
    building from centre + k pitch + street / 2, kept when it lies wholly in [0, size]."""
    k = np.arange(math.floor(-centre / pitch) - 1, math.ceil((size - centre) / pitch) + 1)
    lo = centre + k * pitch + street / 2.0
    return lo[(lo >= 0.0) & (lo + building <= size)]


def city_layout(params: ScenarioParams, spec: CitySpec, rng: np.random.Generator
                ) -> tuple[tuple[Building, ...], tuple[Zone, ...]]:
    """The buildings (row by row, heights max(MIN_BUILDING_M, Rayleigh(gamma))) and the no-fly zones of
    a city over the area of ``params``, streets crossing at the depot. A zone covers a block of 1 to
    ``spec.zone_blocks`` x 1 to ``zone_blocks`` cells and half of the streets inside it, so that a
    corridor of half a street stays free around it; zones do not overlap nor cover the depot."""
    bu = spec.parameters
    w, s = bu.building_m, bu.street_m
    pitch = w + s
    xs = _grid(params.width_m, params.depot_x, pitch, s, w)
    ys = _grid(params.height_m, params.depot_y, pitch, s, w)
    if len(xs) * len(ys) > 1_000_000:
        raise ScenarioError(f"city: {len(xs) * len(ys):,} buildings; at most 1,000,000 (a smaller area or"
                            " beta)")
    heights = np.maximum(MIN_BUILDING_M, rng.rayleigh(bu.gamma_m, size=len(xs) * len(ys)))
    heights = np.minimum(heights, MAX_HEIGHT_M)
    buildings = []
    for j, y in enumerate(ys.tolist()):
        for i, x in enumerate(xs.tolist()):
            fp = np.array([[x, y], [x + w, y], [x + w, y + w], [x, y + w]])
            buildings.append(Building(fp, float(heights[j * len(xs) + i]), f"b{len(buildings)}"))
    zones: list[Zone] = []
    if spec.zones and (len(xs) == 0 or len(ys) == 0):
        raise ScenarioError(f"--zones {spec.zones}: the area holds no block of the city")
    depot = shapely.Point(params.depot_x, params.depot_y)
    shapes: list[shapely.Polygon] = []
    tries = 0
    while len(zones) < spec.zones:
        tries += 1
        if tries > 200 * spec.zones + 1000:
            raise ScenarioError(f"--zones {spec.zones}: only {len(zones)} zones fit in the area without"
                                " overlapping or covering the depot (fewer zones or a larger area)")
        a, b = (int(v) for v in rng.integers(1, spec.zone_blocks + 1, size=2))
        i = int(rng.integers(0, max(1, len(xs) - a + 1)))
        j = int(rng.integers(0, max(1, len(ys) - b + 1)))
        a, b = min(a, len(xs) - i), min(b, len(ys) - j)
        x0, y0 = xs[i] - s / 4.0, ys[j] - s / 4.0
        x1, y1 = xs[i + a - 1] + w + s / 4.0, ys[j + b - 1] + w + s / 4.0
        poly = shapely.box(x0, y0, x1, y1)
        if poly.covers(depot) or any(poly.intersects(p) for p in shapes):
            continue
        shapes.append(poly)
        zones.append(Zone(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]), spec.zone_ceiling_m,
                          f"z{len(zones)}"))
    return tuple(buildings), tuple(zones)


def _obstacles(buildings: tuple[Building, ...], zones: tuple[Zone, ...], margin: float):
    """One prepared geometry: the footprints grown by ``margin`` and the zones."""
    polys = [shapely.Polygon(b.footprint) for b in buildings]
    if margin > 0 and polys:
        polys = list(shapely.buffer(np.array(polys, dtype=object), margin, join_style="mitre"))
    polys += [shapely.Polygon(z.polygon) for z in zones]
    geom = shapely.union_all(polys) if polys else shapely.Polygon()
    shapely.prepare(geom)
    return geom


def street_points(n: int, rng: np.random.Generator, params: ScenarioParams, obstacles) -> np.ndarray:
    """``n`` points uniform in the area shrunk by ``user_radius_m`` and outside ``obstacles`` (a prepared
    shapely geometry), by rejection, in batches (the same points for the same ``rng``)."""
    r = params.user_radius_m
    lo = np.array([r, r])
    hi = np.array([params.width_m - r, params.height_m - r])
    if np.any(hi < lo):
        raise ScenarioError("city: the area is smaller than twice the user radius")
    out: list[np.ndarray] = []
    have, rounds = 0, 0
    while have < n:
        rounds += 1
        if rounds > 1000:
            raise ScenarioError(f"city: found only {have} of {n} hotspot places in the streets")
        cand = lo + (hi - lo) * rng.random((max(64, 2 * (n - have)), 2))
        keep = cand[~shapely.contains_xy(obstacles, cand[:, 0], cand[:, 1])
                    & ~shapely.touches(obstacles, shapely.points(cand))]
        out.append(keep[: n - have])
        have += len(out[-1])
    return np.concatenate(out) if out else np.zeros((0, 2))


def outdoor_users(centres: np.ndarray, rng: np.random.Generator, params: ScenarioParams,
                  buildings: tuple[Building, ...]) -> Users:
    """:func:`~uavai.network.scenario.draw_users`, then every user inside a building drawn again in its
    hotspot's disk, until all are outdoors (in the streets): the counts and demands are kept."""
    users = draw_users(centres, rng, params)
    if not buildings or not len(users.hotspot):
        return users
    geom = shapely.union_all([shapely.Polygon(b.footprint) for b in buildings])
    shapely.prepare(geom)
    xy = users.xy.copy()
    bad = shapely.intersects_xy(geom, xy[:, 0], xy[:, 1])
    rounds = 0
    while bad.any():
        rounds += 1
        if rounds > 1000:
            raise ScenarioError("city: users could not be placed in the streets (a larger user radius)")
        idx = np.flatnonzero(bad)
        radius = params.user_radius_m * np.sqrt(rng.random(len(idx)))
        angle = 2.0 * np.pi * rng.random(len(idx))
        xy[idx] = centres[users.hotspot[idx]] + np.column_stack([radius * np.cos(angle),
                                                                 radius * np.sin(angle)])
        bad[idx] = shapely.intersects_xy(geom, xy[idx, 0], xy[idx, 1])
    return Users(xy, users.hotspot, users.demand_mbit)


def city_scenario(n_hotspots: int, seed: int, *, spec: CitySpec | None = None,
                  params: ScenarioParams | None = None, uav: UAVParams | None = None,
                  channel: ChannelParams | None = None) -> Scenario:
    """A generated city (:func:`city_layout`) with ``n_hotspots`` hotspots uniform in its streets (at
    least :data:`STREET_MARGIN_M` from a building, outside every zone) and their users in the streets
    (:func:`outdoor_users`); everything from ``seed`` (the layout and the people on two streams)."""
    spec = spec or CitySpec()
    p = params or ScenarioParams()
    if isinstance(n_hotspots, bool) or not isinstance(n_hotspots, int | np.integer) or n_hotspots < 1:
        raise ScenarioError(f"hotspots: expected an integer >= 1, got {n_hotspots!r}")
    if n_hotspots > MAX_HOTSPOTS:
        raise ScenarioError(f"hotspots: at most {MAX_HOTSPOTS:,}, got {n_hotspots:,}")
    layout_rng, _ = _streams(seed)
    buildings, zones = city_layout(p, spec, layout_rng)
    return people_in_city(n_hotspots, seed, buildings, zones, params=p, uav=uav, channel=channel)


def people_in_city(n_hotspots: int, seed: int, buildings: tuple[Building, ...], zones: tuple[Zone, ...], *,
                   params: ScenarioParams | None = None, uav: UAVParams | None = None,
                   channel: ChannelParams | None = None) -> Scenario:
    """A scenario over given ``buildings`` and ``zones``: ``n_hotspots`` hotspots uniform in the streets
    (at least :data:`STREET_MARGIN_M` from a building, outside every zone), their users in the streets
    (:func:`outdoor_users`), drawn from ``seed``'s stream of the people; the depot at ``params``'."""
    p = params or ScenarioParams()
    if isinstance(n_hotspots, bool) or not isinstance(n_hotspots, int | np.integer) or n_hotspots < 1:
        raise ScenarioError(f"hotspots: expected an integer >= 1, got {n_hotspots!r}")
    _, people_rng = _streams(seed)
    centres = street_points(int(n_hotspots), people_rng, p, _obstacles(buildings, zones, STREET_MARGIN_M))
    users = outdoor_users(centres, people_rng, p, buildings)
    return Scenario(np.array([p.depot_x, p.depot_y]), tuple(hotspot_id(i) for i in range(len(centres))),
                    centres, users, p, uav or UAVParams(), channel or ChannelParams(), seed,
                    buildings=buildings, zones=zones)


def city_events(scenario: Scenario, seed: int, *, n_appear: int = 0, n_disappear: int = 0, n_users: int = 0,
                window_s: tuple[float, float] | None = None) -> EventSchedule:
    """A random schedule of events for a scenario among buildings and zones (``uavai scenario --map city
    --appear K --disappear J --users-change U``, docs/city.md): the K appearing hotspots are fresh ones
    (``new000``, ...) placed in the streets as the scenario's own (uniform, at least
    :data:`STREET_MARGIN_M` from a building, outside every zone), with their users outdoors
    (:func:`outdoor_users`); J active hotspots disappear; U other active hotspots get new users,
    outdoors. Times uniform over ``window_s`` (default
    :func:`~uavai.network.events.default_window_s`); drawn from
    :func:`~uavai.network.events.events_rng` (``seed``), so adding events never changes the scenario."""
    p = scenario.params
    check_event_counts((("appear", n_appear, MAX_FRESH, "fresh hotspots allowed (MAX_FRESH)"),
                        ("disappear + users" if n_users else "disappear", n_disappear + n_users,
                         scenario.n, "active hotspots")))
    lo, hi = event_window(scenario, window_s)
    rng = events_rng(seed)
    centres = street_points(n_appear, rng, p, _obstacles(scenario.buildings, scenario.zones, STREET_MARGIN_M))
    old = rng.choice(scenario.n, size=n_disappear + n_users, replace=False)
    times = rng.uniform(lo, hi, n_appear + n_disappear + n_users)
    events: list[Event] = []
    fresh = outdoor_users(centres, rng, p, scenario.buildings)
    for k, hid in enumerate(fresh_ids(scenario.ids, n_appear)):
        mine = fresh.hotspot == k
        events.append(Event(times[k], APPEAR, hid, centres[k], fresh.xy[mine], fresh.demand_mbit[mine]))
    redrawn = outdoor_users(scenario.centres[old[n_disappear:]], rng, p, scenario.buildings)
    events += active_events(scenario, old, times[n_appear:], n_disappear, redrawn)
    schedule = EventSchedule(tuple(events))
    schedule.check(scenario.ids, scenario)
    return schedule


__all__ = ["CITY_ENVIRONMENTS", "MIN_BUILDING_M", "STREET_MARGIN_M", "BuiltUp", "CitySpec", "city_events",
           "city_layout",
           "city_scenario", "outdoor_users", "people_in_city", "street_points"]
