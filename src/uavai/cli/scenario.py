"""``uavai scenario``: draw a scenario from a map (any kind, any size, any area) and write it to a file."""

from __future__ import annotations

import click

from uavai.cli import cli
from uavai.cli._output import SEED

# Restated from uavai.network.maps so that `uavai --help` imports no numpy (a test checks they agree).
MAP_KINDS = ("test", "train", "uniform", "clustered")
MAX_MAP_HOTSPOTS = 100_000
DEFAULT_CLUSTERS = 8
DEMAND_LAWS = ("lognormal", "clusters")
MAX_DEMAND_SIGMA = 3.0
# Restated from uavai.network.city_maps (a test checks they agree).
CITY_ENVIRONMENTS = ("suburban", "urban", "dense-urban", "high-rise")


def map_options(fn=None, *, city: bool = False):
    """The map options shared by ``uavai scenario`` and ``uavai train`` (docs/scenario.md); ``city``:
    the ``city`` kind among them (docs/city.md)."""
    if fn is None:
        return lambda f: map_options(f, city=city)
    kinds = (*MAP_KINDS, "city") if city else MAP_KINDS
    options = [
        click.option("--map", "which", type=click.Choice(kinds), default="test", show_default=True,
                     help="Map kind: the paper's test map (100 hotspots, grows beyond), its train map"
                          " (50), uniform or clustered (Gaussian clusters)"
                          + (", or a generated city (a grid of buildings and streets, docs/city.md)."
                             if city else ".")),
        click.option("--map-size", "map_size", type=int, default=None,
                     help="Hotspots on the map (default: test 100, train 50, uniform/clustered: as many"
                          " as asked for).", metavar="M"),
        click.option("--area", "area", default=None, metavar="WxH",
                     help="Area in metres, e.g. 5000x3000 (default 2000x2000); the depot is at its centre."),
        click.option("--clusters", type=int, default=DEFAULT_CLUSTERS, show_default=True,
                     help="Clusters of a clustered map."),
        click.option("--cluster-sigma", "cluster_sigma", type=float, default=None, metavar="M",
                     help="Spread (standard deviation, m) of a cluster (default: 1/16 of the shorter side)."),
        click.option("--demand-sigma", "demand_sigma", type=float, default=0.0, show_default=True,
                     metavar="S", help="Demand that recurs: each place's users are Poisson(25 lambda), lambda"
                     " lognormal with this sigma and mean 1, drawn once per map (0: the paper's world;"
                     " docs/model.md)."),
        click.option("--demand-law", "demand_law", type=click.Choice(DEMAND_LAWS), default="lognormal",
                     show_default=True, help="lognormal: lambda per hotspot; clusters: one lambda per"
                     " cluster of a clustered map (busy districts)."),
    ]
    for option in reversed(options):
        fn = option(fn)
    return fn


def map_from_options(which: str, map_size: int | None, area: str | None, clusters: int,
                     cluster_sigma: float | None, demand_sigma: float = 0.0, demand_law: str = "lognormal"):
    """(MapSpec, ScenarioParams) of the map options; a bad value is one ScenarioError naming it."""
    import dataclasses

    from uavai.errors import ScenarioError
    from uavai.network.maps import MapSpec, area_params

    params = area_params(area)
    if not 0.0 <= demand_sigma <= MAX_DEMAND_SIGMA:
        raise ScenarioError(f"--demand-sigma: expected a number in [0, {MAX_DEMAND_SIGMA:g}],"
                            f" got {demand_sigma}")
    if demand_law == "clusters" and which != "clustered" and demand_sigma > 0:
        raise ScenarioError("--demand-law clusters: only a clustered map has clusters (add --map clustered)")
    if demand_sigma > 0:
        params = dataclasses.replace(params, demand_sigma=float(demand_sigma), demand_law=demand_law)
    if map_size is not None and not 1 <= map_size <= MAX_MAP_HOTSPOTS:
        raise ScenarioError(f"--map-size: expected 1..{MAX_MAP_HOTSPOTS:,}, got {map_size:,}")
    if not 1 <= clusters <= MAX_MAP_HOTSPOTS:
        raise ScenarioError(f"--clusters: expected 1..{MAX_MAP_HOTSPOTS:,}, got {clusters:,}")
    if cluster_sigma is not None and not (cluster_sigma > 0 and cluster_sigma < float("inf")):
        raise ScenarioError(f"--cluster-sigma: expected a finite number of metres > 0, got {cluster_sigma}")
    return MapSpec(which, map_size, clusters, cluster_sigma), params


