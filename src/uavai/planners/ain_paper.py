"""``ain-paper``: the literal active-inference planner of paper §3.2.

1. split the letters into normal letters (in the dictionary) and novel letters;
2. draw n probable words over the normal letters from Pi restricted to the letters not yet used (eq. 5);
3. take as reference the candidate of least Levenshtein distance to the dictionary (eq. 6);
4. insert the novel letters one at a time (in the scenario's order), each at the edge whose candidate
   word has the least expected surprise (Bhattacharyya distance between the Kalman predictions of the
   candidate and of the current reference, eqs. 7-8);
5. online (``replan``): step 4 on the remaining route, from where the UAV is.

The steps live in :mod:`uavai.planners.active_inference`; this module only strings them together.
Every choice the paper leaves open is listed in docs/planner.md.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uavai.errors import ParameterError
from uavai.learning.world_model import MODES, WorldModel
from uavai.network.airspace import flight_table
from uavai.network.scenario import Scenario
from uavai.params import check_int
from uavai.planners.active_inference import N_WORDS, insert_by_surprise, known_reference, world_of
from uavai.planners.base import check_seed, replan_inputs
from uavai.planners.registry import planner_factory

#: Most bins of Pi conditioned on the time left (``pi_bins``; 1: the global Pi, the default).
MAX_PI_BINS = 16


class AInPaperPlanner:
    """The literal §3.2 planner (``ain-paper``). See the module docstring for the steps.

    Each ``plan`` call draws from a fresh generator seeded with ``seed``, so a plan depends only on the
    seed and the scenario (the same in serial and parallel runs).
    """

    name = "ain-paper"

    def __init__(self, world: WorldModel, *, seed: int = 0, n_words: int = N_WORDS,
                 mode: str = "generalized", pi_bins: int = 1) -> None:
        check_int("ain-paper: n_words", n_words, 1)
        check_int("ain-paper: pi_bins", pi_bins, 1, hi=MAX_PI_BINS)
        if mode not in MODES:
            raise ParameterError(f"ain-paper: mode expected one of {', '.join(MODES)}, got {mode!r}")
        self.world = world
        self.seed = check_seed(self.name, seed)
        self.n_words = n_words
        self.mode = mode
        self.pi_bins = pi_bins

    def reference(self, scenario: Scenario, rng: np.random.Generator) -> tuple[str, ...]:
        """Steps 1-3: the reference word over the scenario's normal letters."""
        return known_reference(self.world, scenario, self.n_words, rng, self.pi_bins)

    def plan(self, scenario: Scenario) -> np.ndarray:
        rng = np.random.default_rng(self.seed)
        ref = self.reference(scenario, rng)
        pos = {h: i for i, h in enumerate(scenario.ids)}
        mean, cov = self.world.node_tables(scenario.ids, scenario.centres, scenario.depot, mode=self.mode,
                                           flight_m=flight_table(scenario))
        seq = np.array([0, *(pos[h] + 1 for h in ref), 0], dtype=np.int64)
        in_ref = set(ref)
        novel = [i + 1 for i, h in enumerate(scenario.ids) if h not in in_ref]
        seq = insert_by_surprise(mean, cov, seq, novel, self.world.obs_var)
        return seq[1:-1] - 1

    def replan(self, scenario: Scenario, start_xy: np.ndarray, route: np.ndarray,
               added: np.ndarray) -> np.ndarray:
        """Step 5: insert ``added`` into the remaining route start -> route -> depot by least surprise."""
        start_xy, route, added_ = replan_inputs(self.name, scenario.n, start_xy, route, added)
        added = added_.tolist()
        if not added:
            return route.copy()
        mean, cov = self.world.node_tables(scenario.ids, scenario.centres, scenario.depot, mode=self.mode,
                                           start_xy=start_xy,
                                           flight_m=flight_table(scenario, start_xy=start_xy))
        start = scenario.n + 1
        seq = np.concatenate([[start], route + 1, [0]]).astype(np.int64)
        seq = insert_by_surprise(mean, cov, seq, [a + 1 for a in added], self.world.obs_var)
        return seq[1:-1] - 1


@planner_factory(kind="learned", needs_model=True,
                 description="AIn as literally written in paper §3.2")
def factory(bundle: Any, *, seed: int = 0, **options: Any) -> AInPaperPlanner:
    """``make_planner("ain-paper", bundle, seed=...)``: options ``n_words``, ``mode``, ``pi_bins``."""
    return AInPaperPlanner(world_of(bundle), seed=seed, **options)
