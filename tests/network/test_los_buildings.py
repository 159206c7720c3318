"""Line of sight from the buildings (uavai.network.los_buildings; docs/city.md) and the gain given LoS."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely import affinity

from uavai.errors import ParameterError
from uavai.network.channel import (
    hotspot_sum_rates,
    los_probability,
    path_loss_db,
    path_loss_given_db,
    user_rate_given_mbps,
)
from uavai.network.channel_3gpp import los_probability as los_probability_3gpp
from uavai.network.city import Building
from uavai.network.city_maps import CitySpec, city_scenario
from uavai.network.los_buildings import los_from_buildings
from uavai.network.scenario_io import load_scenario, save_scenario, scenario_to_dict
from uavai.params import LOS_MODELS, THREEGPP_MODELS, ChannelParams


def random_buildings(rng: np.random.Generator, n: int) -> tuple[Building, ...]:
    """Rotated rectangles and L-shapes (not convex) of random heights over a 300 m square."""
    out = []
    for _ in range(n):
        x, y = rng.uniform(0, 300, 2)
        w, h = rng.uniform(5, 40, 2)
        poly = shapely.box(x, y, x + w, y + h)
        if rng.random() < 0.4:
            poly = poly.difference(shapely.box(x + w / 2, y + h / 2, x + w + 1, y + h + 1))
        poly = affinity.rotate(poly, float(rng.uniform(0, 90)), origin="centroid")
        out.append(Building(np.asarray(poly.exterior.coords)[:-1], float(rng.uniform(3, 80))))
    return tuple(out)


def blocked_by_intersection(user: np.ndarray, uav: np.ndarray, altitude: float, b: Building) -> bool:
    """Independent check: the whole ground segment's intersection with the footprint (a geometry), its
    point nearest the user at parameter t_in; the prism blocks when the segment is still under the roof
    there, z(t_in) = t_in H <= h_b."""
    poly = shapely.Polygon(b.footprint)
    if np.array_equal(user, uav):
        return bool(poly.intersects(shapely.Point(user)))
    cut = poly.intersection(shapely.LineString([user, uav]))
    if cut.is_empty:
        return False
    pts = shapely.get_coordinates(cut)
    d = uav - user
    t_in = float(np.min((pts - user) @ d / (d @ d)))
    return t_in * altitude <= b.height_m


def test_against_an_independent_shapely_check_on_random_segments() -> None:
    rng = np.random.default_rng(1)
    buildings = random_buildings(rng, 60)
    users = rng.uniform(-20, 320, size=(400, 2))
    uavs = users + rng.normal(0, 60, size=(400, 2))
    uavs[:10] = users[:10]                                    # the UAV right above the user
    for altitude in (15.0, 50.0, 120.0):
        got = los_from_buildings(users, uavs, altitude, buildings)
        want = np.array([not any(blocked_by_intersection(u, v, altitude, b) for b in buildings)
                         for u, v in zip(users, uavs, strict=True)])
        assert np.array_equal(got, want)
        assert 0.05 < got.mean() < 0.95                      # both cases occur
    # one UAV position for every user (broadcast) gives the same as repeating it
    one = los_from_buildings(users, uavs[0], 50.0, buildings)
    assert np.array_equal(one, los_from_buildings(users, np.repeat(uavs[:1], 400, axis=0), 50.0, buildings))


def test_simple_geometry() -> None:
    wall = (Building([[10, -50], [12, -50], [12, 50], [10, 50]], 20.0),)
    users = np.array([[0.0, 0.0], [11.0, 0.0], [30.0, 0.0], [0.0, 0.0]])
    uav = np.array([[20.0, 0.0], [20.0, 0.0], [20.0, 0.0], [-5.0, 0.0]])
    # behind the wall, the ray at 12 m from the user is at 12/20 H: H = 30 -> 18 m < 20 m blocked
    assert los_from_buildings(users, uav, 30.0, wall).tolist() == [False, False, True, True]
    # H = 40: the ray at x = 10 is at 20 m, exactly the roof (touching counts as blocked), x = 9.9 clears
    assert not los_from_buildings(users[:1], uav[:1], 40.0, wall)[0]
    assert los_from_buildings(users[:1], uav[:1], 40.5, wall)[0]
    assert los_from_buildings(users, uav, 30.0, ()).all()


@pytest.mark.parametrize("model", [m for m in LOS_MODELS if m != "mozaffari"])
def test_given_losses_average_to_the_laws_mean_in_db(model: str) -> None:
    p = ChannelParams(los_model=model)
    r = np.geomspace(1, 3000, 50)
    h = 100.0
    prob = (los_probability_3gpp(model, r, h) if model in THREEGPP_MODELS
            else los_probability(np.degrees(np.arctan2(h, r)), p))
    mean = prob * path_loss_given_db(r, h, True, p) + (1 - prob) * path_loss_given_db(r, h, False, p)
    np.testing.assert_allclose(mean, path_loss_db(r, h, p), rtol=1e-12)


def test_mozaffari_given_losses_average_in_linear_units() -> None:
    p = ChannelParams()
    r = np.geomspace(1, 3000, 50)
    prob = los_probability(np.degrees(np.arctan2(200.0, r)), p)
    lin = prob * 10 ** (path_loss_given_db(r, 200.0, True, p) / 10) + (1 - prob) * 10 ** (
        path_loss_given_db(r, 200.0, False, p) / 10)
    np.testing.assert_allclose(10 * np.log10(lin), path_loss_db(r, 200.0, p), rtol=1e-12)


def test_the_default_channel_ignores_the_buildings() -> None:
    s = city_scenario(30, 2)
    bare = dataclasses.replace(s, buildings=())
    assert np.array_equal(s.sum_rate_mbps, bare.sum_rate_mbps)
    assert "los_source" not in scenario_to_dict(s)["channel"]


def test_buildings_channel_in_a_city(tmp_path: Path) -> None:
    s = city_scenario(30, 2, spec=CitySpec(zones=2), channel=ChannelParams(los_source="buildings"))
    los = los_from_buildings(s.users.xy, s.centres[s.users.hotspot], s.uav.altitude_m, s.buildings)
    off = s.users.xy - s.centres[s.users.hotspot]
    rates = user_rate_given_mbps(np.hypot(*off.T), s.uav.altitude_m, los, s.channel)
    np.testing.assert_allclose(s.sum_rate_mbps, np.bincount(s.users.hotspot, rates, s.n), rtol=1e-12)
    assert 0 < los.mean() < 1
    open_field = dataclasses.replace(s, buildings=())             # no building: everyone in LoS
    all_los = user_rate_given_mbps(np.hypot(*off.T), s.uav.altitude_m, True, s.channel)
    np.testing.assert_allclose(open_field.sum_rate_mbps, np.bincount(s.users.hotspot, all_los, s.n))
    path = tmp_path / "c.json"
    save_scenario(path, s)
    back = load_scenario(path)
    assert back.channel.los_source == "buildings"
    assert np.array_equal(back.sum_rate_mbps, s.sum_rate_mbps)
    with pytest.raises(ParameterError, match="need the scenario's buildings"):
        hotspot_sum_rates(s.users.xy, s.users.hotspot, s.centres, 200.0, s.channel)
    with pytest.raises(ParameterError, match="los_source: expected one of statistical, buildings"):
        ChannelParams(los_source="walls")


def test_a_lower_uav_is_shadowed_more() -> None:
    s = city_scenario(60, 4)
    shares = [los_from_buildings(s.users.xy, s.centres[s.users.hotspot], h, s.buildings).mean()
              for h in (20.0, 50.0, 100.0, 300.0)]
    assert shares == sorted(shares) and shares[0] < shares[-1] - 0.2


def test_world_model_prior_of_a_city_channel_is_the_laws_mean() -> None:
    from uavai.learning.world_model import channel_prior
    from uavai.params import ScenarioParams, UAVParams

    scale = np.array([100.0, 1000.0])
    city = channel_prior(ScenarioParams(), UAVParams(), ChannelParams(los_source="buildings"), scale,
                         samples=40)
    law = channel_prior(ScenarioParams(), UAVParams(), ChannelParams(), scale, samples=40)
    assert np.array_equal(city[0], law[0]) and np.array_equal(city[1], law[1])
