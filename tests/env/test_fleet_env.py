"""The PettingZoo parallel environment for K UAVs passes PettingZoo's API test (docs/fleet.md)."""

from __future__ import annotations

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
    assert served == pytest.approx(float(np.sum(s.sum_rate_mbps)), rel=1e-5)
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