@cli.command("scenario")
@click.option("--hotspots", "n_hotspots", type=int, required=True,
              help=f"Number of active hotspots (1..{MAX_MAP_HOTSPOTS:,}; at most 50 on the train map).")
@click.option("--seed", type=SEED, default=0, show_default=True,
              help="Seed of the hotspot choice and of the users.")
@map_options(city=True)
@click.option("--city-env", "city_env", type=click.Choice(CITY_ENVIRONMENTS), default="urban",
              show_default=True,
              help="--map city: the built-up area (ITU-R P.1410 alpha, beta, gamma of Al-Hourani et al."
                   " 2014; docs/city.md).")
@click.option("--zones", "n_zones", type=click.IntRange(min=0), default=0, show_default=True,
              help="--map city: no-fly zones over 1 to 3 x 1 to 3 blocks each.")
@click.option("--zone-ceiling", "zone_ceiling", type=click.FloatRange(0.0, 10000.0, min_open=True),
              default=None, metavar="M", help="--map city: the zones' ceiling, m (default: none, unbounded).")
@click.option("--city", "city_file", default=None, metavar="FILE.geojson",
              help="Your own city: buildings and no-fly zones of a GeoJSON file (docs/city.md); the hotspots"
                   " are drawn in its streets.")
@click.option("--city-units", "city_units", type=click.Choice(["lonlat", "m"]), default="lonlat",
              show_default=True, help="--city: coordinates in degrees of longitude/latitude (GeoJSON's) or in"
                                      " metres.")
@click.option("--building-height", "building_height", type=click.FloatRange(0.0, 10000.0, min_open=True),
              default=10.0, show_default=True, metavar="M",
              help="--city: the height of a building without a height or building:levels property.")
@click.option("--los-source", "los_source", type=click.Choice(["statistical", "buildings"]), default=None,
              help="Where a user's LoS comes from: the law's probability, or the segment to the UAV against"
                   " the buildings (default: buildings on a city, --map city or --city; docs/city.md).")
@click.option("--altitude", "altitude", type=click.FloatRange(0.0, 1e6, min_open=True), default=None,
              metavar="M",
              help="The UAV's flight altitude, m (default 200; written as uav.altitude_m).")
@click.option("--out", "out", required=True, metavar="FILE", help="Scenario file to write (JSON).")
@click.option("--appear", "n_appear", type=click.IntRange(min=0), default=0, show_default=True,
              help="Hotspots that appear during the mission (inactive map ones, then fresh ones).")
@click.option("--disappear", "n_disappear", type=click.IntRange(min=0), default=0, show_default=True,
              help="Active hotspots that disappear during the mission.")
@click.option("--uavs", type=click.IntRange(1, 64), default=1, show_default=True,
              help="UAVs of the fleet, all at the depot (written as the file's fleet section when > 1).")
@click.option("--users-change", "n_users", type=click.IntRange(min=0), default=0, show_default=True,
              help="Other active hotspots whose users are drawn anew during the mission.")
@click.option("--busy-share", "busy_share", type=click.FloatRange(0.0, 1.0), default=0.0, show_default=True,
              help="Busy hours: this share of the map's places is busy in a window of the mission (users x"
                   " --busy-factor), written as users-change events (docs/model.md).")
@click.option("--busy-factor", "busy_factor", type=click.FloatRange(0.0, 100.0, min_open=True), default=3.0,
              show_default=True, help="Users of a busy place in its window, times its usual.")
