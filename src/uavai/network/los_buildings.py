"""Line of sight from the buildings (docs/city.md, "Line of sight from the buildings").

A user is in LoS of the UAV when the straight segment from the user (on the ground, height
``user_height_m``, default 0: the channel laws measure the distance from the ground) to the UAV (at
``altitude_m`` over its position) crosses no building prism (footprint x [0, height]). A user inside a
footprint is indoors: NLoS. A segment that only touches a wall or a roof edge counts as crossing it.

The test is exact: along the segment the height rises linearly, z(t) = h_u + t (H - h_u), t in [0, 1];
it is below the roof of a building of height h_b exactly for t < t_b = (h_b - h_u) / (H - h_u). So the
prism blocks the segment exactly when the ground projection of its part t in [0, min(t_b, 1)] meets the
footprint. Candidates come from a shapely STRtree over the footprints queried with the whole projected
segments (vectorised, shapely 2); each candidate pair is then one vectorised ``intersects`` of the
shortened segment with the footprint.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np
import shapely

from uavai.network.city import Building

#: Height of a ground user, m (the path-loss laws measure d from the ground: docs/channel.md).
USER_HEIGHT_M = 0.0


@lru_cache(maxsize=8)
def _index(buildings: tuple[Building, ...]) -> tuple[np.ndarray, np.ndarray, shapely.STRtree]:
    polys = np.empty(len(buildings), dtype=object)
    polys[:] = [shapely.Polygon(b.footprint) for b in buildings]     # footprints of any vertex count
    shapely.prepare(polys)
    return polys, np.array([b.height_m for b in buildings]), shapely.STRtree(polys)


def _segments(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Ground segments a -> b as shapely geometries (a point where a == b)."""
    same = np.all(a == b, axis=1)
    out = np.empty(len(a), dtype=object)
    if (~same).any():
        out[~same] = shapely.linestrings(np.stack([a[~same], b[~same]], axis=1))
    if same.any():
        out[same] = shapely.points(a[same])
    return out


def los_from_buildings(user_xy: np.ndarray, uav_xy: np.ndarray, altitude_m: float,
                       buildings: Sequence[Building], *, user_height_m: float = USER_HEIGHT_M) -> np.ndarray:
    """LoS (bool, (U,)) of each user at ``user_xy`` (U, 2) seen from the UAV at ``uav_xy`` (U, 2) or (2,)
    and ``altitude_m``: True when the segment crosses no building prism (module docstring)."""
    user = np.asarray(user_xy, dtype=float).reshape(-1, 2)
    uav = np.broadcast_to(np.asarray(uav_xy, dtype=float), user.shape)
    los = np.ones(len(user), dtype=bool)
    buildings = tuple(buildings)
    if not buildings or not len(user):
        return los
    if altitude_m <= user_height_m:
        raise ValueError(f"altitude {altitude_m:g} m: expected above the user height {user_height_m:g} m")
    polys, heights, tree = _index(buildings)
    seg_idx, bld_idx = tree.query(_segments(user, uav), predicate="intersects")
    if not len(seg_idx):
        return los
    t_b = (heights[bld_idx] - user_height_m) / (altitude_m - user_height_m)
    whole = t_b >= 1.0                   # the roof is at or above the UAV: the whole segment is under it
    blocked = whole.copy()
    part = ~whole & (t_b > 0.0)
    if part.any():
        s = seg_idx[part]
        ends = user[s] + t_b[part, None] * (uav[s] - user[s])
        blocked[part] = shapely.intersects(_segments(user[s], ends), polys[bld_idx[part]])
    los[np.unique(seg_idx[blocked])] = False
    return los


def los_of_hotspots(user_xy: np.ndarray, user_hotspot: np.ndarray, centres: np.ndarray, altitude_m: float,
                    buildings: Sequence[Building]) -> np.ndarray:
    """LoS of every user with the UAV over its hotspot's centre (as it hovers while serving it)."""
    user = np.asarray(user_xy, dtype=float).reshape(-1, 2)
    return los_from_buildings(user, np.asarray(centres, dtype=float).reshape(-1, 2)[user_hotspot],
                              altitude_m, buildings)


__all__ = ["USER_HEIGHT_M", "los_from_buildings", "los_of_hotspots"]
