"""Planner ``ql``: the modified Q-learning baseline at test time (paper §4; docs/model.md §5).

Like ``ain-paper`` it first builds the reference word over the mission's normal letters (the same
:func:`~uavai.planners.ain_paper.split_letters`, :func:`~uavai.planners.ain_paper.probable_words` and
:func:`~uavai.planners.ain_paper.reference_word`, with the same ``n`` and the same generator drawn
from the seed, so both planners start from the same word). It then inserts the novel letters with the
probabilistic Q-table instead of the expected surprise:

- *mission nodes*: node 0 is the depot, node ``i + 1`` the scenario's hotspot ``i`` (as in
  :class:`uavai.routing.problem.Problem`); each node takes the Q-values of a *proxy* letter of the table: a
  known letter is its own proxy, a novel letter borrows its nearest known letter by centre distance
  (the depot is never a proxy of a hotspot);
- *mission Q-matrix*: ``Q_m[i, j] = Q[proxy_i, proxy_j]``; when two different nodes share a proxy
  (a novel letter next to its proxy, or two novel letters with the same nearest letter) the table has
  no value for the pair, and ``Q_m[i, j]`` is the best value of the proxy's row
  (``max_a Q[proxy_i, a]``, a != proxy_i): neighbours that close are treated as the proxy's best
  transition;
- *transition probabilities*: ``P(j | i) = softmax_j(Q_m[i, j] / T)`` over every other mission node
  (the probabilistic Q-table restricted to the mission; the temperature ``T`` defaults to the one
  stored with the table);
- *insertion*: novel letters are inserted one at a time, in the scenario's order. Inserting ``x`` in
  the edge ``(u, v)`` of the current word is scored by ``P(x | u) * P(v | x)``, the probability of the
  two new transitions; ``insertion="argmax"`` (the default) takes the best edge (the first on ties),
  ``insertion="sample"`` draws the edge with probability proportional to its score from the
  planner's generator.

Replanning after an event inserts the added letters the same way into the remaining route
``start -> route -> depot``; the start node borrows the Q-values of the letter (depot included)
nearest to where the UAV is.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from uavai.errors import ModelFileError
from uavai.learning.model_checks import check_qtable
from uavai.learning.qlearning import QTable
from uavai.network.scenario import Scenario
from uavai.params import check_int, check_range
from uavai.planners.active_inference import N_WORDS, known_reference
from uavai.planners.base import PlannerError, check_seed, replan_inputs
from uavai.planners.registry import planner_factory

INSERTIONS = ("argmax", "sample")
#: Options of :func:`factory` (``make_planner("ql", model, seed=..., **options)``).
OPTIONS = ("n_words", "temperature", "insertion")


def nearest_letters(points: np.ndarray, letter_centres: np.ndarray, candidates: np.ndarray) -> np.ndarray:
    """For each point (P, 2), the candidate letter index (from ``candidates``) of nearest centre
    (ties to the first candidate)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    cand = np.asarray(candidates, dtype=np.int64)
    if cand.size == 0:
        raise PlannerError("ql: the Q-table has no known letter to borrow Q-values from")
    d2 = ((points[:, None, :] - letter_centres[cand][None, :, :]) ** 2).sum(axis=-1)
    return cand[np.argmin(d2, axis=1)]


def mission_log_policy(q: np.ndarray, proxies: np.ndarray, temperature: float) -> np.ndarray:
    """``log P(j | i)`` over mission nodes whose Q-values are those of letters ``proxies`` (see the
    module docstring); the diagonal is ``-inf`` (a node never follows itself)."""
    proxies = np.asarray(proxies, dtype=np.int64)
    n = len(proxies)
    qm = q[np.ix_(proxies, proxies)].astype(float, copy=True)
    off = q.copy()
    np.fill_diagonal(off, -np.inf)
    row_best = off.max(axis=1) if q.shape[0] > 1 else np.zeros(q.shape[0])
    row_best = np.where(np.isfinite(row_best), row_best, 0.0)
    same = proxies[:, None] == proxies[None, :]
    qm = np.where(same, row_best[proxies][:, None], qm)
    z = qm / temperature
    z[np.diag_indices(n)] = -np.inf
    if n == 1:
        return z
    top = z.max(axis=1, keepdims=True)
    return z - top - np.log(np.exp(z - top).sum(axis=1, keepdims=True))


