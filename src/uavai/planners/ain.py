"""``ain`` (the default planner): active inference in the same framework as ``ain-paper``, improved.

Same world model, same steps, each one sharpened (the measured effect of each is in docs/planner.md):

1. the letters are split into normal and novel ones (:func:`~uavai.planners.active_inference.split_letters`);
2. n probable words are drawn from Pi (:func:`~uavai.planners.active_inference.probable_words`), and the
   reference word is the one of least *expected free energy* G(w): the predicted completion time of
   the word (the risk against the preference for short missions; the sum-rate is the same for every
   ordering of the same letters, and so is the ambiguity, the predicted variance) - not Levenshtein;
3. the increments are *pooled* per letter (the flight part of a generalized letter is c_ij / v
   exactly; only the service part is estimated, from every occurrence of the letter);
4. the novel letters are inserted by least expected surprise over all (letter, edge) pairs at each
   step (not in the scenario's order), eq. 7-8 evaluated for every pair (numba);
5. the word is refined by surprise-reducing local edits: 2-opt and Or-opt moves (and double-bridge
   kicks) scored by the same predictions, i.e. the predicted completion time of the word, with
   :func:`uavai.routing.local_search.improve_tour` on the matrix of predicted edge times;
6. online: the letters that appear are inserted by least surprise into the remaining route from the
   UAV's position, then the open path is refined by local search only (no kicks).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uavai.errors import ParameterError
from uavai.learning.world_model import MODES, WorldModel
from uavai.network.scenario import Scenario
from uavai.params import check_int
from uavai.planners.active_inference import (
    expected_free_energy,
    insert_by_surprise,
    insert_least_surprise,
    predicted_time_cost,
    probable_words,
    reference_word,
    split_letters,
    warm_up,
    world_of,
)
from uavai.planners.base import check_seed, replan_inputs
from uavai.planners.registry import planner_factory
from uavai.routing.local_search import improve_path, improve_tour

REFERENCES = ("efe", "levenshtein", "none")
INSERTIONS = ("global", "ordered")


class AInPlanner:
    """The improved active-inference planner (``ain``). Options (each step can be switched off for the
    ablation in docs/planner.md): ``reference`` ("efe", "levenshtein", "none"), ``n_words``, ``mode``
    ("pooled", "generalized"), ``insertion`` ("global", "ordered"), ``refine`` (bool), ``max_kicks``.
    """

    name = "ain"

    def __init__(self, world: WorldModel, *, seed: int = 0, n_words: int = 16, reference: str = "efe",
                 mode: str = "pooled", insertion: str = "global", refine: bool = True,
                 max_kicks: int | None = None, replan_refine: bool = True) -> None:
        if reference not in REFERENCES:
            raise ParameterError(f"ain: reference expected one of {', '.join(REFERENCES)}, got {reference!r}")
        if insertion not in INSERTIONS:
            raise ParameterError(f"ain: insertion expected one of {', '.join(INSERTIONS)}, got {insertion!r}")
        if mode not in MODES:
            raise ParameterError(f"ain: mode expected one of {', '.join(MODES)}, got {mode!r}")
        check_int("ain: n_words", n_words, 1)
        if max_kicks is not None:
            check_int("ain: max_kicks", max_kicks)
        for flag, value in (("refine", refine), ("replan_refine", replan_refine)):
            if not isinstance(value, bool | np.bool_):
                raise ParameterError(f"ain: {flag} expected true or false, got {value!r}")
        self.world = world
        self.seed = check_seed(self.name, seed)
        self.n_words = n_words
        self.reference = reference
        self.mode = mode
        self.insertion = insertion
        self.refine = refine
        self.max_kicks = max_kicks
        self.replan_refine = replan_refine
        warm_up()

    def kicks(self, n_nodes: int) -> int:
        """Kicks of the refinement: ``max_kicks`` if given, else 5 per node (about 6 ms at N = 100)."""
        return self.max_kicks if self.max_kicks is not None else 5 * n_nodes

    def _reference_seq(self, scenario: Scenario, mean: np.ndarray, cov: np.ndarray,
                       rng: np.random.Generator) -> np.ndarray:
        known = split_letters(self.world, scenario.ids, scenario.centres)
        known_ids = [h for h, k in zip(scenario.ids, known, strict=True) if k]
        pos = {h: i + 1 for i, h in enumerate(scenario.ids)}
        if self.reference == "none" or not known_ids:
            return np.array([0, 0], dtype=np.int64)
        words = probable_words(self.world, known_ids, self.n_words, rng)
        if self.reference == "levenshtein":
            ref = reference_word(self.world, words)
            return np.array([0, *(pos[h] for h in ref), 0], dtype=np.int64)
        seqs = [np.array([0, *(pos[h] for h in w), 0], dtype=np.int64) for w in words]
        g = [expected_free_energy(mean, cov, s) for s in seqs]
        return seqs[int(np.argmin(g))]

    def plan(self, scenario: Scenario) -> np.ndarray:
        rng = np.random.default_rng(self.seed)
        mean, cov = self.world.node_tables(scenario.ids, scenario.centres, scenario.depot, mode=self.mode)
        seq = self._reference_seq(scenario, mean, cov, rng)
        present = set(seq.tolist())
        novel = np.array([v for v in range(1, scenario.n + 1) if v not in present], dtype=np.int64)
        if self.insertion == "global":
            seq = insert_least_surprise(mean, cov, seq, novel, self.world.obs_var)
        else:
            seq = insert_by_surprise(mean, cov, seq, novel, self.world.obs_var)
        if self.refine and scenario.n >= 3:
            tour = improve_tour(predicted_time_cost(mean), seq[:-1], max_kicks=self.kicks(len(seq) - 1),
                                seed=self.seed)
            tour = np.roll(tour, -int(np.flatnonzero(tour == 0)[0]))
            return tour[1:] - 1
        return seq[1:-1] - 1

    def replan(self, scenario: Scenario, start_xy: np.ndarray, route: np.ndarray,
               added: np.ndarray) -> np.ndarray:
        """Insert ``added`` by least surprise into start -> route -> depot, then refine the open path."""
        start_xy, route, added = replan_inputs(self.name, scenario.n, start_xy, route, added)
        if len(added) == 0:
            return route.copy()
        mean, cov = self.world.node_tables(scenario.ids, scenario.centres, scenario.depot, mode=self.mode,
                                           start_xy=start_xy)
        start = scenario.n + 1
        seq = np.concatenate([[start], route + 1, [0]]).astype(np.int64)
        seq = insert_least_surprise(mean, cov, seq, added + 1, self.world.obs_var)
        if self.replan_refine and len(seq) > 3:
            nodes = seq
            sub = predicted_time_cost(mean)[np.ix_(nodes, nodes)]
            path = improve_path(sub, np.arange(len(nodes)), max_kicks=0, seed=self.seed)
            seq = nodes[path]
        return seq[1:-1] - 1


@planner_factory(kind="learned", needs_model=True,
                 description="AIn: active inference on the world model, improved (docs/planner.md)")
def factory(bundle: Any, *, seed: int = 0, **options: Any) -> AInPlanner:
    """``make_planner("ain", bundle, seed=...)``; options as :class:`AInPlanner`."""
    return AInPlanner(world_of(bundle), seed=seed, **options)
