"""Property: no flown segment of any planner enters a no-fly zone, and every length is its polyline's
(docs/airspace.md). Here 50 generated city missions; benchmarks/city.py flies 1000
with the same check (:func:`fly_and_check`)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st


def small_bundle():
    """A small world model and Q-table (200 demonstrations of the train map)."""
    from uavai.learning.demonstrations import make_demonstrations
    from uavai.learning.qlearning import train_qtable
    from uavai.learning.world_model import learn_world_model

    demos = make_demonstrations(200, 0, workers=1, progress=False)
    world = learn_world_model(demos, prior_samples=200)
    q = train_qtable(demos.words, np.random.default_rng(0), letters=world.letters)
    return SimpleNamespace(world=world, extra={"qtable": q.to_arrays()}, path="m.npz")


METHODS = ("optimizer", "ain", "ain-paper", "ql", "fleet-optimizer", "fleet-ain", "fleet-ql")


def fly_and_check(bundle, method: str, n: int, zones: int, appear: int, disappear: int, users: int,
                  seed: int, kind: str = "random") -> tuple[float, int]:
    """One city mission: every flown segment outside every zone, lengths equal (AssertionError if not);
    (largest relative length difference, segments flown). ``kind``: ``"city"``, a generated city
    (``uavai scenario --map city --zones K``, no events: the city maps take none), or ``"random"``,
    random zones on the test map with events (:func:`uavai.experiments.zoned.zoned_mission`)."""
    import shapely

    from uavai.experiments.zoned import zoned_mission
    from uavai.mission.fleet import simulate_fleet
    from uavai.mission.simulator import simulate_mission
    from uavai.network.airspace import polyline_length_m, scenario_airspace
    from uavai.network.city import blocking_polygons
    from uavai.network.city_maps import CitySpec, city_scenario
    from uavai.network.events import EventSchedule
    from uavai.planners import make_planner
    from uavai.routing import Problem

    if kind == "city":
        s, schedule = city_scenario(n, seed, spec=CitySpec(zones=zones)), EventSchedule()
    else:
        disappear = min(disappear, n)
        users = min(users, n - disappear)          # events need as many active hotspots
        s, schedule = zoned_mission(n, zones, seed, appear=appear, disappear=disappear, users=users)
    model = None if method.endswith("optimizer") else bundle
    planner = make_planner(method, model, seed=seed)
    zones_union = shapely.union_all([shapely.Polygon(p) for p in blocking_polygons(s)]) \
        if s.zones else None
    if method.startswith("fleet-"):
        res = simulate_fleet(s, np.array([s.depot, s.depot + 1.0]), planner, schedule)
        flights = [u for u in res.uavs]
    else:
        route = np.asarray(planner.plan(s), dtype=np.int64)
        p = Problem.from_scenario(s)
        worst = 0.0
        if p.flights is not None and len(route):
            poly = p.flights.route_polyline(route + 1)
            worst = abs(polyline_length_m(poly) - p.length_m(route)) / max(p.length_m(route), 1.0)
            assert worst < 1e-9, (method, seed, "planned route", worst)
        flights = [simulate_mission(s, planner, schedule)]
    worst = 0.0
    segs = 0
    for r in flights:
        wp = r.waypoints[:, 1:]
        if len(wp) >= 2 and zones_union is not None:
            lines = shapely.linestrings(np.stack([wp[:-1], wp[1:]], axis=1))
            bad = shapely.intersects(lines, zones_union)
            assert not bad.any(), (method, seed, "a segment enters a zone", wp[:-1][bad][:1])
            segs += len(lines)
        gap = abs(polyline_length_m(wp) - r.distance_m) / max(r.distance_m, 1.0)
        assert gap < 1e-9, (method, seed, "distance != polyline", gap)
        worst = max(worst, gap)
    assert scenario_airspace(s) is not None or not s.zones
    return worst, segs




@pytest.fixture(scope="module")
def bundle():
    return small_bundle()


def test_every_planner_flies_around_the_zones(bundle):
    @settings(max_examples=50, deadline=None, derandomize=True, database=None,
              suppress_health_check=list(HealthCheck))
    @given(st.sampled_from(METHODS), st.integers(3, 14), st.integers(1, 25), st.integers(0, 2),
           st.integers(0, 2), st.integers(0, 1), st.integers(0, 10_000), st.sampled_from(["random", "city"]))
    def one(method, n, zones, appear, disappear, users, seed, kind):
        fly_and_check(bundle, method, n, zones, appear, disappear, users, seed, kind)

    one()