def insert_letters(log_policy: np.ndarray, path: Sequence[int], new_nodes: Sequence[int], *,
                   insertion: str = "argmax", rng: np.random.Generator | None = None) -> list[int]:
    """Insert ``new_nodes`` one at a time into ``path`` (a node sequence with both ends fixed).

    Node ``x`` goes into the edge ``(u, v)`` maximising (``argmax``) or drawn in proportion to
    (``sample``) ``P(x | u) P(v | x)``; the ends of ``path`` never move.
    """
    if insertion not in INSERTIONS:
        raise PlannerError(f"ql: insertion expected one of {', '.join(INSERTIONS)}, got {insertion!r}")
    if insertion == "sample" and rng is None:
        raise PlannerError("ql: insertion='sample' needs a generator")
    out = [int(x) for x in path]
    if len(out) < 2:
        raise PlannerError("ql: a path to insert into needs both ends")
    for x in new_nodes:
        x = int(x)
        u = np.asarray(out[:-1])
        v = np.asarray(out[1:])
        score = log_policy[u, x] + log_policy[x, v]
        if insertion == "argmax":
            k = int(np.argmax(score))
        else:
            w = np.exp(score - score.max())
            k = int(rng.choice(len(w), p=w / w.sum()))
        out.insert(k + 1, x)
    return out


class QLPlanner:
    """Reference word as in ``ain-paper``, then novel letters inserted with the probabilistic Q-table."""

    name = "ql"

    def __init__(self, world: Any, qtable: QTable, *, seed: int = 0, n_words: int | None = None,
                 temperature: float | None = None, insertion: str = "argmax") -> None:
        if insertion not in INSERTIONS:
            raise PlannerError(f"ql: insertion expected one of {', '.join(INSERTIONS)}, got {insertion!r}")
        t = qtable.params.temperature if temperature is None else temperature
        check_range("ql", "temperature", t, 0.0, None, lo_open=True)
        if n_words is not None:
            check_int("ql: n_words", n_words, 1, error=PlannerError)
        self.world = world
        self.qtable = qtable
        self.seed = check_seed(self.name, seed)
        self.n_words = n_words
        self.temperature = float(t)
        self.insertion = insertion
        self._q_centres = _letter_centres(world, qtable)
        # letters the Q-table has learned from: hotspot letters that occur in a training word
        in_words = world.known(list(qtable.letters))
        self._known = np.array([i for i in range(len(qtable.letters)) if i != qtable.depot and in_words[i]],
                               dtype=np.int64)
        self._qpos = {h: i for i, h in enumerate(qtable.letters)}

    # --- mission nodes ------------------------------------------------------------------------

    def _proxies(self, scenario: Scenario, extra_points: np.ndarray | None = None) -> np.ndarray:
        """Proxy letter of node 0 (depot), of every hotspot node, then of each extra point (nearest
        letter, depot included).

        A hotspot is its own proxy only when it is a normal letter (``split_letters``: its id in a
        training word, at its training place); a novel one (a new id, or a known id elsewhere)
        borrows the nearest letter the table learned from.
        """
        prox = np.empty(scenario.n + 1, dtype=np.int64)
        prox[0] = self.qtable.depot
        normal = self.world.known(scenario.ids, scenario.centres)
        novel = []
        for i, h in enumerate(scenario.ids):
            j = self._qpos.get(h)
            if j is None or not normal[i]:
                novel.append(i)
            else:
                prox[i + 1] = j
        if novel:
            prox[np.asarray(novel) + 1] = nearest_letters(scenario.centres[novel], self._q_centres,
                                                          self._known)
        if extra_points is not None:
            every = np.concatenate([[self.qtable.depot], self._known]).astype(np.int64)
            prox = np.concatenate([prox, nearest_letters(extra_points, self._q_centres, every)])
        return prox

    def _generator(self) -> np.random.Generator:
        return np.random.default_rng(self.seed)

    # --- Planner protocol ---------------------------------------------------------------------

    def plan(self, scenario: Scenario) -> np.ndarray:
        """Reference word over the normal letters, then each novel letter at its most probable edge."""
        rng = self._generator()
        word, novel = _reference_route(self.world, scenario, rng, self.n_words)
        if len(novel) == 0:
            return np.asarray(word, dtype=np.int64)
        logp = mission_log_policy(self.qtable.q, self._proxies(scenario), self.temperature)
        path = insert_letters(logp, [0, *(np.asarray(word) + 1), 0], np.asarray(novel) + 1,
                              insertion=self.insertion, rng=rng)
        return np.asarray(path[1:-1], dtype=np.int64) - 1

    def replan(self, scenario: Scenario, start_xy: np.ndarray, route: np.ndarray,
               added: np.ndarray) -> np.ndarray:
        """Insert ``added`` into ``start -> route -> depot`` the same way (an open path back)."""
        start, route, added = replan_inputs("ql", scenario.n, start_xy, route, added)
        if added.size == 0:
            return route.copy()
        logp = mission_log_policy(self.qtable.q, self._proxies(scenario, start[None, :]), self.temperature)
        start_node = scenario.n + 1
        path = insert_letters(logp, [start_node, *(route + 1), 0], added + 1,
                              insertion=self.insertion, rng=self._generator())
        return np.asarray(path[1:-1], dtype=np.int64) - 1


