"""ain's replanning keeps its per-hotspot predictions between events: the same plans as from scratch."""

from __future__ import annotations

import numpy as np
import pytest

from uavai.learning.demonstrations import make_demonstrations
from uavai.learning.world_model import learn_world_model
from uavai.mission.simulator import simulate_mission
from uavai.network.events import APPEAR, generate_events_for
from uavai.network.scenario import random_scenario
from uavai.planners.ain import AInPlanner, HotspotParts
from uavai.routing import validate_route


@pytest.fixture(scope="module")
def world():
    return learn_world_model(make_demonstrations(200, 2, workers=1, progress=False))


class _FromScratchToo:
    """ain replanning with its kept predictions; each replan is also made by a fresh planner (which
    builds everything from scratch) and both answers are recorded."""

    name = "ain"

    def __init__(self, world, seed: int) -> None:
        self.world, self.seed = world, seed
        self.planner = AInPlanner(world, seed=seed)
        self.pairs: list[tuple[np.ndarray, np.ndarray]] = []

    def plan(self, scenario):
        return self.planner.plan(scenario)

    def replan(self, scenario, start_xy, route, added):
        got = self.planner.replan(scenario, start_xy, route, added)
        fresh = AInPlanner(self.world, seed=self.seed).replan(scenario, start_xy, route, added)
        self.pairs.append((got, fresh))
        if len(added):
            lm, lc = self.planner._cache.lm, self.planner._cache.lc
            ref_lm, ref_lc = self.world.letter_predictions(scenario.ids, scenario.centres)
            assert self.planner._cache.ids == tuple(scenario.ids)
            assert np.array_equal(lm, ref_lm) and np.array_equal(lc, ref_lc)
        return got


@pytest.mark.parametrize("seed", range(6))
def test_incremental_replans_equal_replans_from_scratch(world, seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(8, 45))
    sc = random_scenario(n, 40 + seed, which="train" if seed % 3 == 0 else "test")
    schedule = generate_events_for(sc, 40 + seed, n_appear=int(rng.integers(3, 12)),
                                   n_disappear=int(rng.integers(0, n // 2)),
                                   n_users=int(rng.integers(0, n // 2)))
    planner = _FromScratchToo(world, seed)
    result = simulate_mission(sc, planner, schedule)
    assert len(planner.pairs) > 0 and any(e.kind == APPEAR and e.replan_ms is not None
                                          for e in result.events)
    for got, fresh in planner.pairs:
        assert np.array_equal(got, fresh)
    # only the hotspots that appeared were predicted again (each once, at most)
    appeared = sum(e.kind == APPEAR for e in schedule)
    assert planner.planner._cache.computed <= n + appeared


def test_hotspot_parts_follow_any_change(world):
    rng = np.random.default_rng(3)
    sc = random_scenario(40, 5, which="train")
    ids, centres = list(sc.ids), sc.centres.copy()
    parts = HotspotParts(world)
    for step in range(40):
        kind = rng.integers(4)
        if kind == 0 and len(ids) > 1:                         # a hotspot vanishes
            k = int(rng.integers(len(ids)))
            del ids[k]
            centres = np.delete(centres, k, axis=0)
        elif kind == 1:                                        # one appears (a fresh id)
            ids.append(f"new-{step}")
            centres = np.vstack([centres, rng.uniform(0, 2000, (1, 2))])
        elif kind == 2:                                        # a known id at another place: novel
            k = int(rng.integers(len(ids)))
            centres[k] += 5.0
        before = parts.computed
        lm, lc = parts.hotspots(ids, centres)
        ref_lm, ref_lc = world.letter_predictions(ids, centres)
        assert np.array_equal(lm, ref_lm) and np.array_equal(lc, ref_lc)
        assert parts.computed - before <= (1 if step else len(ids))


def test_pooled_replan_is_a_valid_open_path(world):
    sc = random_scenario(60, 9)
    planner = AInPlanner(world, seed=2)
    route = planner.plan(sc)
    again = validate_route(planner.replan(sc, np.array([10.0, 1900.0]), route[10:40], route[:10]), sc.n)
    assert sorted(again.tolist()) == sorted(route[:40].tolist())