@click.option("--busy-window", "busy_window_s", type=click.FloatRange(0.0, 1e15, min_open=True),
              default=1800.0, show_default=True, metavar="S", help="Length of a busy window (s).")
@click.option("--busy-horizon", "busy_horizon_s", type=click.FloatRange(0.0, 1e15, min_open=True),
              default=7200.0, show_default=True, metavar="S",
              help="Busy windows start in [0, S - window] s after take-off.")
def scenario_command(n_hotspots: int, seed: int, which: str, map_size: int | None, area: str | None,
                     clusters: int, cluster_sigma: float | None, demand_sigma: float, demand_law: str,
                     city_env: str, n_zones: int, zone_ceiling: float | None, city_file: str | None,
                     city_units: str, building_height: float, los_source: str | None,
                     altitude: float | None, out: str,
                     n_appear: int, n_disappear: int, n_users: int, uavs: int,
                     busy_share: float, busy_factor: float, busy_window_s: float,
                     busy_horizon_s: float) -> None:
    """Draw N hotspots of a map with their users and write them as a scenario file."""
    from uavai.errors import ScenarioError
    from uavai.fileio import check_outputs
    from uavai.network.scenario import random_scenario
    from uavai.network.scenario_io import save_scenario

    check_outputs({"--out": out}, inputs={"--city": city_file})
    if city_file is not None:
        _geojson_command(n_hotspots, seed, which, area, city_file, city_units, building_height, los_source,
                         altitude, out,
                         {"--map-size": map_size, "--demand-sigma": demand_sigma, "--zones": n_zones,
                          "--zone-ceiling": zone_ceiling, "--busy-share": busy_share}, uavs,
                         {"--appear": n_appear, "--disappear": n_disappear, "--users-change": n_users})
        return
    if which == "city" or n_zones or zone_ceiling is not None:
        dynamics = {"--appear": n_appear, "--disappear": n_disappear, "--users-change": n_users,
                    "--busy-share": busy_share}
        _city_command(n_hotspots, seed, which, map_size, area, demand_sigma, city_env, n_zones, zone_ceiling,
                      los_source, altitude, out, dynamics, uavs)
        return
    if los_source == "buildings":
        raise ScenarioError("--los-source buildings: a city's (add --map city or --city FILE.geojson)")
    spec, params = map_from_options(which, map_size, area, clusters, cluster_sigma, demand_sigma, demand_law)
    if busy_share > 0:
        import dataclasses

        from uavai.errors import ParameterError

        if busy_horizon_s < busy_window_s:
            raise ParameterError(f"--busy-horizon: expected at least --busy-window ({busy_window_s:g} s), "
                                 f"got {busy_horizon_s:g}")
        params = dataclasses.replace(params, busy_share=busy_share, busy_factor=busy_factor,
                                     busy_window_s=busy_window_s, busy_horizon_s=busy_horizon_s)
    if not 1 <= n_hotspots <= MAX_MAP_HOTSPOTS:
        raise ScenarioError(f"--hotspots: expected 1..{MAX_MAP_HOTSPOTS:,}, got {n_hotspots:,}")
    try:
        scenario = random_scenario(n_hotspots, seed, which=spec, params=params)
    except ScenarioError as exc:
        if str(exc).startswith("hotspots:"):   # name the option the user typed
            raise ScenarioError(f"--{exc}") from None
        raise
    if altitude is not None:
        scenario = _at_altitude(scenario, altitude)
    events = None
    if n_appear or n_disappear or n_users:
        from uavai.network.events import generate_events_for

        hmap = None if which == "test" else spec.build(params, spec.size_for(n_hotspots, params))
        events = generate_events_for(scenario, seed, n_appear=n_appear, n_disappear=n_disappear,
                                     n_users=n_users, hmap=hmap,
                                     window_s=_fleet_window(scenario, uavs)).to_list()
    if busy_share > 0:
        import numpy as np

        from uavai.network.events import Event, EventSchedule, busy_events

        hmap = spec.build(params, spec.size_for(n_hotspots, params))
        gone = {e["id"] for e in events or () if e["kind"] in ("disappear", "users")}
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(6,)))
        extra = busy_events(scenario, hmap, rng, skip=gone)
        merged = [Event.from_dict(e) for e in events or ()] + extra
        sched = EventSchedule(tuple(merged))
        sched.check(scenario.ids)
        events = sched.to_list()
    from uavai.network.fleet import Fleet

    save_scenario(out, scenario, events=events, fleet=Fleet.shared(scenario.depot, uavs))
    click.echo(f"wrote {out}: {scenario.n} hotspots of the {which} map (seed {seed}),"
               f" {len(scenario.users.hotspot)} users,"
               f" total sum-rate {scenario.sum_rate_mbps.sum():,.1f} Mbit/s"
               + (f", {len(events)} events" if events else "")
               + (f", {uavs} UAVs" if uavs > 1 else ""), err=True)