def _letter_centres(world: Any, qtable: QTable) -> np.ndarray:
    """Centres (L, 2) of the Q-table's letters, from the world model."""
    index = world.letter_index
    missing = [h for h in qtable.letters if h not in index]
    if missing:
        raise PlannerError(f"ql: the Q-table and the world model disagree: letter(s) "
                           f"{', '.join(missing[:5])} are not in the world model")
    return np.asarray(world.letter_centres, dtype=float)[[index[h] for h in qtable.letters]]


def _reference_route(world: Any, scenario: Scenario, rng: np.random.Generator,
                     n_words: int | None) -> tuple[np.ndarray, np.ndarray]:
    """(reference word as scenario indices, novel hotspot indices in scenario order).

    The reference word is ``ain-paper``'s (steps 1-3 of §3.2, same ``n_words`` and generator).
    """
    ref = known_reference(world, scenario, N_WORDS if n_words is None else n_words, rng)
    pos = {h: i for i, h in enumerate(scenario.ids)}
    word = np.array([pos[h] for h in ref], dtype=np.int64)
    in_ref = set(ref)
    novel = np.array([i for i, h in enumerate(scenario.ids) if h not in in_ref], dtype=np.int64)
    return word, novel


@planner_factory(kind="learned", needs_model=True,
                 description="modified Q-learning baseline (paper §4) on the trained Q-table")
def factory(bundle: Any, *, seed: int = 0, **options: Any) -> QLPlanner:
    """Planner ``ql`` on a loaded model bundle (:func:`uavai.learning.model_io.load_model`)."""
    if bundle is None:
        raise PlannerError("ql: needs a model file (uavai train --out MODEL, then --model MODEL)")
    extra = getattr(bundle, "extra", None) or {}
    section = extra.get("qtable")
    if section is None:
        where = getattr(bundle, "path", None) or "the model"
        raise PlannerError(f"ql: {where} has no Q-table (qtable section); retrain it with `uavai train` "
                           "(without --no-ql)")
    try:
        qtable = QTable.from_arrays(section)
        check_qtable(qtable, bundle.world)
    except ValueError as exc:          # letters or values no Q-learning of this world model gives
        where = getattr(bundle, "path", None) or "model file"
        raise ModelFileError(f"{where}: qtable section: {exc}") from None
    except ModelFileError as exc:
        where = getattr(bundle, "path", None)
        raise ModelFileError(str(exc).replace("model file", str(where), 1) if where else str(exc)) from None
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise PlannerError(f"ql: unknown option(s) {', '.join(unknown)}; "
                           f"expected some of {', '.join(OPTIONS)}")
    return QLPlanner(bundle.world, qtable, seed=seed, **options)
