"""The line of sight from the buildings at city scale (docs/city.md): CPU of the LoS of every user of a
generated urban city (ITU-R P.1410 urban parameters) at the default altitude, for growing areas.

    python benchmarks/los_buildings.py [--repeats 3]

Reference beside it, in the same run: the straightforward vectorised shapely test without a spatial
index (every user's shortened segment against every building, one ``shapely.intersects`` call on all
pairs), on the smallest cities only (it grows as users x buildings); both must agree user for user.
Target (ours): 20,000 users among 10,000 buildings in under 1 s of CPU.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import shapely

from uavai.network.city_maps import city_scenario
from uavai.network.los_buildings import los_of_hotspots
from uavai.params import ScenarioParams

SIDES_M = (1000.0, 2000.0, 3000.0, 4500.0)
BRUTE_UP_TO = 1000.0


def brute_force(xy: np.ndarray, uav: np.ndarray, altitude: float, buildings) -> np.ndarray:
    """Every (user, building) pair at once: the segment's part under the roof against the footprint."""
    polys = np.array([shapely.Polygon(b.footprint) for b in buildings], dtype=object)
    heights = np.array([b.height_m for b in buildings])
    t = np.minimum(heights / altitude, 1.0)                                   # (B,)
    ends = xy[:, None, :] + t[None, :, None] * (uav - xy)[:, None, :]       # (U, B, 2)
    starts = np.broadcast_to(xy[:, None, :], ends.shape)
    segs = shapely.linestrings(np.stack([starts, ends], axis=2).reshape(-1, 2, 2))
    hit = shapely.intersects(segs, np.broadcast_to(polys, (len(xy), len(polys))).reshape(-1))
    return ~hit.reshape(len(xy), len(polys)).any(axis=1)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    print(f"{'area':>12} {'buildings':>9} {'users':>7} {'LoS share':>9} {'CPU (ms), STRtree':>18}"
          f" {'CPU (ms), all pairs':>19} {'agree':>6}")
    for side in SIDES_M:
        params = ScenarioParams(width_m=side, height_m=side, depot_x=side / 2, depot_y=side / 2)
        n = max(10, int(200 * (side / 2000.0) ** 2))                        # 200 hotspots per 4 km^2
        s = city_scenario(n, 0, params=params)
        u = s.users
        uav = s.centres[u.hotspot]
        times, los = [], None
        for _ in range(args.repeats):
            start = time.process_time()
            los = los_of_hotspots(u.xy, u.hotspot, s.centres, s.uav.altitude_m, s.buildings)
            times.append(time.process_time() - start)
        brute, agree = "-", "-"
        if side <= BRUTE_UP_TO:
            start = time.process_time()
            ref = brute_force(u.xy, uav, s.uav.altitude_m, s.buildings)
            brute = f"{1000 * (time.process_time() - start):.0f}"
            agree = "yes" if np.array_equal(ref, los) else "NO"
        print(f"{side / 1000:5.1f} x {side / 1000:3.1f} km {len(s.buildings):9,d} {len(u.hotspot):7,d}"
              f" {los.mean():9.3f} {1000 * statistics.median(times):18.1f} {brute:>19} {agree:>6}")


if __name__ == "__main__":
    main()
