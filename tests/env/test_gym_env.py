"""The Gymnasium environments: API (check_env, vector envs), rewards, invalid actions, options, and the
same mission as the simulator's."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import uavai.env
from uavai.env import DynamicMissionEnv, HotspotTourEnv
from uavai.errors import ParameterError, UavaiError
from uavai.mission.simulator import simulate_mission
from uavai.network.events import generate_events_for
from uavai.network.scenario import random_scenario
from uavai.network.scenario_io import save_scenario
from uavai.routing import Problem, route_metrics


def first_valid(info) -> int:
    return int(np.flatnonzero(info["action_mask"])[0])


def fly(env, policy, **reset):
    """Run one episode; (return, number of steps, last info)."""
    obs, info = env.reset(**reset)
    total, steps, done = 0.0, 0, env.unwrapped.mission.done
    while not done:
        obs, r, term, trunc, info = env.step(policy(obs, info))
        total += r
        steps += 1
        done = term or trunc
    return total, steps, info


class Fifo:
    """A planner that keeps its route and appends new hotspots (what a first-valid-slot agent flies)."""

    name = "fifo"

    def plan(self, scenario):
        return np.arange(scenario.n)

    def replan(self, scenario, start_xy, route, added):
        return np.concatenate([route, [a for a in added if a not in route]]).astype(np.int64)


@pytest.mark.parametrize("env_id", uavai.env.ENV_IDS)
def test_check_env_passes_without_warnings(env_id) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(env_id, n_hotspots=6, max_hotspots=12)
        check_env(env.unwrapped)
        # the passive checker of gymnasium.make's wrappers, over a whole episode
        fly(env, lambda obs, info: first_valid(info), seed=3)
        env.close()


def test_env_registered_by_module_path() -> None:
    env = gym.make("uavai.env:uavai/HotspotTour-v0", n_hotspots=3, max_hotspots=4)
    assert isinstance(env.unwrapped, HotspotTourEnv)


def test_return_is_minus_the_completion_time_and_info_has_sum_rate_and_distance() -> None:
    sc = random_scenario(15, seed=5)
    env = HotspotTourEnv(sc, max_hotspots=20)
    total, steps, info = fly(env, lambda obs, info: first_valid(info))
    result = env.result()
    metrics = route_metrics(Problem.from_scenario(sc), np.arange(15))
    assert steps == 15 and info["served"] == 15
    assert total == pytest.approx(-result.completion_time_s, rel=1e-12)
    assert result.completion_time_s == pytest.approx(metrics.completion_time_s, rel=1e-12)
    assert info["distance_m"] == pytest.approx(metrics.distance_m, rel=1e-12)
    assert info["sum_rate_mbps"] == pytest.approx(metrics.sum_rate_mbps, rel=1e-12)
    assert info["elapsed_s"] == pytest.approx(result.completion_time_s, rel=1e-12)
    assert not info["action_mask"].any()


def test_observation_describes_the_scenario() -> None:
    sc = random_scenario(7, seed=2)
    env = HotspotTourEnv(sc, max_hotspots=10)
    obs, info = env.reset()
    assert obs["hotspots"][:7] == pytest.approx(sc.centres.astype(np.float32))
    assert not obs["hotspots"][7:].any() and not obs["active"][7:].any()
    assert obs["active"].tolist() == [1] * 7 + [0] * 3 and not obs["served"].any()
    assert obs["sum_rate_mbps"][:7] == pytest.approx(sc.sum_rate_mbps.astype(np.float32))
    assert obs["service_s"][:7] == pytest.approx(sc.service_s.astype(np.float32))
    assert obs["uav"].tolist() == obs["depot"].tolist() == pytest.approx(sc.depot.tolist())
    assert info["action_mask"].tolist() == obs["active"].tolist()
    obs, r, *_ = env.step(4)
    assert obs["uav"] == pytest.approx(sc.centres[4].astype(np.float32))
    assert obs["served"][4] == 1 and obs["elapsed_s"][0] == pytest.approx(-r)
    assert r == pytest.approx(-(np.hypot(*(sc.centres[4] - sc.depot)) / sc.uav.speed_mps + sc.service_s[4]))


@pytest.mark.parametrize("n, seed", [(6, 0), (12, 1), (25, 2), (40, 3)])
def test_dynamic_env_flies_the_simulators_mission(n, seed) -> None:
    """An agent that always takes the first valid slot flies exactly simulate_mission's mission with a
    planner that keeps its order (same served, missed, distance, completion time and sum-rate)."""
    sc = random_scenario(n, seed)
    sched = generate_events_for(sc, seed, n_appear=3, n_disappear=2, n_users=2)
    ref = simulate_mission(sc, Fifo(), sched).to_dict()
    env = DynamicMissionEnv(sc, max_hotspots=n + 3)
    total, _, info = fly(env, lambda obs, info: first_valid(info), options={"events": sched})
    got = env.result().to_dict()
    for key in ("served", "missed", "visits", "distance_m", "completion_time_s", "sum_rate_mbps",
                "takeoff_s"):
        assert got[key] == ref[key], key
    assert [(e["time_s"], e["kind"], e["hotspot"]) for e in got["events"]] == [
        (e["time_s"], e["kind"], e["hotspot"]) for e in ref["events"]]
    assert total == pytest.approx(-ref["completion_time_s"], rel=1e-12)
    assert info["sum_rate_mbps"] == pytest.approx(ref["sum_rate_mbps"], rel=1e-12)


def test_dynamic_events_update_the_observation() -> None:
    sc = random_scenario(10, seed=4)
    sched = generate_events_for(sc, 4, n_appear=2, n_disappear=2, n_users=1, window_s=(1.0, 2.0))
    env = DynamicMissionEnv(sc, max_hotspots=12)
    obs, info = env.reset(options={"events": sched})
    obs, *_, info = env.step(first_valid(info))           # the events happen during the first flight
    gone = [e.hotspot for e in sched if e.kind == "disappear"]
    new = [e for e in sched if e.kind == "appear"]
    changed = [e.hotspot for e in sched if e.kind == "users"]
    for h in gone:
        assert obs["active"][sc.ids.index(h)] == 0 and info["action_mask"][sc.ids.index(h)] == 0
    assert obs["active"][10:12].tolist() == [1, 1]
    assert obs["hotspots"][10:12] == pytest.approx(np.array([e.centre for e in new], dtype=np.float32))
    k = env.mission.known[changed[0]]
    assert obs["sum_rate_mbps"][sc.ids.index(changed[0])] == pytest.approx(np.float32(k.rate))
    assert env.mission.k == len(sched)


def test_dynamic_env_draws_events_reproducibly() -> None:
    env = DynamicMissionEnv(n_hotspots=20, max_hotspots=30, appear_frac=0.2, disappear_frac=0.1)
    env.reset(seed=9)
    kinds = sorted(e.kind for e in env.mission.schedule)
    assert kinds == ["appear"] * 4 + ["disappear"] * 2 + ["users"]
    times = [e.time_s for e in env.mission.schedule]
    env.reset(seed=9)
    assert [e.time_s for e in env.mission.schedule] == times


def test_reset_seed_is_reproducible() -> None:
    a, b = HotspotTourEnv(n_hotspots=8), HotspotTourEnv(n_hotspots=8)
    ra = [fly(a, lambda o, i: first_valid(i), seed=s)[0] for s in (1, 2)]
    rb = [fly(b, lambda o, i: first_valid(i), seed=s)[0] for s in (1, 2)]
    assert ra == rb and ra[0] != ra[1]
    a.reset(seed=4)
    x = a.reset()[0]
    b.reset(seed=4)
    y = b.reset()[0]
    assert all(np.array_equal(x[k], y[k]) for k in x)


@pytest.mark.parametrize("kind", ["padded", "served", "inactive", "out of range", "not an integer"])
def test_an_invalid_action_is_a_penalised_no_op(kind) -> None:
    sc = random_scenario(5, seed=1)
    sched = generate_events_for(sc, 1, n_disappear=1, window_s=(0.0, 0.0))
    env = DynamicMissionEnv(sc, max_hotspots=8, invalid_penalty_s=50.0)
    obs, info = env.reset(options={"events": sched})
    gone = sc.ids.index(next(iter(sched)).hotspot)
    first = next(i for i in range(5) if i != gone)
    obs, r_first, *_, info = env.step(first)
    action = {"padded": 6, "served": first, "inactive": gone, "out of range": 99,
              "not an integer": np.array([0.5])}[kind]
    assert info["action_mask"][gone] == 0 and info["action_mask"][first] == 0
    before = env.mission.t, env.mission.pos.copy()
    obs2, r, term, trunc, info2 = env.step(action)
    assert (r, term, trunc, info2["invalid_action"]) == (-50.0, False, False, True)
    assert all(np.array_equal(obs[k], obs2[k]) for k in obs)
    assert (env.mission.t, env.mission.pos.tolist()) == (before[0], before[1].tolist())
    total, done = r_first + r, False
    while not done:
        _, r, done, _, info2 = env.step(first_valid(info2))
        total += r
    assert total == pytest.approx(-env.result().completion_time_s - 50.0, rel=1e-12)


def test_invalid_actions_truncate_at_max_steps_then_reset_is_needed() -> None:
    env = HotspotTourEnv(n_hotspots=3, max_hotspots=5, max_steps=4)
    env.reset(seed=0)
    flags = [env.step(4)[2:4] for _ in range(4)]
    assert flags == [(False, False)] * 3 + [(False, True)]
    with pytest.raises(gym.error.ResetNeeded):
        env.step(0)
    env.reset(seed=0)
    _, _, term, trunc, _ = env.step(0)
    assert (term, trunc) == (False, False)


def test_options_scenario_object_and_file(tmp_path) -> None:
    sc = random_scenario(6, seed=8)
    sched = generate_events_for(sc, 8, n_appear=2, n_disappear=1)
    path = tmp_path / "dyn.json"
    save_scenario(path, sc, events=sched.to_list())
    static = HotspotTourEnv(max_hotspots=10)
    obs, _ = static.reset(options={"scenario": str(path)})
    assert obs["active"].sum() == 6 and len(static.mission.schedule) == 0   # the static tour has no events
    dyn = DynamicMissionEnv(max_hotspots=10)
    dyn.reset(options={"scenario": path})
    assert [e.hotspot for e in dyn.mission.schedule] == [e.hotspot for e in sched]
    ret_file = fly(dyn, lambda o, i: first_valid(i), options={"scenario": path})[0]
    ret_obj = fly(dyn, lambda o, i: first_valid(i), options={"scenario": sc, "events": sched})[0]
    assert ret_file == pytest.approx(ret_obj, rel=1e-12)
    fixed = DynamicMissionEnv(str(path), max_hotspots=10)            # a file given once, every episode
    assert fly(fixed, lambda o, i: first_valid(i), seed=1)[0] == pytest.approx(ret_file, rel=1e-12)


@pytest.mark.parametrize("make, options, message", [
    (lambda: HotspotTourEnv(max_hotspots=5), {"scenario": random_scenario(6, 0)},
     "the episode has 6 hotspots, more than max_hotspots = 5"),
    (lambda: HotspotTourEnv(), {"scenery": 1}, "unknown option 'scenery'"),
    (lambda: HotspotTourEnv(), {"scenario": 3}, "expected a Scenario or a scenario file path"),
    (lambda: HotspotTourEnv(), {"scenario": "/nonexistent/s.json"}, "/nonexistent/s.json"),
    (lambda: HotspotTourEnv(n_hotspots=5, max_hotspots=4), {}, "n_hotspots 5 exceeds max_hotspots 4"),
    (lambda: HotspotTourEnv(max_hotspots=0), {}, "max_hotspots expected an integer >= 1"),
    (lambda: HotspotTourEnv(invalid_penalty_s=-1.0), {}, "invalid_penalty_s"),
    (lambda: DynamicMissionEnv(appear_frac=2.0), {}, "appear_frac"),
    (lambda: HotspotTourEnv(), {"events": []}, "the static tour has no events"),
])
def test_bad_parameters_are_one_line_errors(make, options, message) -> None:
    with pytest.raises(UavaiError, match=message):
        make().reset(seed=0, options=options)


def test_too_many_appearing_hotspots_are_refused() -> None:
    sc = random_scenario(5, seed=0)
    sched = generate_events_for(sc, 0, n_appear=3)
    with pytest.raises(ParameterError, match="5 hotspots and 3 that appear, more than max_hotspots = 7"):
        DynamicMissionEnv(sc, max_hotspots=7).reset(options={"events": sched})


def _vector_rollout(vec, steps: int = 12):
    obs, infos = vec.reset(seed=[5, 6])
    returns = np.zeros(vec.num_envs)
    for _ in range(steps):
        actions = np.array([int(np.flatnonzero(m)[0]) if m.any() else 0 for m in infos["action_mask"]])
        obs, r, _, _, infos = vec.step(actions)
        returns += r
    return returns, obs


def test_sync_and_async_vector_envs_agree() -> None:
    fns = [lambda: gym.make("uavai/DynamicMission-v0", n_hotspots=4, max_hotspots=6) for _ in range(2)]
    sync = gym.vector.SyncVectorEnv(fns)
    a, obs_a = _vector_rollout(sync)
    sync.close()
    asyn = gym.vector.AsyncVectorEnv(fns)
    try:
        b, obs_b = _vector_rollout(asyn)
    finally:
        asyn.close()
    assert a.tolist() == b.tolist() and a[0] != a[1]
    assert all(np.array_equal(obs_a[k], obs_b[k]) for k in obs_a)


def test_the_guides_environment_example_runs() -> None:
    from pathlib import Path

    # the README's example lives in the guide's page on reinforcement learning since the README is one screen
    text = (Path(__file__).resolve().parents[2] / "docs" / "guide" / "reinforcement-learning.md").read_text()
    blocks = [b.split("```", 1)[0] for b in text.split("```python\n")[1:]]
    block = next(b for b in blocks if "import uavai.env" in b)
    namespace: dict = {}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        exec(compile(block, "reinforcement-learning.md", "exec"), namespace)
    assert namespace["reward"] < 0 and not namespace["info"]["invalid_action"]


def test_actions_as_arrays_and_action_masks() -> None:
    env = HotspotTourEnv(random_scenario(4, seed=0), max_hotspots=6)
    _, info = env.reset()
    assert env.action_masks().tolist() == info["action_mask"].astype(bool).tolist()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _, _, _, _, info = env.step(np.array([2]))
    assert not info["invalid_action"]
    assert env.action_masks().tolist() == [True, True, False, True, False, False]


def test_a_wait_on_the_ground_is_paid_by_the_first_step_and_an_empty_episode_is_over_at_reset() -> None:
    from uavai.network.events import Event, EventSchedule

    sc = random_scenario(4, seed=1)
    users = [sc.users.hotspot == i for i in range(4)]
    sched = EventSchedule(tuple(Event(10.0 * (i + 1), "appear", h, sc.centres[i], sc.users.xy[users[i]],
                                      sc.users.demand_mbit[users[i]]) for i, h in enumerate(sc.ids)))
    empty = sc.subset([])
    env = DynamicMissionEnv(empty, max_hotspots=4)
    obs, info = env.reset(options={"events": sched})
    assert obs["elapsed_s"][0] == 10.0 and info["action_mask"].tolist() == [1, 0, 0, 0]
    total, _, _ = fly(env, lambda o, i: first_valid(i), options={"events": sched})
    ref = simulate_mission(empty, Fifo(), sched)
    assert env.result().takeoff_s == ref.takeoff_s == 10.0
    assert total == pytest.approx(-ref.completion_time_s, rel=1e-12)
    static = HotspotTourEnv(empty, max_hotspots=4)
    _, info = static.reset()
    assert static.mission.done and not info["action_mask"].any()
    with pytest.raises(gym.error.ResetNeeded):
        static.step(0)
