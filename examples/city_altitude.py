"""The altitude in a city: the line of sight from the buildings against the statistical laws.

A generated urban city (``uavai scenario --map city --hotspots 200 --seed 0``: 2 x 2 km, 1936 buildings
of ITU-R P.1410's urban parameters, about 5000 users in the streets). For each flight altitude h, with
the UAV over each hotspot's centre as it serves it: the share of users in LoS by the buildings
(uavai.network.los_buildings), the mean P_LoS of the same users under Mozaffari's law (the paper's),
Al-Hourani's urban law and ITU-R P.1410-5's own formula for the built-up area the city was drawn from
(§2.1.5: P_LoS = prod_i [1 - exp(-h_i^2 / (2 gamma^2))] over the floor(r sqrt(alpha beta)) buildings
the ground distance r crosses, h_i the ray's height at the i-th); and the scenario's total sum-rate
(eq. 1) with each LoS source. Writes ``city_altitude.png`` and prints the table::

    python examples/city_altitude.py --out DIR
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from pathlib import Path

import numpy as np

from uavai.network.channel import los_probability
from uavai.network.city_maps import CITY_ENVIRONMENTS, CitySpec, city_scenario
from uavai.network.los_buildings import los_of_hotspots
from uavai.params import ChannelParams, UAVParams

ALTITUDES = (10.0, 20.0, 30.0, 50.0, 75.0, 100.0, 150.0, 200.0, 300.0, 500.0)


def p1410_los(r_m: np.ndarray, h_uav: float, alpha: float, beta: float, gamma: float) -> np.ndarray:
    """ITU-R P.1410-5 §2.1.5, a ground user at horizontal distance r of the UAV at h_uav."""
    out = np.ones(len(r_m))
    for k, r in enumerate(r_m):
        n = math.floor(r / 1000.0 * math.sqrt(alpha * beta))
        if n:
            hi = h_uav - (np.arange(n) + 0.5) / n * h_uav
            out[k] = float(np.prod(1.0 - np.exp(-hi ** 2 / (2.0 * gamma ** 2))))
    return out


def main(argv: list[str] | None = None) -> list[dict[str, float]]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("."))
    ap.add_argument("--hotspots", type=int, default=200)
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    bu = CITY_ENVIRONMENTS["urban"]
    base = city_scenario(args.hotspots, 0, spec=CitySpec(environment="urban"))
    u = base.users
    r = np.hypot(*(u.xy - base.centres[u.hotspot]).T)
    rows = []
    for h in ALTITUDES:
        start = time.process_time()
        los = los_of_hotspots(u.xy, u.hotspot, base.centres, h, base.buildings)
        cpu = time.process_time() - start
        theta = np.degrees(np.arctan2(h, r))
        uav = UAVParams(altitude_m=h)
        rate = {}
        for name, chan in (("statistical", ChannelParams()),
                           ("buildings", ChannelParams(los_source="buildings")),
                           ("urban law", ChannelParams(los_model="urban")),
                           ("urban, buildings", ChannelParams(los_model="urban", los_source="buildings"))):
            rate[name] = float(dataclasses.replace(base, uav=uav, channel=chan).sum_rate_mbps.sum())
        rows.append({"altitude_m": h, "los_buildings": float(los.mean()),
                     "los_mozaffari": float(los_probability(theta, ChannelParams()).mean()),
                     "los_urban_law": float(los_probability(theta, ChannelParams(los_model="urban")).mean()),
                     "los_p1410": float(p1410_los(r, h, bu.alpha, bu.beta, bu.gamma_m).mean()),
                     "cpu_s": cpu, **{f"rate_{k}": v for k, v in rate.items()}})
    print(f"{len(base.buildings)} buildings, {len(u.hotspot)} users, {base.n} hotspots")
    print(f"{'h (m)':>6} {'LoS bld':>8} {'Mozaff.':>8} {'urban':>8} {'P.1410':>8} {'cpu ms':>7}"
          f" {'R stat':>9} {'R bld':>9} {'R urb':>9} {'R urb,bld':>9}  (total sum-rate, Mbit/s)")
    for x in rows:
        print(f"{x['altitude_m']:6.0f} {x['los_buildings']:8.3f} {x['los_mozaffari']:8.3f}"
              f" {x['los_urban_law']:8.3f} {x['los_p1410']:8.3f} {1000 * x['cpu_s']:7.1f}"
              f" {x['rate_statistical']:9.0f} {x['rate_buildings']:9.0f} {x['rate_urban law']:9.0f}"
              f" {x['rate_urban, buildings']:9.0f}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    hs = [x["altitude_m"] for x in rows]
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    a.plot(hs, [x["los_buildings"] for x in rows], "o-", color="C0", label="from the buildings (exact)")
    a.plot(hs, [x["los_urban_law"] for x in rows], "s--", color="C1", label="Al-Hourani urban law")
    a.plot(hs, [x["los_p1410"] for x in rows], "^--", color="C2", label="ITU-R P.1410 formula")
    a.plot(hs, [x["los_mozaffari"] for x in rows], "d:", color="C3", label="Mozaffari law (paper)")
    a.set(xscale="log", xlabel="altitude (m)", ylabel="share of users in LoS", ylim=(0, 1.02),
          title="LoS of the users under the UAV")
    a.legend(fontsize=8)
    b.plot(hs, [x["rate_buildings"] for x in rows], "o-", color="C0",
           label="Mozaffari losses, LoS from buildings")
    b.plot(hs, [x["rate_statistical"] for x in rows], "d:", color="C3", label="Mozaffari law (paper)")
    b.plot(hs, [x["rate_urban, buildings"] for x in rows], "o--", color="C0",
           label="urban losses, LoS from buildings")
    b.plot(hs, [x["rate_urban law"] for x in rows], "s--", color="C1", label="Al-Hourani urban law")
    b.set(xscale="log", xlabel="altitude (m)", ylabel="total sum-rate (Mbit/s)",
          title=f"sum-rate of {base.n} hotspots")
    b.legend(fontsize=8)
    fig.suptitle(f"generated urban city, {len(base.buildings)} buildings, {len(u.hotspot)} users",
                 fontsize=10)
    fig.tight_layout()
    path = args.out / "city_altitude.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"wrote {path}")
    return rows


if __name__ == "__main__":
    main()
