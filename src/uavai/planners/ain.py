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
   step (not in the scenario's order), eq. 7-8 evaluated for every pair (numba; pooled tables in
   their factored form, :meth:`~uavai.learning.world_model.WorldModel.node_parts`, no N x N array);
5. the word is refined by surprise-reducing local edits: 2-opt and Or-opt moves (and double-bridge
   kicks) scored by the same predictions, i.e. the predicted completion time of the word: pooled, the
   predicted edge times are the flight times plus a per-node constant, so
   :func:`uavai.routing.kernels.local_search.optimise_points` runs on the coordinates; generalized,
   :func:`uavai.routing.kernels.local_search.improve_tour` on the matrix of predicted edge times (and so,
   pooled too, on a city map with no-fly zones, whose flights are not straight lines);
6. online: the letters that appear are inserted by least surprise into the remaining route from the
   UAV's position, then the open path is refined by local search only (no kicks); the planner keeps
   each hotspot's prediction between replans (:class:`HotspotParts`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from uavai.errors import ParameterError
from uavai.learning.world_model import MODES, WorldModel
from uavai.network.airspace import flight_table, scenario_airspace
from uavai.network.scenario import Scenario
from uavai.params import check_int
from uavai.planners.active_inference import (
    expected_free_energy,
    insert_by_surprise,
    insert_least_surprise,
    insert_least_surprise_parts,
    predicted_time_cost,
    predicted_word_time,
    probable_words,
    reference_word,
    split_letters,
    warm_up,
    world_of,
)
from uavai.planners.base import check_seed, replan_inputs
from uavai.planners.registry import planner_factory
from uavai.routing import improve_path, improve_tour, optimise_points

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
        self._cache = HotspotParts(world)
        warm_up()

    def kicks(self, n_nodes: int) -> int:
        """Kicks of the refinement: ``max_kicks`` if given, else 5 per node (about 6 ms at N = 100)."""
        return self.max_kicks if self.max_kicks is not None else 5 * n_nodes

    def _reference_seq(self, scenario: Scenario, time_of, rng: np.random.Generator) -> np.ndarray:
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
        g = [time_of(s) for s in seqs]
        return seqs[int(np.argmin(g))]

    def _parts(self, scenario: Scenario) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Points, letter parts and covariances of the nodes depot, hotspots 1..N (pooled, factored)."""
        lm, lc = self._cache.hotspots(scenario.ids, scenario.centres)
        dm, dc = self._cache.depot(scenario.depot)
        return (np.vstack([scenario.depot.reshape(1, 2), scenario.centres]), np.concatenate([dm, lm]),
                np.concatenate([dc, lc]))

    def plan(self, scenario: Scenario) -> np.ndarray:
        rng = np.random.default_rng(self.seed)
        flight = flight_table(scenario)        # around no-fly zones: the tables (not the coordinates)
        pooled = self.mode == "pooled" and flight is None
        if pooled:
            pts, lm, lc = self._parts(scenario)
            unit = self.world.flight_unit
            seq = self._reference_seq(scenario, lambda s: predicted_word_time(pts, lm, unit, s), rng)
        else:
            mean, cov = self.world.node_tables(scenario.ids, scenario.centres, scenario.depot, mode=self.mode,
                                               flight_m=flight)
            seq = self._reference_seq(scenario, lambda s: expected_free_energy(mean, cov, s), rng)
        present = set(seq.tolist())
        novel = np.array([v for v in range(1, scenario.n + 1) if v not in present], dtype=np.int64)
        if self.insertion == "global" and pooled:
            seq = insert_least_surprise_parts(pts, lm, lc, unit, seq, novel, self.world.obs_var)
        elif self.insertion == "global":
            seq = insert_least_surprise(mean, cov, seq, novel, self.world.obs_var)
        else:
            if pooled:
                mean, cov = self.world.node_tables(scenario.ids, scenario.centres, scenario.depot,
                                                   mode=self.mode, flight_m=flight)
            seq = insert_by_surprise(mean, cov, seq, novel, self.world.obs_var)
        if self.refine and scenario.n >= 3:
            kicks = self.kicks(len(seq) - 1)
            if pooled:      # predicted edge times = flight + a per-node constant: the same tour order
                tour = optimise_points(pts, seq[:-1], max_kicks=kicks, seed=self.seed)
            else:
                tour = improve_tour(predicted_time_cost(mean), seq[:-1], max_kicks=kicks, seed=self.seed)
            tour = np.roll(tour, -int(np.flatnonzero(tour == 0)[0]))
            return tour[1:] - 1
        return seq[1:-1] - 1

    def replan(self, scenario: Scenario, start_xy: np.ndarray, route: np.ndarray,
               added: np.ndarray) -> np.ndarray:
        """Insert ``added`` by least surprise into start -> route -> depot, then refine the open path."""
        start_xy, route, added = replan_inputs(self.name, scenario.n, start_xy, route, added)
        if len(added) == 0:
            return route.copy()
        if self.mode != "pooled" or scenario_airspace(scenario) is not None:
            return self._replan_tables(scenario, start_xy, route, added)
        # local nodes: 0 the depot, 1..r the route, r + 1..r + k the added hotspots, r + k + 1 the start
        lm, lc = self._cache.hotspots(scenario.ids, scenario.centres)
        dm, dc = self._cache.depot(scenario.depot)
        hot = np.concatenate([route, added])
        pts = np.vstack([scenario.depot.reshape(1, 2), scenario.centres[hot], start_xy.reshape(1, 2)])
        lm_ = np.concatenate([dm, lm[hot], np.zeros((1, 2))])
        lc_ = np.concatenate([dc, lc[hot], np.zeros((1, 2, 2))])
        r, k = len(route), len(added)
        seq = np.concatenate([[r + k + 1], np.arange(1, r + 1), [0]]).astype(np.int64)
        seq = insert_least_surprise_parts(pts, lm_, lc_, self.world.flight_unit, seq,
                                          np.arange(r + 1, r + k + 1), self.world.obs_var)
        if self.replan_refine and len(seq) > 3:
            m = len(seq)
            out = optimise_points(pts[seq], np.arange(m), fixed_edge=(m - 1, 0), seed=self.seed)
            out = np.roll(out, -int(np.flatnonzero(out == 0)[0]))
            if out[-1] != m - 1:
                out[1:] = out[1:][::-1]
            seq = seq[out]
        return hot[seq[1:-1] - 1]

    def _replan_tables(self, scenario: Scenario, start_xy: np.ndarray, route: np.ndarray,
                       added: np.ndarray) -> np.ndarray:
        """:meth:`replan` on the tables ((N + 2)^2, rebuilt at every call): generalized, or around
        no-fly zones (flight distances from :func:`uavai.network.airspace.flight_table`)."""
        mean, cov = self.world.node_tables(scenario.ids, scenario.centres, scenario.depot, mode=self.mode,
                                           start_xy=start_xy,
                                           flight_m=flight_table(scenario, start_xy=start_xy))
        start = scenario.n + 1
        seq = np.concatenate([[start], route + 1, [0]]).astype(np.int64)
        seq = insert_least_surprise(mean, cov, seq, added + 1, self.world.obs_var)
        if self.replan_refine and len(seq) > 3:
            nodes = seq
            sub = predicted_time_cost(mean)[np.ix_(nodes, nodes)]
            path = improve_path(sub, np.arange(len(nodes)), max_kicks=0, seed=self.seed)
            seq = nodes[path]
        return seq[1:-1] - 1


class HotspotParts:
    """The pooled predictions of a scenario's hotspots (letter part [R, tau] and its covariance, by
    :meth:`~uavai.learning.world_model.WorldModel.letter_predictions`), kept between calls.

    A hotspot's row depends on its id and place only, so a new scenario reuses every row of a hotspot
    it has seen at the same place and computes only the others: an appearance adds one row, a
    disappearance drops one, a users change touches none. ``computed`` counts the rows computed.
    """

    def __init__(self, world: WorldModel) -> None:
        self.world = world
        self.ids: tuple[str, ...] = ()
        self.centres = np.zeros((0, 2))
        self.lm = np.zeros((0, 2))
        self.lc = np.zeros((0, 2, 2))
        self.index: dict[str, int] = {}
        self.computed = 0
        self._depot: tuple[bytes, np.ndarray, np.ndarray] | None = None

    def hotspots(self, ids: Sequence[str], centres: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 2) letter parts and (N, 2, 2) covariances of the hotspots ``ids`` at ``centres``."""
        ids = tuple(ids)
        centres = np.asarray(centres, dtype=float).reshape(-1, 2)
        if ids == self.ids and np.array_equal(centres, self.centres):
            return self.lm, self.lc
        rows = np.fromiter((self.index.get(h, -1) for h in ids), dtype=np.int64, count=len(ids))
        same = rows >= 0
        same[same] = (self.centres[rows[same]] == centres[same]).all(axis=1)
        lm = np.empty((len(ids), 2))
        lc = np.empty((len(ids), 2, 2))
        lm[same] = self.lm[rows[same]]
        lc[same] = self.lc[rows[same]]
        new = np.flatnonzero(~same)
        if len(new):
            lm[new], lc[new] = self.world.letter_predictions([ids[i] for i in new], centres[new])
            self.computed += len(new)
        self.ids, self.centres, self.lm, self.lc = ids, centres.copy(), lm, lc
        self.index = {h: i for i, h in enumerate(ids)}
        return lm, lc

    def depot(self, depot_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(1, 2) letter part and (1, 2, 2) covariance of the depot at ``depot_xy``."""
        key = np.asarray(depot_xy, dtype=float).tobytes()
        if self._depot is None or self._depot[0] != key:
            _, lm, lc = self.world.node_parts((), np.zeros((0, 2)), depot_xy)
            self._depot = (key, lm, lc)
        return self._depot[1], self._depot[2]


@planner_factory(kind="learned", needs_model=True,
                 description="AIn: active inference on the world model, improved (docs/planner.md)")
def factory(bundle: Any, *, seed: int = 0, **options: Any) -> AInPlanner:
    """``make_planner("ain", bundle, seed=...)``; options as :class:`AInPlanner`."""
    return AInPlanner(world_of(bundle), seed=seed, **options)
