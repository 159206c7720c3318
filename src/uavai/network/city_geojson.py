"""A city from a GeoJSON file: building footprints and no-fly zones (docs/city.md, "Your own city").

GeoJSON (RFC 7946) is what OpenStreetMap tools export (e.g. overpass turbo, osmium, QGIS). Every
feature with a Polygon or MultiPolygon geometry is read as

* a **no-fly zone** when its property ``no_fly`` is true; its ceiling from ``ceiling_m`` (none:
  unbounded);
* a **building** when it has a ``building`` or a ``height`` property (OpenStreetMap's tags): its
  height is ``height`` (metres, a number or a text such as ``"12"`` or ``"12 m"``), else
  ``building:levels`` x :data:`LEVEL_M`, else the default height;

any other feature (roads, points, parks) is skipped and counted. A feature is named in messages and
in the scenario by its ``id`` (the feature's, else the property ``id``, else ``name``). A
MultiPolygon gives one building or zone per part; holes (courtyards) are filled. Coordinates are
longitude/latitude in degrees (RFC 7946, WGS 84) by default, projected to metres with the local
equirectangular projection about the centre of the features' bounding box
(:func:`lonlat_to_metres`), or already in metres (``units="m"``). The area of the scenario is the
features' bounding box grown by the user radius on every side (rounded up to whole metres), shifted
to start at (0, 0).
"""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely

from uavai.errors import ScenarioError
from uavai.network.city import MAX_HEIGHT_M, Building, Zone, polygon_array
from uavai.network.scenario_json import read_text

#: Mean Earth radius R1 of the IUGG, m (Moritz, "Geodetic Reference System 1980", J. Geodesy 74, 2000).
EARTH_RADIUS_M = 6_371_008.8
#: Height of a storey, m, for a building with ``building:levels`` but no ``height`` (our choice: 3 m).
LEVEL_M = 3.0
#: Height of a building with neither ``height`` nor ``building:levels``, m (our choice).
DEFAULT_HEIGHT_M = 10.0
#: Most features read from one file.
MAX_FEATURES = 200_000
_NUMBER = re.compile(r"^\s*([0-9]+(?:\.[0-9]*)?|\.[0-9]+)\s*(m|meters|metres)?\s*$", re.IGNORECASE)


@dataclass(frozen=True, eq=False)
class GeoCity:
    """What a GeoJSON file gives: buildings and zones in metres of an area ``width_m`` x ``height_m``
    starting at (0, 0), and the number of features skipped."""

    buildings: tuple[Building, ...]
    zones: tuple[Zone, ...]
    width_m: float
    height_m: float
    skipped: int


def lonlat_to_metres(lonlat: np.ndarray, origin: tuple[float, float]) -> np.ndarray:
    """Local equirectangular projection about ``origin`` (lon0, lat0), degrees to metres:
    x = R cos(lat0) (lon - lon0), y = R (lat - lat0), angles in radians, R = :data:`EARTH_RADIUS_M`.
    Over a city (a few km) its distances are within a fraction of a per cent of the geodesic ones
    (tested against the haversine distance)."""
    lon0, lat0 = origin
    ll = np.radians(np.asarray(lonlat, dtype=float))
    x = EARTH_RADIUS_M * math.cos(math.radians(lat0)) * (ll[:, 0] - math.radians(lon0))
    y = EARTH_RADIUS_M * (ll[:, 1] - math.radians(lat0))
    return np.column_stack([x, y])


def _height(props: dict[str, Any], default_m: float, what: str) -> float:
    def number(key: str) -> float | None:
        value = props.get(key)
        if value is None:
            return None
        if isinstance(value, bool):
            raise ScenarioError(f"{what}: property {key!r}: expected a number, got {json.dumps(value)}")
        if isinstance(value, int | float):
            out = float(value)
        else:
            m = _NUMBER.match(str(value))
            if not m:
                raise ScenarioError(f"{what}: property {key!r}: expected a number of metres, got"
                                    f" {json.dumps(value)}")
            out = float(m.group(1))
        if not (math.isfinite(out) and 0 < out <= MAX_HEIGHT_M):
            raise ScenarioError(f"{what}: property {key!r}: expected a number in (0, {MAX_HEIGHT_M:g}],"
                                f" got {json.dumps(value)}")
        return out
    h = number("height")
    if h is not None:
        return h
    levels = number("building:levels")
    return default_m if levels is None else min(MAX_HEIGHT_M, levels * LEVEL_M)


