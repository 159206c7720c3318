"""The mission simulator flies the shortest polylines around no-fly zones (docs/city.md, "Routes around
zones"): no flown segment enters a zone (shapely), the distance flown is the polyline's length."""

from __future__ import annotations

import numpy as np
import pytest

from uavai.experiments.zoned import zoned_mission, zoned_scenario
from uavai.mission.simulator import simulate_mission
from uavai.network.airspace import polyline_length_m, scenario_airspace
from uavai.planners.registry import make_planner


@pytest.mark.parametrize("seed", range(3))
def test_flown_polyline_avoids_the_zones(seed):
    s = zoned_scenario(12, 15, seed)
    space = scenario_airspace(s)
    assert space is not None
    res = simulate_mission(s, make_planner("optimizer"))
    wp = res.waypoints[:, 1:]
    assert space.polyline_clear(wp)
    assert res.distance_m == pytest.approx(polyline_length_m(wp), rel=1e-9)


def test_a_scenario_without_zones_flies_straight():
    s = zoned_scenario(12, 0, 1)
    assert scenario_airspace(s) is None
    res = simulate_mission(s, make_planner("optimizer"))
    stops = {tuple(s.depot), *map(tuple, s.centres)}
    assert all(tuple(w) in stops for w in res.waypoints[:, 1:])       # no corner: straight legs


@pytest.mark.parametrize("seed", range(3))
def test_replanning_mid_flight_stays_outside(seed):
    s, schedule = zoned_mission(10, 15, seed, appear=3, disappear=2, users=2)
    space = scenario_airspace(s)
    res = simulate_mission(s, make_planner("optimizer"), schedule)
    wp = res.waypoints[:, 1:]
    assert space.polyline_clear(wp)
    assert res.distance_m == pytest.approx(polyline_length_m(wp), rel=1e-9)
    assert np.all(np.diff(res.waypoints[:, 0]) >= 0)