def _at_altitude(scenario, altitude: float):
    """The scenario with the UAV at ``altitude`` (--altitude); a bad value is one error naming it."""
    import dataclasses

    from uavai.errors import ParameterError, ScenarioError

    try:
        uav = dataclasses.replace(scenario.uav, altitude_m=float(altitude))
        return dataclasses.replace(scenario, uav=uav)
    except (ParameterError, ScenarioError) as exc:
        raise ScenarioError(f"--altitude {altitude:g}: {exc}") from None


def _city_command(n_hotspots: int, seed: int, which: str, map_size: int | None, area: str | None,
                  demand_sigma: float, city_env: str, n_zones: int, zone_ceiling: float | None,
                  los_source: str | None, altitude: float | None, out: str, dynamics: dict[str, float],
                  uavs: int) -> None:
    """``uavai scenario --map city``: a generated city (uavai.network.city_maps, docs/city.md)."""
    from uavai.errors import ScenarioError
    from uavai.network.city_maps import CitySpec, city_scenario
    from uavai.network.fleet import Fleet
    from uavai.network.maps import area_params
    from uavai.network.scenario_io import save_scenario
    from uavai.params import ChannelParams, UAVParams

    if which != "city":
        raise ScenarioError("--zones and --zone-ceiling: a generated city's (add --map city)")
    given = [name for name, value in (("--map-size", map_size), ("--demand-sigma", demand_sigma or None),
                                      ("--busy-share", dynamics.get("--busy-share"))) if value]
    if given:
        raise ScenarioError(f"{given[0]}: not available with --map city (docs/city.md)")
    if not 1 <= n_hotspots <= MAX_MAP_HOTSPOTS:
        raise ScenarioError(f"--hotspots: expected 1..{MAX_MAP_HOTSPOTS:,}, got {n_hotspots:,}")
    params = area_params(area)
    uav = UAVParams() if altitude is None else UAVParams(altitude_m=float(altitude))
    spec = CitySpec(environment=city_env, zones=n_zones, zone_ceiling_m=zone_ceiling)
    channel = ChannelParams(los_source=los_source or "buildings")
    scenario = city_scenario(n_hotspots, seed, spec=spec, params=params, uav=uav, channel=channel)
    events = _city_events(scenario, seed, dynamics, uavs)
    save_scenario(out, scenario, events=events, fleet=Fleet.shared(scenario.depot, uavs))
    click.echo(f"wrote {out}: {scenario.n} hotspots in the streets of a generated {city_env} city (seed"
               f" {seed}), {len(scenario.buildings)} buildings, {len(scenario.zones)} zones,"
               f" {len(scenario.users.hotspot)} users,"
               f" total sum-rate {scenario.sum_rate_mbps.sum():,.1f} Mbit/s"
               + (f", {len(events)} events" if events else "")
               + (f", {uavs} UAVs" if uavs > 1 else ""), err=True)