def _rings(geometry: Any, what: str) -> list[Any] | None:
    """The outer rings of a Polygon or MultiPolygon geometry; None for any other type."""
    if not isinstance(geometry, dict):
        return None
    kind, coords = geometry.get("type"), geometry.get("coordinates")
    if kind not in ("Polygon", "MultiPolygon"):
        return None
    if not isinstance(coords, list) or not coords:
        raise ScenarioError(f"{what}: geometry: a {kind} needs a non-empty list of coordinates")
    parts = [coords] if kind == "Polygon" else coords
    rings = []
    for part in parts:
        if not isinstance(part, list) or not part:
            raise ScenarioError(f"{what}: geometry: a polygon needs a list of rings")
        rings.append(part[0])
    return rings


def _vertices(ring: Any, what: str) -> np.ndarray:
    try:
        arr = np.array(ring, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(f"{what}: geometry: coordinates must be [x, y] numbers") from None
    if arr.ndim != 2 or arr.shape[1] < 2:
        raise ScenarioError(f"{what}: geometry: coordinates must be [x, y] numbers")
    if not np.isfinite(arr).all():
        raise ScenarioError(f"{what}: geometry: a coordinate is not a finite number")
    return arr[:, :2]


def read_geojson(path: str | os.PathLike, *, units: str = "lonlat",
                 default_height_m: float = DEFAULT_HEIGHT_M, margin_m: float = 100.0) -> GeoCity:
    """The buildings and zones of a GeoJSON file (module docstring). ``units``: ``"lonlat"`` (RFC 7946)
    or ``"m"``. Every problem is one :class:`ScenarioError` ``<file>: features[i] ('id'): <problem>``."""
    if units not in ("lonlat", "m"):
        raise ScenarioError(f"units: expected 'lonlat' or 'm', got {units!r}")
    text, source = read_text(path)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ScenarioError(f"{source}: not valid JSON: {exc.msg} at line {exc.lineno}"
                            f" column {exc.colno}") from None
    except RecursionError:
        raise ScenarioError(f"{source}: JSON nested too deeply") from None
    if isinstance(data, dict) and data.get("type") == "Feature":
        features = [data]
    elif isinstance(data, dict) and data.get("type") == "FeatureCollection":
        features = data.get("features")
        if not isinstance(features, list):
            raise ScenarioError(f"{source}: features: expected a list")
    else:
        raise ScenarioError(f"{source}: expected a GeoJSON FeatureCollection or Feature")
    if len(features) > MAX_FEATURES:
        raise ScenarioError(f"{source}: {len(features):,} features; at most {MAX_FEATURES:,}")
    items: list[tuple[str, str, str | None, np.ndarray, float | None]] = []   # kind, what, id, ring, h
    skipped = 0
    for i, f in enumerate(features):
        what = f"{source}: features[{i}]"
        if not isinstance(f, dict) or f.get("type") != "Feature":
            raise ScenarioError(f"{what}: expected a GeoJSON Feature")
        props = f.get("properties") or {}
        if not isinstance(props, dict):
            raise ScenarioError(f"{what}: properties: expected an object")
        ident = f.get("id", props.get("id", props.get("name")))
        ident = None if ident is None else str(ident)
        if ident:
            what += f" ({ident!r})"
        rings = _rings(f.get("geometry"), what)
        no_fly = props.get("no_fly", False)
        if not isinstance(no_fly, bool):
            raise ScenarioError(f"{what}: property 'no_fly': expected true or false,"
                                f" got {json.dumps(no_fly)}")
        building = "building" in props or "height" in props
        if rings is None or not (no_fly or building):
            if no_fly:
                raise ScenarioError(f"{what}: a no-fly zone needs a Polygon or MultiPolygon geometry")
            skipped += 1
            continue
        if no_fly:
            ceiling = props.get("ceiling_m")
            value: float | None = None if ceiling is None else _ceiling(ceiling, what)
        else:
            value = _height(props, default_height_m, what)
        for k, ring in enumerate(rings):
            name = ident if len(rings) == 1 or ident is None else f"{ident}#{k}"
            part = what if len(rings) == 1 else f"{what} part {k}"
            items.append(("zone" if no_fly else "building", part, name, _vertices(ring, part), value))
    if not items:
        raise ScenarioError(f"{source}: no building or no-fly zone (a Polygon feature with a building,"
                            " height or no_fly property; docs/city.md)")
    everything = np.concatenate([v for *_, v, _ in items])
    if units == "lonlat":
        if (np.abs(everything[:, 0]) > 180).any() or (np.abs(everything[:, 1]) > 90).any():
            raise ScenarioError(f"{source}: coordinates beyond longitude/latitude range; a file in metres"
                                " needs --city-units m")
        lo, hi = everything.min(axis=0), everything.max(axis=0)
        origin = (float((lo[0] + hi[0]) / 2), float((lo[1] + hi[1]) / 2))
        items = [(k, w, n, lonlat_to_metres(v, origin), h) for k, w, n, v, h in items]
        everything = np.concatenate([v for *_, v, _ in items])
    lo, hi = everything.min(axis=0), everything.max(axis=0)
    shift = margin_m - lo
    width, height = (math.ceil(v) for v in (hi - lo + 2 * margin_m).tolist())   # whole metres
    buildings, zones = [], []
    for kind, what, name, ring, value in items:
        poly = polygon_array(ring + shift, f"{what}: geometry")
        if kind == "zone":
            zones.append(Zone(poly, value, name))
        else:
            buildings.append(Building(poly, float(value), name))
    return GeoCity(tuple(buildings), tuple(zones), float(width), float(height), skipped)


def _ceiling(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not (
            math.isfinite(value) and 0 < value <= MAX_HEIGHT_M):
        raise ScenarioError(f"{what}: property 'ceiling_m': expected a number in (0, {MAX_HEIGHT_M:g}],"
                            f" got {json.dumps(value)}")
    return float(value)


def free_point_near(target: np.ndarray, buildings: tuple[Building, ...], zones: tuple[Zone, ...],
                    width_m: float, height_m: float, step_m: float = 2.0, reach_m: float = 2000.0
                    ) -> np.ndarray:
    """``target`` if it lies outside every building and zone, else the nearest point outside them of a
    lattice of ``step_m`` around it (within ``reach_m``, inside the area): where a depot can stand."""
    polys = [shapely.Polygon(b.footprint) for b in buildings] + [shapely.Polygon(z.polygon) for z in zones]
    geom = shapely.union_all(polys)
    shapely.prepare(geom)
    t = np.asarray(target, dtype=float)
    if not shapely.intersects_xy(geom, t[0], t[1]):
        return t
    for radius in (50.0, 200.0, reach_m):
        g = np.arange(-radius, radius + step_m / 2, step_m)
        cand = t + np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
        inside = (cand[:, 0] >= 0) & (cand[:, 0] <= width_m) & (cand[:, 1] >= 0) & (cand[:, 1] <= height_m)
        cand = cand[inside]
        free = cand[~shapely.intersects_xy(geom, cand[:, 0], cand[:, 1])]
        if len(free):
            return free[np.argmin(np.hypot(*(free - t).T))]
    raise ScenarioError(f"no free point for the depot within {reach_m:g} m of the area's centre")


__all__ = ["DEFAULT_HEIGHT_M", "EARTH_RADIUS_M", "LEVEL_M", "GeoCity", "free_point_near", "lonlat_to_metres",
           "read_geojson"]
