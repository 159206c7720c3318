"""Buildings and no-fly zones of a city scenario (docs/city.md).

A :class:`Building` is a prism: a footprint polygon (metres, in the scenario's area frame) extruded from
the ground to ``height_m``. A :class:`Zone` is a polygon of airspace the UAV must not enter: from the
ground to ``ceiling_m`` (None: unbounded). What the UAV at its flight altitude h must avoid
(:func:`blocking_polygons`) is

* every zone whose ceiling is None or >= h (the UAV would fly inside it), and
* every building whose height is >= h (the UAV would fly into it): at the flight altitude it is a zone.

A lower building does not bend the route (the UAV flies over it), but it shadows users: the line of
sight from the buildings (:mod:`uavai.network.los_buildings`) uses every building.

Geometry is shapely's (validity, orientation, containment); polygons are held as numpy arrays
``(k, 2)``, counter-clockwise, not closed (the first vertex is not repeated).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Point, Polygon
from shapely.geometry.polygon import orient
from shapely.validation import explain_validity

from uavai.errors import ScenarioError

#: Tallest building or zone ceiling accepted, m (the Burj Khalifa is 828 m).
MAX_HEIGHT_M = 10_000.0
#: Most buildings plus zones of one scenario (docs/limits.md): a large city's centre, checked in seconds.
MAX_FEATURES = 200_000


def _label(kind: str, index: int | None, ident: str | None) -> str:
    """``building 3 ('b12')`` / ``zone 0`` / ``building 'b12'``: how a message names a feature."""
    where = kind if index is None else f"{kind} {index}"
    return f"{where} ({ident!r})" if ident else where


def polygon_array(points: Any, what: str) -> np.ndarray:
    """``points`` as a validated polygon ``(k, 2)`` float array, counter-clockwise, not closed.

    A closing vertex equal to the first is dropped. Raises :class:`ScenarioError` naming ``what`` for
    fewer than 3 distinct vertices, a non-finite coordinate, or a polygon shapely finds invalid
    (self-intersecting, zero area)."""
    try:
        arr = np.array(points, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(f"{what}: expected a list of [x, y] vertices") from None
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ScenarioError(f"{what}: expected a list of [x, y] vertices, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ScenarioError(f"{what}: a vertex is not a finite number")
    if len(arr) >= 2 and np.array_equal(arr[0], arr[-1]):
        arr = arr[:-1]
    if len(arr) < 3:
        raise ScenarioError(f"{what}: {len(arr)} vertices; a polygon needs at least 3")
    poly = Polygon(arr)
    if not poly.is_valid:
        reason = explain_validity(poly)
        if reason.startswith("Self-intersection"):
            reason = "self-intersecting " + reason[len("Self-intersection"):].strip()
        raise ScenarioError(f"{what}: not a simple polygon: {reason}")
    if poly.area <= 0.0:
        raise ScenarioError(f"{what}: the polygon has no area")
    coords = np.asarray(orient(poly, sign=1.0).exterior.coords, dtype=float)[:-1]
    coords.setflags(write=False)
    return coords


def _height(value: Any, what: str, *, lo_open: bool = True) -> float:
    try:
        h = float(value)
    except (TypeError, ValueError):
        raise ScenarioError(f"{what}: expected a number, got {value!r}") from None
    if not np.isfinite(h) or h <= 0.0 or h > MAX_HEIGHT_M:
        raise ScenarioError(f"{what}: {value!r} m; expected a finite number > 0 and <= {MAX_HEIGHT_M:g}")
    return h


@dataclass(frozen=True, eq=False)
class Building:
    """A building: ``footprint`` (k, 2) m, counter-clockwise, not closed (normalised on construction),
    extruded from the ground to ``height_m`` > 0. ``id``: an optional name for messages."""

    footprint: np.ndarray
    height_m: float
    id: str | None = None

    def __post_init__(self) -> None:
        what = _label("building", None, self.id)
        object.__setattr__(self, "footprint", polygon_array(self.footprint, f"{what}: footprint"))
        object.__setattr__(self, "height_m", _height(self.height_m, f"{what}: height_m"))

    @property
    def polygon(self) -> Polygon:
        return Polygon(self.footprint)

    def blocks(self, altitude_m: float) -> bool:
        """The UAV at ``altitude_m`` cannot fly over it (height >= altitude)."""
        return self.height_m >= altitude_m

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {} if self.id is None else {"id": self.id}
        out["footprint"] = self.footprint.tolist()
        out["height_m"] = self.height_m
        return out


@dataclass(frozen=True, eq=False)
class Zone:
    """A no-fly zone: ``polygon`` (k, 2) m, counter-clockwise, not closed (normalised on construction),
    from the ground to ``ceiling_m`` (None: no ceiling). It blocks the UAV at altitude h when
    ``ceiling_m`` is None or >= h. ``id``: an optional name for messages."""

    polygon: np.ndarray
    ceiling_m: float | None = None
    id: str | None = None

    def __post_init__(self) -> None:
        what = _label("zone", None, self.id)
        object.__setattr__(self, "polygon", polygon_array(self.polygon, f"{what}: polygon"))
        if self.ceiling_m is not None:
            object.__setattr__(self, "ceiling_m", _height(self.ceiling_m, f"{what}: ceiling_m"))

    @property
    def shape(self) -> Polygon:
        return Polygon(self.polygon)

    def blocks(self, altitude_m: float) -> bool:
        """The UAV at ``altitude_m`` would be inside it (no ceiling, or ceiling >= altitude)."""
        return self.ceiling_m is None or self.ceiling_m >= altitude_m

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {} if self.id is None else {"id": self.id}
        out["polygon"] = self.polygon.tolist()
        if self.ceiling_m is not None:
            out["ceiling_m"] = self.ceiling_m
        return out


def as_features(buildings: Any, zones: Any) -> tuple[tuple[Building, ...], tuple[Zone, ...]]:
    """``buildings`` and ``zones`` as tuples, each item checked to be a :class:`Building` / :class:`Zone`."""
    b, z = tuple(buildings or ()), tuple(zones or ())
    if len(b) + len(z) > MAX_FEATURES:
        raise ScenarioError(f"{len(b):,} buildings and {len(z):,} zones; at most {MAX_FEATURES:,} in all")
    for i, item in enumerate(b):
        if not isinstance(item, Building):
            raise ScenarioError(f"building {i}: expected a Building, got {type(item).__name__}")
    for i, item in enumerate(z):
        if not isinstance(item, Zone):
            raise ScenarioError(f"zone {i}: expected a Zone, got {type(item).__name__}")
    return b, z


def blocking_features(buildings: Sequence[Building], zones: Sequence[Zone], altitude_m: float
                      ) -> list[tuple[str, int, Building | Zone]]:
    """``(kind, index, feature)`` of every zone and building the UAV at ``altitude_m`` must avoid:
    zones first, then buildings, each in order."""
    out: list[tuple[str, int, Building | Zone]] = [
        ("zone", i, z) for i, z in enumerate(zones) if z.blocks(altitude_m)]
    out += [("building", i, b) for i, b in enumerate(buildings) if b.blocks(altitude_m)]
    return out


def blocking_polygons(scenario: Any) -> list[np.ndarray]:
    """The polygons (k, 2) the UAV of ``scenario`` (a :class:`~uavai.network.scenario.Scenario`, which
    imports this module) at its altitude must not enter: every zone with no ceiling or a ceiling >= the
    flight altitude, then every building at least as tall as it."""
    return [f.polygon if isinstance(f, Zone) else f.footprint
            for _, _, f in blocking_features(scenario.buildings, scenario.zones, scenario.uav.altitude_m)]


def check_city(depot: np.ndarray, ids: Sequence[str], centres: np.ndarray,
               buildings: Sequence[Building], zones: Sequence[Zone], altitude_m: float) -> None:
    """Raise one :class:`ScenarioError` naming the feature for: the depot inside (or on the edge of) a
    zone or a building; a hotspot centre inside a building or inside a zone that blocks the UAV at
    ``altitude_m``. Vectorised over hotspots (shapely 2's ``covers``)."""
    pt = Point(float(depot[0]), float(depot[1]))
    for kind, feats in (("zone", zones), ("building", buildings)):
        for i, f in enumerate(feats):
            if (f.shape if isinstance(f, Zone) else f.polygon).covers(pt):
                raise ScenarioError(f"{_label(kind, i, f.id)} covers the depot"
                                    f" ({depot[0]:g}, {depot[1]:g})")
    if not len(centres):
        return
    points = shapely.points(np.asarray(centres, dtype=float))
    checks = [("building", i, b) for i, b in enumerate(buildings)]
    checks += [("zone", i, z) for i, z in enumerate(zones) if z.blocks(altitude_m)]
    if not checks:
        return
    polys = np.empty(len(checks), dtype=object)
    polys[:] = [f.polygon if kind == "building" else f.shape for kind, _, f in checks]
    # (point, feature) pairs with the point in the closed polygon, from one STRtree query
    hit_point, hit_feature = shapely.STRtree(polys).query(points, predicate="intersects")
    if len(hit_point):
        first = np.lexsort((hit_point, hit_feature))[0]          # the first feature, then the first hotspot
        k, (kind, i, f) = int(hit_point[first]), checks[int(hit_feature[first])]
        extra = "" if kind == "building" else f" (it blocks the UAV at {altitude_m:g} m)"
        raise ScenarioError(f"hotspot {ids[k]!r} at ({centres[k][0]:g}, {centres[k][1]:g}) is inside"
                            f" {_label(kind, i, f.id)}{extra}")


__all__ = ["MAX_FEATURES", "MAX_HEIGHT_M", "Building", "Zone", "as_features", "blocking_features",
           "blocking_polygons", "check_city", "polygon_array"]
