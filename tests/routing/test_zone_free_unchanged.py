"""Without no-fly zones every output is today's (docs/airspace.md): routes of the
solvers (closed, open from a start, under a budget), a fleet's routes, and missions of the planners
with events, against ``data/zone_free_golden.json``, written by this file's :func:`outputs` on the
code before the zones' distance option (``python tests/routing/test_zone_free_unchanged.py``)."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from uavai.learning.demonstrations import make_demonstrations
from uavai.learning.qlearning import train_qtable
from uavai.learning.world_model import learn_world_model
from uavai.mission.simulator import simulate_mission
from uavai.network.events import generate_events_for
from uavai.network.fleet import Fleet
from uavai.network.scenario import random_scenario
from uavai.params import TSPWPParams
from uavai.planners import make_planner
from uavai.routing import FleetProblem, Problem, solve, solve_fleet

GOLDEN = Path(__file__).parent / "data" / "zone_free_golden.json"


def outputs() -> dict:
    out: dict = {}
    for n in (8, 30, 120):
        for seed in (0, 1):
            s = random_scenario(n, seed, which="uniform")
            full = Problem.from_scenario(s)
            base = solve(full, "default", seed=seed)
            budget = 0.5 * base.metrics.completion_time_s
            for solver in ("default", "ils", "two-opt"):
                for label, p in (("closed", full),
                                 ("budget", Problem.from_scenario(s, TSPWPParams(budget_s=budget))),
                                 ("start", Problem(s.depot, s.centres, full.prize_mbps, full.service_s,
                                                   full.speed_mps, full.weights,
                                                   start=np.array([123.0, 456.0])))):
                    sol = solve(p, solver, seed=seed)
                    out[f"{n}/{seed}/{solver}/{label}"] = [sol.route.tolist(), sol.metrics.distance_m]
            fp = FleetProblem.from_scenario(s, Fleet.shared(s.depot, 2))
            out[f"{n}/{seed}/fleet"] = [r.tolist() for r in solve_fleet(fp, "default", seed=seed).routes]
    demos = make_demonstrations(200, 0, workers=1, progress=False)
    world = learn_world_model(demos, prior_samples=200)
    q = train_qtable(demos.words, np.random.default_rng(0), letters=world.letters)
    bundle = SimpleNamespace(world=world, extra={"qtable": q.to_arrays()}, path="m.npz")
    for seed in (0, 1):
        s = random_scenario(12, seed)
        schedule = generate_events_for(s, seed, n_appear=3, n_disappear=2, n_users=2)
        for method in ("optimizer", "ain", "ain-paper", "ql"):
            res = simulate_mission(s, make_planner(method, None if method == "optimizer" else bundle,
                                                   seed=seed), schedule)
            out[f"mission/{seed}/{method}"] = [list(res.served), res.distance_m, res.completion_time_s]
    return out


def test_zone_free_outputs_are_today_s():
    want = json.loads(GOLDEN.read_text())
    got = json.loads(json.dumps(outputs()))
    assert got.keys() == want.keys()
    for key in want:
        assert got[key] == want[key], key


if __name__ == "__main__":
    GOLDEN.write_text(json.dumps(outputs(), indent=0) + "\n")
