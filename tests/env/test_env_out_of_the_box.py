"""The environments out of the box: refused at construction when no reset could work, masks from
construction, the mask given to policies that take one, scaled observations and rewards."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import uavai.env  # noqa: F401 - registers the ids
from uavai.env import PolicyPlanner
from uavai.env.hotspot_tour import DynamicMissionEnv, HotspotTourEnv, reference_tour_s
from uavai.errors import ParameterError
from uavai.network.scenario import random_scenario


@pytest.mark.parametrize("kwargs", [{"n_hotspots": 92}, {"n_hotspots": 100},
                                    {"n_hotspots": 10, "max_hotspots": 10}])
def test_a_dynamic_mission_that_no_reset_could_fly_is_refused_at_construction(kwargs) -> None:
    with pytest.raises(ParameterError, match="raise max_hotspots"):
        gym.make("uavai/DynamicMission-v0", **kwargs)


def test_the_largest_dynamic_mission_that_fits_resets() -> None:
    env = gym.make("uavai/DynamicMission-v0", n_hotspots=91)        # 91 + 9 appearing = 100 slots
    env.reset(seed=0)
    env = gym.make("uavai/DynamicMission-v0", n_hotspots=10, max_hotspots=11)
    env.reset(seed=0)
    gym.make("uavai/HotspotTour-v0", n_hotspots=10, max_hotspots=10).reset(seed=0)   # no events: fits


def test_a_fixed_scenario_whose_own_events_need_too_many_slots_is_refused_at_construction(tmp_path) -> None:
    from uavai.network.events import generate_events_for
    from uavai.network.scenario_io import save_scenario

    s = random_scenario(60, 1)
    path = tmp_path / "dyn.json"
    save_scenario(path, s, events=generate_events_for(s, 1, n_appear=6, n_disappear=0, n_users=0).to_list())
    with pytest.raises(ParameterError, match="need 66 slots"):
        DynamicMissionEnv(str(path), max_hotspots=65)
    DynamicMissionEnv(str(path), max_hotspots=66).reset(seed=0)
    HotspotTourEnv(str(path), max_hotspots=60).reset(seed=0)       # the static tour ignores the events


def test_action_masks_before_the_first_reset_are_those_a_reset_starts_with() -> None:
    env = HotspotTourEnv(n_hotspots=7, max_hotspots=12)
    before = env.action_masks()
    _, info = env.reset(seed=3)
    assert before.dtype == bool and np.array_equal(before, info["action_mask"].astype(bool))
    vec = gym.vector.SyncVectorEnv([lambda: HotspotTourEnv(n_hotspots=5, max_hotspots=8)] * 2)
    masks = np.stack(vec.call("action_masks"))              # a fresh vector environment, never reset
    assert masks.shape == (2, 8) and masks.sum() == 10 and masks[:, :5].all()


class _MaskedPolicy:
    """SB3-style predict that takes the mask: the first valid action."""

    def __init__(self) -> None:
        self.masks = 0

    def predict(self, obs, state=None, episode_start=None, deterministic=False, action_masks=None):
        assert action_masks is not None and action_masks.dtype == bool
        self.masks += 1
        return np.int64(np.flatnonzero(action_masks)[0]), None


def test_policy_planner_passes_the_mask_to_a_predict_that_takes_one() -> None:
    s = random_scenario(12, 2)
    policy = _MaskedPolicy()
    route = PolicyPlanner(policy, max_hotspots=20).plan(s)
    assert sorted(route.tolist()) == list(range(12)) and policy.masks == 12


def test_policy_planner_passes_the_mask_to_a_callable_that_takes_one() -> None:
    seen = []

    def policy(obs, action_masks):
        seen.append(action_masks.copy())
        return int(np.flatnonzero(action_masks)[-1])

    route = PolicyPlanner(policy, max_hotspots=20).plan(random_scenario(6, 4))
    assert route.tolist() == [5, 4, 3, 2, 1, 0] and len(seen) == 6 and seen[0][:6].all()


def _nearest(obs, action_masks):
    valid = np.flatnonzero(action_masks)
    return int(valid[np.argmin(np.hypot(*(obs["hotspots"][valid] - obs["uav"]).T))])


def test_normalize_scales_observations_to_the_area_and_rewards_to_a_reference_tour() -> None:
    s = random_scenario(20, 5)
    raw, scaled = HotspotTourEnv(s, max_hotspots=30), HotspotTourEnv(s, max_hotspots=30, normalize=True)
    o_raw, _ = raw.reset(seed=0)
    o, info = scaled.reset(seed=0)
    side = max(s.params.width_m, s.params.height_m)
    assert np.allclose(o["hotspots"], o_raw["hotspots"] / side, rtol=1e-6)
    assert 0 <= o["hotspots"].min() and o["hotspots"].max() <= 1 and o["sum_rate_mbps"].max() == 1
    t_ref = reference_tour_s(s)
    total = total_raw = 0.0
    done = False
    while not done:
        a = _nearest(o, scaled.action_masks())
        assert a == _nearest(o_raw, raw.action_masks())
        o, r, done, _, info = scaled.step(a)
        o_raw, r_raw, _, _, _ = raw.step(a)
        total, total_raw = total + r, total_raw + r_raw
        assert r == pytest.approx(r_raw / t_ref, rel=1e-12)
    assert total == pytest.approx(-1.0, rel=1e-9)            # nearest neighbour is the unit
    assert total_raw == pytest.approx(-info["elapsed_s"], rel=1e-12)


def test_a_normalised_environment_passes_gymnasiums_checker() -> None:
    import warnings

    for cls in (HotspotTourEnv, DynamicMissionEnv):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(cls(n_hotspots=10, max_hotspots=20, normalize=True), skip_render_check=True)
    with pytest.raises(ParameterError, match="normalize"):
        HotspotTourEnv(normalize="yes")


def test_the_default_size_of_a_dynamic_mission_fits_its_slots() -> None:
    env = DynamicMissionEnv(max_hotspots=10)                  # 9 hotspots + 1 appearing
    assert env.n_hotspots == 9
    env.reset(seed=0)
    assert HotspotTourEnv(max_hotspots=10).n_hotspots == 10


def test_the_normalised_observation_has_each_slot_relative_to_the_uav() -> None:
    s = random_scenario(12, 3)
    env = HotspotTourEnv(s, max_hotspots=15, normalize=True)
    o, _ = env.reset(seed=0)
    for a in (4, 0, 7):                                       # check from the depot and after moves
        side = max(s.params.width_m, s.params.height_m)
        off = o["hotspots"][:12] - o["uav"]
        assert np.allclose(o["offset"][:12], off, atol=1e-6)
        assert np.allclose(o["distance"][:12], np.hypot(*off.T), atol=1e-6)
        assert np.allclose(o["to_depot"][:12], np.hypot(*(s.centres - s.depot).T) / side, atol=1e-6)
        assert not o["offset"][12:].any() and not o["distance"][12:].any() and not o["to_depot"][12:].any()
        o, *_ = env.step(a)
    assert "distance" not in HotspotTourEnv(s, max_hotspots=15).reset(seed=0)[0]   # unscaled: as before


def test_the_slot_features_follow_the_hotspots_when_the_scenario_is_permuted() -> None:
    s = random_scenario(10, 4)
    perm = np.random.default_rng(0).permutation(10)
    env, penv = (HotspotTourEnv(x, max_hotspots=10, normalize=True) for x in (s, s.subset(perm)))
    o, _ = env.reset(seed=0)
    p, _ = penv.reset(seed=0)
    for _ in range(3):
        for key in ("hotspots", "offset", "distance", "to_depot", "service_s", "sum_rate_mbps", "served"):
            assert np.allclose(p[key], o[key][perm], atol=1e-6), key
        a = int(np.flatnonzero(env.action_masks())[0])
        o, *_ = env.step(a)
        p, *_ = penv.step(int(np.flatnonzero(perm == a)[0]))


def test_the_slot_features_of_a_hotspot_that_appears() -> None:
    env = DynamicMissionEnv(n_hotspots=20, max_hotspots=25, normalize=True, appear_frac=0.2)
    o, _ = env.reset(seed=1)
    done = False
    while not done:
        assert np.allclose(o["distance"], np.where(np.any(o["hotspots"] != 0, axis=1),
                                                   np.hypot(*(o["hotspots"] - o["uav"]).T), 0), atol=1e-6)
        o, _, done, _, _ = env.step(int(np.flatnonzero(env.action_masks())[0]))
    assert o["hotspots"][20:].any()                          # hotspots appeared in later slots


def test_on_a_zone_map_the_scaled_distances_are_the_flights_around_the_zones() -> None:
    from uavai.experiments.zoned import zoned_scenario
    from uavai.network.airspace import scenario_flights

    s = zoned_scenario(12, 8, 3)
    table = scenario_flights(s).matrix                        # points: the depot, then the hotspots
    side = max(s.params.width_m, s.params.height_m)
    straight = np.hypot(*(s.centres[:, None, :] - s.centres[None, :, :]).transpose(2, 0, 1))
    assert (table[1:, 1:] > straight + 1.0).any()             # some leg bends around a zone
    env = HotspotTourEnv(s, max_hotspots=15, normalize=True)
    o, _ = env.reset(seed=0)
    assert np.allclose(o["distance"][:12], table[0, 1:] / side, atol=1e-6)
    assert np.allclose(o["to_depot"][:12], table[1:, 0] / side, atol=1e-6)
    total, done = 0.0, False
    while not done:                  # nearest neighbour by the observed flights: the return of T_ref, -1
        valid = np.flatnonzero(env.action_masks())
        a = int(valid[np.argmin(o["distance"][valid])])
        o, r, done, _, _ = env.step(a)
        total += r
        if not done:
            assert np.allclose(o["distance"][:12], table[a + 1, 1:] / side, atol=1e-6)
            assert np.allclose(o["to_depot"][:12], table[1:, 0] / side, atol=1e-6)
    assert total == pytest.approx(-1.0, abs=1e-6)
    assert reference_tour_s(s) > reference_tour_s(dataclasses.replace(s, zones=()))
