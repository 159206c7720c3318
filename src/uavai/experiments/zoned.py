"""Scenarios with no-fly zones for the airspace tests, benchmarks and experiments (docs/airspace.md).

:func:`zoned_scenario` draws the paper's kind of scenario (a uniform or test map, users as in
docs/model.md §1) and places ``zones`` random no-fly zones among its hotspots: rectangles, triangles
and L-shapes (non-convex) of 40-300 m a side, overlapping freely, none covering the depot or any
hotspot centre, and none walling in a hotspot (every hotspot stays reachable around them). Seeded:
the same arguments give the same scenario.
"""

from __future__ import annotations

import numpy as np

from uavai.network.city import Zone
from uavai.network.events import EventSchedule, generate_events_for
from uavai.network.scenario import Scenario, random_scenario
from uavai.params import ScenarioParams

#: Least distance (m) between a zone and a hotspot centre or the depot: hotspots are served from
#: outside the zones, with room for the flights' clearance.
MARGIN_M = 5.0


def zone_shape(rng: np.random.Generator, cx: float, cy: float, w: float, h: float) -> np.ndarray:
    """A rectangle, a triangle or an L-shape (non-convex) of half-size (w, h) about (cx, cy)."""
    kind = int(rng.integers(3))
    if kind == 0:
        p = [[cx - w, cy - h], [cx + w, cy - h], [cx + w, cy + h], [cx - w, cy + h]]
    elif kind == 1:
        p = [[cx - w, cy - h], [cx + w, cy - h * rng.uniform(0.5, 1.5)], [cx, cy + h]]
    else:
        p = [[cx - w, cy - h], [cx + w, cy - h], [cx + w, cy], [cx, cy], [cx, cy + h], [cx - w, cy + h]]
    return np.array(p, dtype=float)


def random_zones(scenario: Scenario, count: int, seed: int, *, tries: int = 200,
                 avoid: np.ndarray | None = None) -> tuple[Zone, ...]:
    """``count`` random no-fly zones for ``scenario`` (module docstring); fewer when the area is too
    full to place them (after ``tries`` proposals per zone). ``avoid`` (k, 2): more points to keep
    outside and reachable (hotspots that appear later)."""
    import shapely

    rng = np.random.default_rng([seed, 24])
    p = scenario.params
    pts = [scenario.depot[None, :], scenario.centres]
    if avoid is not None:
        pts.append(np.asarray(avoid, dtype=float).reshape(-1, 2))
    keep = shapely.points(np.vstack(pts))
    zones: list[np.ndarray] = []
    union = None
    for _ in range(count):
        for _ in range(tries):
            w, h = rng.uniform(20.0, 150.0, 2)
            cx, cy = rng.uniform(0.0, p.width_m), rng.uniform(0.0, p.height_m)
            poly = zone_shape(rng, cx, cy, w, h)
            g = shapely.Polygon(poly)
            if shapely.dwithin(g, keep, MARGIN_M).any():
                continue
            new = g if union is None else shapely.union(union, g)
            holes = [shapely.Polygon(r) for part in getattr(new, "geoms", [new]) for r in part.interiors]
            if any(shapely.intersects(hole, keep).any() for hole in holes):
                continue                               # it would wall a hotspot (or the depot) in
            zones.append(poly)
            union = new
            break
    return tuple(Zone(z, None, f"z{i}") for i, z in enumerate(zones))


def zoned_scenario(n_hotspots: int, zones: int, seed: int, *, which: str = "uniform",
                   params: ScenarioParams | None = None) -> Scenario:
    """:func:`uavai.network.scenario.random_scenario` with ``zones`` random no-fly zones among its
    hotspots (:func:`random_zones`)."""
    base = random_scenario(n_hotspots, seed, which=which, params=params)
    import dataclasses

    return dataclasses.replace(base, zones=random_zones(base, zones, seed))


def zoned_mission(n_hotspots: int, zones: int, seed: int, *, appear: int = 0, disappear: int = 0,
                  users: int = 0) -> tuple[Scenario, EventSchedule]:
    """A mission on the test map with ``zones`` random no-fly zones: the scenario and its events
    (:func:`uavai.network.events.generate_events_for`: ``appear`` hotspots appear, ``disappear``
    vanish, ``users`` change users); the zones avoid the appearing hotspots too."""
    import dataclasses

    base = random_scenario(n_hotspots, seed, which="test")
    schedule = generate_events_for(base, seed, n_appear=appear, n_disappear=disappear, n_users=users)
    later = [np.asarray(e.centre, dtype=float).reshape(1, 2) for e in schedule if e.centre is not None]
    avoid = np.vstack(later) if later else None
    return dataclasses.replace(base, zones=random_zones(base, zones, seed, avoid=avoid)), schedule


__all__ = ["MARGIN_M", "random_zones", "zoned_mission", "zoned_scenario"]
