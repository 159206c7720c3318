"""The PettingZoo parallel environment for K UAVs passes PettingZoo's API test (docs/fleet.md)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

pytest.importorskip("pettingzoo")

from pettingzoo.test import parallel_api_test

from uavai.env.fleet import FleetTourParallelEnv, parallel_env
from uavai.errors import ParameterError
from uavai.network.scenario import random_scenario


@pytest.mark.parametrize("uavs", [1, 3])
def test_pettingzoo_parallel_api(uavs: int) -> None:
    parallel_api_test(parallel_env(uavs=uavs, n_hotspots=10, max_hotspots=16), num_cycles=300)


def _greedy(env: FleetTourParallelEnv, seed: int = 0) -> tuple[float, int]:
    obs, infos = env.reset(seed=seed)
    ret, refused = 0.0, 0
    while env.agents:
        acts = {}
        taken: set[int] = set()
        for a in env.agents:
            mask = infos[a]["action_mask"][:-1].astype(bool)
            mask[list(taken)] = False
            if mask.any():
                d = np.hypot(*(obs[a]["hotspots"] - obs[a]["uav"]).T)
                d[~mask] = np.inf
                acts[a] = int(np.argmin(d))
                taken.add(acts[a])
            else:
                acts[a] = env.wait
        obs, rewards, _, _, infos = env.step(acts)
        ret += next(iter(rewards.values()))
        refused += sum(i["invalid_action"] for i in infos.values())
    return ret, refused


def test_return_is_minus_the_makespan_and_every_hotspot_is_served() -> None:
    s = random_scenario(15, 2)
    env = FleetTourParallelEnv(s, uavs=3, max_hotspots=20)
    ret, refused = _greedy(env)
    assert refused == 0 and ret == pytest.approx(-env.makespan_s)
    assert env._open.sum() == 0 and env._done.all()
    served = env._sum_rate
    assert served == pytest.approx(float(np.sum(s.sum_rate_mbps)), rel=1e-12)   # float64 dynamics
    # more UAVs finish sooner
    one = FleetTourParallelEnv(s, uavs=1, max_hotspots=20)
    _greedy(one)
    assert env.makespan_s < one.makespan_s


def test_refused_actions_are_penalised() -> None:
    env = FleetTourParallelEnv(random_scenario(6, 1), uavs=2, max_hotspots=8, invalid_penalty_s=50.0)
    env.reset(seed=0)
    _, rewards, _, _, infos = env.step({"uav_0": 3, "uav_1": 3})          # the same slot: uav_1 refused
    assert infos["uav_1"]["invalid_action"] and not infos["uav_0"]["invalid_action"]
    assert rewards["uav_1"] == pytest.approx(rewards["uav_0"] - 50.0)
    _, rewards, _, _, infos = env.step({a: 7 for a in env.agents})     # a padded slot
    assert any(i["invalid_action"] for i in infos.values())


def test_bad_arguments() -> None:
    with pytest.raises(ParameterError, match="uavs expected an integer >= 1"):
        FleetTourParallelEnv(uavs=0)
    with pytest.raises(ParameterError, match="exceeds max_hotspots"):
        FleetTourParallelEnv(n_hotspots=30, max_hotspots=10)


# --- events (DynamicFleetParallelEnv) ---------------------------------------------------------------
from uavai.env.fleet import DynamicFleetParallelEnv, dynamic_parallel_env  # noqa: E402
from uavai.network.events import Event, EventSchedule  # noqa: E402


@pytest.mark.parametrize("uavs", [1, 3])
def test_pettingzoo_parallel_api_with_events(uavs: int) -> None:
    parallel_api_test(dynamic_parallel_env(uavs=uavs, n_hotspots=10, max_hotspots=16, appear_frac=0.3,
                                           disappear_frac=0.2, users_frac=0.1), num_cycles=300)


def test_greedy_fleet_through_events_returns_minus_the_makespan() -> None:
    s = random_scenario(12, 5)
    env = DynamicFleetParallelEnv(s, uavs=3, max_hotspots=20, appear_frac=0.25, disappear_frac=0.25)
    ret, refused = _greedy(env, seed=3)
    assert refused == 0 and ret == pytest.approx(-env.makespan_s) and env._done.all()
    events = env._events
    assert [e.kind for e, _, _ in events].count("appear") == 3 and len(events) == 7   # 3 + 3 + round(0.6)
    assert not env.agents                                                          # every agent is done
    # an appearing hotspot gets a slot past the scenario's and is served when it came in time
    appeared = [e.hotspot for e, _, _ in events if e.kind == "appear"]
    assert all(env._slot[h] >= 12 for h in appeared)
    assert env._next_event <= len(events) and env._served >= 12 - 3


def _one(n: int = 2, seed: int = 7) -> tuple:
    s = random_scenario(n, seed)
    return s, float(np.hypot(*(s.centres[0] - s.depot)))


def test_a_target_that_disappears_mid_flight_stops_the_uav_where_it_is() -> None:
    s, leg = _one()
    sched = EventSchedule((Event(3.0, "disappear", s.ids[0]),))
    env = DynamicFleetParallelEnv(s, uavs=1, max_hotspots=4)
    obs, infos = env.reset(seed=0, options={"events": sched})
    obs, rewards, *_, infos = env.step({"uav_0": 0})
    assert infos["uav_0"]["elapsed_s"] == pytest.approx(3.0) and rewards["uav_0"] == pytest.approx(-3.0)
    v = s.uav.speed_mps
    want = s.depot + (s.centres[0] - s.depot) * (3.0 * v / leg)
    assert np.allclose(obs["uav_0"]["uav"], want, atol=1e-3)
    assert infos["uav_0"]["distance_m"] == pytest.approx(3.0 * v)
    assert obs["uav_0"]["open"][:2].tolist() == [0, 1] and infos["uav_0"]["vanished_during_task"] == 1


def test_appear_turns_a_uav_back_and_users_change_applies_before_arrival() -> None:
    s, leg = _one(1)
    v = s.uav.speed_mps
    users = Event(1.0, "users", s.ids[0], user_xy=np.array([[s.centres[0, 0] + 5.0, s.centres[0, 1]]]),
                  user_demand_mbit=np.array([50.0]))
    env = DynamicFleetParallelEnv(s, uavs=1, max_hotspots=3)
    env.reset(seed=0, options={"events": EventSchedule((users,))})
    rate, service = env._events[0][1], env._events[0][2]
    assert service != pytest.approx(float(s.service_s[0]))
    t_appear = leg / v + service + 0.5 * leg / v                     # half way home
    new = Event(t_appear, "appear", "h_new", centre=s.depot + 10.0, user_xy=s.depot[None, :] + 10.0,
                user_demand_mbit=np.array([20.0]))
    env.reset(seed=0, options={"events": EventSchedule((users, new))})
    obs, _, terms, _, infos = env.step({"uav_0": 0})
    # served with the new users (their tau_n and R_n), turned back on the way home by the appearance
    assert not terms["uav_0"] and infos["uav_0"]["served"] == 1
    assert infos["uav_0"]["sum_rate_mbps"] == pytest.approx(rate, rel=1e-6)
    assert infos["uav_0"]["elapsed_s"] == pytest.approx(t_appear)
    assert np.allclose(obs["uav_0"]["uav"], 0.5 * (s.centres[0] + s.depot), atol=1e-3)
    assert obs["uav_0"]["open"].tolist() == [0, 1, 0]
    assert infos["uav_0"]["action_mask"].tolist() == [0, 1, 0, 1]
    obs, _, terms, _, infos = env.step({"uav_0": 1})
    assert terms["uav_0"] and infos["uav_0"]["served"] == 2 and not env.agents


def test_static_env_refuses_events() -> None:
    env = FleetTourParallelEnv(random_scenario(3, 1), uavs=2, max_hotspots=4)
    with pytest.raises(ParameterError, match="static tour has no events"):
        env.reset(options={"events": []})
    with pytest.raises(ParameterError, match="appear_frac"):
        DynamicFleetParallelEnv(appear_frac=2.0)


def test_on_a_zone_map_every_leg_flies_around_the_zones() -> None:
    from uavai.experiments.zoned import zoned_scenario
    from uavai.network.airspace import flight_table, scenario_airspace

    s = zoned_scenario(14, 5, 4)
    space, table = scenario_airspace(s), flight_table(s)
    straight = np.hypot(*(s.centres[:, None, :] - s.centres[None, :, :]).transpose(2, 0, 1))
    assert (table[1:, 1:] > straight + 1.0).any()              # some legs are bent by the zones
    env = FleetTourParallelEnv(s, uavs=2, max_hotspots=16)
    obs, infos = env.reset(seed=0)
    routes: dict[str, list[int]] = {a: [] for a in env.possible_agents}
    seen = []
    while env.agents:
        acts, taken = {}, set()
        for a in env.agents:
            mask = infos[a]["action_mask"][:-1].astype(bool)
            mask[list(taken)] = False
            free = np.flatnonzero(mask)
            acts[a] = int(free[0]) if free.size else env.wait
            if free.size:
                taken.add(acts[a])
                routes[a].append(acts[a])
        obs, _, _, _, infos = env.step(acts)
        for a in obs:
            seen.extend([obs[a]["uav"], *obs[a]["others"]])
        # mid-leg positions too: sample every busy UAV's leg at a few times
        for j in range(env.k):
            if env._path[j] is not None:
                t0, t1 = env._leg_start[j], env._arrive[j]
                for f in (0.2, 0.5, 0.8):
                    env._t, t = t0 + f * (t1 - t0), env._t
                    seen.append(env._position(j))
                    env._t = t
    assert np.all(space.inside(np.asarray(seen, dtype=float)) < 0)   # no UAV ever inside a zone
    for a in env.possible_agents:
        stops = [0, *[r + 1 for r in routes[a]], 0]
        flown = sum(table[u, v] for u, v in itertools.pairwise(stops))
        assert infos[a]["distance_m"] == pytest.approx(flown, rel=1e-9)
    assert env.makespan_s == pytest.approx(max(
        sum(table[u, v] for u, v in itertools.pairwise(st)) / s.uav.speed_mps
        + sum(s.service_s[r] for r in routes[a])
        for a, st in ((a, [0, *[r + 1 for r in routes[a]], 0]) for a in env.possible_agents)), rel=1e-9)
