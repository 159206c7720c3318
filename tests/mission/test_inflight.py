"""Missions with the in-flight belief: hidden demand, filtering, abnormality, deadline decisions."""

from __future__ import annotations

import numpy as np
import pytest

from uavai.learning.demonstrations import make_demonstrations
from uavai.learning.filtering import calibrate_threshold
from uavai.learning.model_io import ModelBundle
from uavai.learning.world_model import learn_world_model
from uavai.mission.belief import DeadlineOptimizer, InFlight, data_before_s
from uavai.mission.simulator import MissionParams, simulate_mission
from uavai.network.scenario import Scenario, Users, random_scenario
from uavai.planners import make_planner
from uavai.routing import Problem, solve


@pytest.fixture(scope="module")
def bundle():
    demos = make_demonstrations(300, 4, workers=1, progress=False)
    world = learn_world_model(demos)
    return ModelBundle(world, {"filter": calibrate_threshold(world, demos)})


def perturbed(n: int, seed: int, share: float = 0.3):
    sc = random_scenario(n, seed)
    rng = np.random.default_rng(seed)
    factor = np.where(rng.random(n) < share, np.where(rng.random(n) < 0.5, 2.0, 0.5), 1.0)
    users = Users(sc.users.xy, sc.users.hotspot, sc.users.demand_mbit * factor[sc.users.hotspot])
    return Scenario(sc.depot, sc.ids, sc.centres, users, sc.params, sc.uav, sc.channel, sc.seed), factor


def threshold(bundle):
    return float(bundle.extra["filter"]["threshold"])


@pytest.mark.parametrize("method", ["ain", "ain-paper"])
def test_filtering_without_deadline_changes_nothing_flown_and_flags_perturbed(bundle, method):
    sc, factor = perturbed(25, 5)
    planner = make_planner(method, bundle, seed=0)
    plain = simulate_mission(sc, planner)
    inf = InFlight(bundle.world, threshold=threshold(bundle), hidden_demand=True)
    res = simulate_mission(sc, make_planner(method, bundle, seed=0), inflight=inf)
    assert res.served == plain.served                  # no deadline: a replan inserts nothing new
    assert res.completion_time_s == pytest.approx(plain.completion_time_s)
    assert [o.hotspot for o in res.observations] == list(res.served)
    flagged = set(res.abnormalities)
    truth = {h for h, f in zip(sc.ids, factor, strict=True) if f != 1.0}
    assert len(flagged & truth) >= 0.9 * len(truth)
    assert len(flagged - truth) <= 2
    d = res.to_dict()
    assert d["abnormalities"] == list(res.abnormalities) and len(d["observations"]) == len(res.served)
    kinds = [e["kind"] for e in d["events"]]
    assert kinds.count("abnormal") == len(flagged)
    for o in d["observations"]:
        assert o["surprise"] > 0 and o["predicted_service_s"] > 0


def test_open_loop_misses_deadline_that_filtering_meets(bundle):
    """Doubled demand everywhere: the open loop believes its predictions and comes back late; the
    filtered belief sees the delay and cuts the route."""
    sc = random_scenario(20, 8)
    users = Users(sc.users.xy, sc.users.hotspot, 2.0 * sc.users.demand_mbit)
    heavy = Scenario(sc.depot, sc.ids, sc.centres, users, sc.params, sc.uav, sc.channel, sc.seed)
    deadline = 0.8 * solve(Problem.from_scenario(sc), "default").metrics.completion_time_s
    params = MissionParams(deadline_s=deadline)
    runs = {}
    for filtering in (True, False):
        inf = InFlight(bundle.world, threshold=threshold(bundle), hidden_demand=True, filtering=filtering)
        runs[filtering] = simulate_mission(heavy, make_planner("ain", bundle, seed=0), params=params,
                                           inflight=inf)
    assert runs[True].deadline_met
    assert not runs[False].deadline_met
    assert data_before_s(runs[True], deadline) > 0


def test_full_knowledge_optimizer_fits_the_deadline_and_delivers_most(bundle):
    sc, _ = perturbed(15, 9)
    deadline = 0.6 * solve(Problem.from_scenario(sc), "default").metrics.completion_time_s
    params = MissionParams(deadline_s=deadline)
    full = simulate_mission(sc, DeadlineOptimizer(deadline), params=params)
    assert full.deadline_met and 0 < len(full.served) < sc.n
    assert data_before_s(full, deadline) == pytest.approx(
        float(sum(sc.demand_mbit[sc.ids.index(h)] for h in full.served)), rel=1e-9)
    inf = InFlight(bundle.world, threshold=threshold(bundle), hidden_demand=True, replan="every")
    prior = simulate_mission(sc, DeadlineOptimizer(deadline, inflight=inf), params=params, inflight=inf)
    assert prior.deadline_met
    assert data_before_s(prior, deadline) <= data_before_s(full, deadline) * 1.05
    assert sum(e.kind in ("abnormal", "observed") for e in prior.events) == len(prior.observations)


def test_the_optimizer_re_solve_starts_from_the_rest_of_its_route(bundle, monkeypatch):
    """The in-flight re-solve is warm-started: ils gets the remaining route (in the pending hotspots'
    numbering) as ``initial`` and replan_rounds(pending) rounds; its answer maps back to scenario ids."""
    import uavai.mission.belief as belief

    sc, _ = perturbed(12, 4)
    seen = []
    real = belief.solve

    def spy(problem, solver, **kw):
        seen.append((problem.n, kw.get("initial"), kw.get("rounds")))
        return real(problem, solver, **kw)

    monkeypatch.setattr(belief, "solve", spy)
    inf = InFlight(bundle.world, threshold=threshold(bundle), hidden_demand=True, replan="every")
    inf.now_s = 0.0
    opt = DeadlineOptimizer(5000.0, inflight=inf, seed=3)
    route, added = np.array([7, 2, 9]), np.array([4])
    out = opt.replan(sc, sc.centres[0], route, added)
    n, initial, rounds = seen[-1]
    assert n == 4 and np.array_equal(initial, [2, 0, 3])          # pending = [2, 4, 7, 9]
    assert rounds == belief.replan_rounds(4)
    assert set(out.tolist()) <= {2, 4, 7, 9}
    out = opt.replan(sc, sc.centres[0], np.array([7, 2, 7, 9]), added)   # a repeated hotspot: once
    assert np.array_equal(seen[-1][1], [2, 0, 3]) and len(out) > 0


def test_a_deadline_shorter_than_any_service_serves_nothing_and_does_not_fail(bundle):
    sc = random_scenario(6, 3)
    for deadline in (1.0, 150.0):
        inf = InFlight(bundle.world, threshold=threshold(bundle), hidden_demand=True)
        res = simulate_mission(sc, make_planner("ain", bundle, seed=0),
                               params=MissionParams(deadline_s=deadline), inflight=inf)
        assert res.served == () and res.deadline_met
        assert {r for _, r in res.missed} == {"deadline"}
