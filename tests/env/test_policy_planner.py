"""PolicyPlanner: a policy of the environment as a planner, in plan, mission and reproduce."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from uavai.cli import main
from uavai.env import HotspotTourEnv, PolicyPlanner
from uavai.experiments.runner import read_results
from uavai.mission.simulator import simulate_mission
from uavai.network.events import generate_events_for
from uavai.network.scenario import random_scenario
from uavai.network.scenario_io import save_scenario
from uavai.planners import PlannerError, make_planner
from uavai.routing import validate_route

ROOT = Path(__file__).resolve().parents[2]
AGENT = "examples/cem_agent.py:factory"


def nearest(obs) -> int:
    """Nearest pending hotspot from the UAV (a callable policy)."""
    valid = np.flatnonzero(obs["active"] & (1 - obs["served"]))
    return int(valid[np.argmin(np.hypot(*(obs["hotspots"][valid] - obs["uav"]).T))])


class SB3Like:
    """An object with predict(obs, deterministic) -> (action, state), as Stable-Baselines3 models."""

    def __init__(self) -> None:
        self.calls = 0

    def predict(self, obs, state=None, episode_start=None, deterministic=False):
        self.calls += 1
        return np.array(nearest(obs)), None


def test_callable_and_predict_policies_plan_the_same_route() -> None:
    sc = random_scenario(14, seed=6)
    sb3 = SB3Like()
    a = PolicyPlanner(nearest, max_hotspots=20).plan(sc)
    b = PolicyPlanner(sb3, max_hotspots=20).plan(sc)
    assert a.tolist() == b.tolist() and sb3.calls == 14
    assert sorted(validate_route(a, sc.n).tolist()) == list(range(14))
    nn = make_planner(str(ROOT / "examples" / "nearest_neighbour.py") + ":factory")
    assert a.tolist() == nn.plan(sc).tolist()        # float32 observations: the same choices here


def test_replan_orders_only_the_pending_and_added_hotspots() -> None:
    sc = random_scenario(12, seed=2)
    planner = PolicyPlanner(nearest, max_hotspots=12)
    route = planner.plan(sc)
    start = sc.centres[route[3]]
    rest = planner.replan(sc, start, route[4:9], np.array([route[10]]))
    assert sorted(rest.tolist()) == sorted([*route[4:9].tolist(), int(route[10])])
    here, left = start, set(rest.tolist())
    for h in rest:                                    # nearest-first from the start
        assert np.hypot(*(sc.centres[h] - here)) == pytest.approx(
            min(np.hypot(*(sc.centres[k] - here)) for k in left), rel=1e-6)
        left.remove(h)
        here = sc.centres[h]
    assert planner.replan(sc, start, np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)).size == 0


def test_a_policy_flies_a_dynamic_mission() -> None:
    sc = random_scenario(15, seed=3)
    sched = generate_events_for(sc, 3, n_appear=3, n_disappear=2, n_users=1)
    result = simulate_mission(sc, PolicyPlanner(nearest, max_hotspots=20), sched)
    gone = {e.hotspot for e in sched if e.kind == "disappear"}
    assert len(result.served) + len(result.missed) == 18
    assert all(r in ("vanished before service", "vanished during service") for _, r in result.missed)
    assert {h for h, _ in result.missed} <= gone


@pytest.mark.parametrize("policy, message", [
    (lambda obs: 99, "the policy chose action 99, which is not a pending hotspot"),
    (lambda obs: np.array([1, 2]), r"the policy returned \[1, 2\], not one action"),
    (lambda obs: 0.5, r"the policy returned 0.5, not one action"),
])
def test_a_bad_action_is_a_planner_error(policy, message) -> None:
    with pytest.raises(PlannerError, match=message):
        PolicyPlanner(policy, max_hotspots=10).plan(random_scenario(5, seed=0))


def test_on_invalid_nearest_serves_the_nearest_instead() -> None:
    planner = PolicyPlanner(lambda obs: 99, max_hotspots=10, on_invalid="nearest")
    sc = random_scenario(6, seed=1)
    assert planner.plan(sc).tolist() == PolicyPlanner(nearest, max_hotspots=10).plan(sc).tolist()
    assert planner.invalid_actions == 6


def test_bad_policies_and_sizes_are_planner_errors() -> None:
    with pytest.raises(PlannerError, match="a policy is a callable"):
        PolicyPlanner(3)
    with pytest.raises(PlannerError, match="on_invalid must be one of error, nearest"):
        PolicyPlanner(nearest, on_invalid="skip")
    with pytest.raises(PlannerError, match="12 hotspots, but the policy's environment has max_hotspots = 10"):
        PolicyPlanner(nearest, max_hotspots=10).plan(random_scenario(12, seed=0))


def test_the_trained_agent_beats_slot_order_and_runs_in_plan_mission_and_reproduce(tmp_path, capsys,
                                                                                    monkeypatch) -> None:
    monkeypatch.chdir(ROOT)
    import importlib.util

    spec = importlib.util.spec_from_file_location("cem_agent_test", ROOT / "examples" / "cem_agent.py")
    cem = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cem)
    weights = json.loads((ROOT / "examples" / "cem_weights.json").read_text())["weights"]
    env = HotspotTourEnv(n_hotspots=12, max_hotspots=12)
    seeds = range(100, 108)
    trained = cem.mean_return(env, cem.LinearScorePolicy(weights), seeds)
    before = cem.mean_return(env, cem.LinearScorePolicy(np.zeros(4)), seeds)
    assert trained > before + 300.0          # seconds of completion time saved per episode
    # a few iterations of real training already improve on the initial (w = 0) policy
    w, _ = cem.train_cem(n_hotspots=8, iterations=2, population=6, elite=2, episodes=2, seed=1)
    env8 = HotspotTourEnv(n_hotspots=8, max_hotspots=8)
    assert cem.mean_return(env8, cem.LinearScorePolicy(w), seeds) > cem.mean_return(
        env8, cem.LinearScorePolicy(np.zeros(4)), seeds)

    sc = random_scenario(10, seed=4)
    path = tmp_path / "s.json"
    save_scenario(path, sc, events=generate_events_for(sc, 4, n_appear=2, n_disappear=1).to_list())
    assert main(["plan", str(path), "--method", AGENT, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == AGENT and len(out["route"]) == 10
    assert main(["mission", str(path), "--method", AGENT, "--json"]) == 0
    mission = json.loads(capsys.readouterr().out)
    assert mission["method"] == AGENT and len(mission["served"]) + len(mission["missed"]) == 12
    out_dir = tmp_path / "rep"
    assert main(["reproduce", "--quick", "--out", str(out_dir), "--cache", str(tmp_path / "cache"),
                 "--hotspots", "4,7", "--instances", "2", "--workers", "1", "--no-progress",
                 "--methods", f"optimizer,{AGENT}"]) == 0
    rows = read_results(out_dir / "results.csv")
    assert {r["method"] for r in rows} == {"optimizer", AGENT}
    assert all(r["skipped"] == 0 for r in rows)
    assert not list((tmp_path / "cache").glob("model-*.npz"))    # no method needs a model: none trained