def _city_events(scenario, seed: int, dynamics: dict[str, float], uavs: int) -> list[dict] | None:
    """The events of ``--appear`` / ``--disappear`` / ``--users-change`` among a city's buildings and
    zones (uavai.network.city_maps.city_events), as the file's list; None without any."""
    n_appear, n_disappear, n_users = (int(dynamics.get(k) or 0) for k in ("--appear", "--disappear",
                                                                          "--users-change"))
    if not (n_appear or n_disappear or n_users):
        return None
    from uavai.network.city_maps import city_events

    return city_events(scenario, seed, n_appear=n_appear, n_disappear=n_disappear, n_users=n_users,
                       window_s=_fleet_window(scenario, uavs)).to_list()


def _fleet_window(scenario, uavs: int) -> tuple[float, float] | None:
    """The events' window: the default (None) for one UAV; with K UAVs the fleet's shorter mission,
    [0, sum tau_n / K]."""
    return None if uavs == 1 else (0.0, float(scenario.service_s.sum()) / uavs)


def _geojson_command(n_hotspots: int, seed: int, which: str, area: str | None, city_file: str, units: str,
                     building_height: float, los_source: str | None, altitude: float | None, out: str,
                     others: dict[str, float | None], uavs: int, dynamics: dict[str, float]) -> None:
    """``uavai scenario --city FILE.geojson``: buildings and zones of a GeoJSON file, hotspots in its
    streets (uavai.network.city_geojson, docs/city.md)."""
    import numpy as np

    from uavai.errors import ParameterError, ScenarioError
    from uavai.network.city_geojson import free_point_near, read_geojson
    from uavai.network.city_maps import people_in_city
    from uavai.network.fleet import Fleet
    from uavai.network.scenario_io import save_scenario
    from uavai.params import ChannelParams, ScenarioParams, UAVParams

    given = [name for name, value in others.items() if value]
    if which != "test" or area is not None:
        given.insert(0, "--map" if which != "test" else "--area")
    if given:
        raise ScenarioError(f"{given[0]}: not available with --city (the city is the file's; docs/city.md)")
    if not 1 <= n_hotspots <= MAX_MAP_HOTSPOTS:
        raise ScenarioError(f"--hotspots: expected 1..{MAX_MAP_HOTSPOTS:,}, got {n_hotspots:,}")
    city = read_geojson(city_file, units=units, default_height_m=building_height,
                        margin_m=ScenarioParams().user_radius_m)
    depot = free_point_near(np.array([city.width_m / 2, city.height_m / 2]), city.buildings, city.zones,
                            city.width_m, city.height_m)
    try:
        params = ScenarioParams(width_m=city.width_m, height_m=city.height_m, depot_x=float(depot[0]),
                                depot_y=float(depot[1]))
    except ParameterError as exc:
        raise ScenarioError(f"{city_file}: the features span {city.width_m:g} x {city.height_m:g} m:"
                            f" {exc}") from None
    uav = UAVParams() if altitude is None else UAVParams(altitude_m=float(altitude))
    channel = ChannelParams(los_source=los_source or "buildings")
    scenario = people_in_city(n_hotspots, seed, city.buildings, city.zones, params=params, uav=uav,
                              channel=channel)
    events = _city_events(scenario, seed, dynamics, uavs)
    save_scenario(out, scenario, events=events, fleet=Fleet.shared(scenario.depot, uavs))
    click.echo(f"wrote {out}: {scenario.n} hotspots in the streets of {city_file} ({city.width_m:,.0f} x"
               f" {city.height_m:,.0f} m, seed {seed}), {len(scenario.buildings)} buildings,"
               f" {len(scenario.zones)} zones" + (f", {city.skipped} other features skipped" if city.skipped
                                                   else "")
               + f", {len(scenario.users.hotspot)} users, total sum-rate"
               f" {scenario.sum_rate_mbps.sum():,.1f} Mbit/s" + (f", {len(events)} events" if events else "")
               + (f", {uavs} UAVs" if uavs > 1 else ""), err=True)
