"""``fleet-ain``: active inference for K UAVs (docs/fleet.md), on the world model of ``ain``.

1. **Allocation by least expected surprise.** Each UAV's predicted completion time is the Kalman
   prediction of T_cum along its word (eq. 3c, the world model's node tables for its depot). The
   preference of the fleet is a short mission for every UAV: a prior N(0, P) on each UAV's completion
   time, P = (the predicted work of all hotspots / K)^2. The letters (largest predicted service time
   first) are allocated one at a time: for each UAV, the letter goes on the edge of its word of least
   expected surprise (eq. 7, as ``ain`` inserts), and the UAV chosen is the one whose predicted
   completion time then has the least expected surprise against the preference (Bhattacharyya distance
   of the 1-D Gaussians, eq. 7); with the preference this broad that is the UAV whose predicted
   completion time stays least, so the allocation balances the predicted times.
2. **Each UAV's word** is planned by the AIn core: ``ain`` on the UAV's view (its letters, its depot).
3. **Fleet refinement** by surprise-reducing edits between words: the fleet local search of
   :func:`uavai.routing.fleet.search.improve_fleet` (relocate, swap*, 2-opt*, ruin and recreate) on
   the world model's predicted edge times, i.e. on the predicted completion times of the words, whose
   largest is the predicted makespan (``kicks``, default N).
4. **Online**: a letter that appears goes to the UAV whose plan's expected surprise (its predicted
   completion time against the preference, P = the largest predicted remaining time squared) grows
   least when the letter is inserted on its least-surprise edge; that UAV then replans with ``ain``'s
   online step (least-surprise insertion, open-path refinement).

Honestly: as ``ain`` is an iterated local search on the world model's predictions (docs/planner.md),
``fleet-ain`` is the fleet local search on the same predictions. The world model is the model file's:
the single-UAV one, or one learned from fleet-optimizer demonstrations (``uavai train --uavs K``); the
two give the same makespans within the search's seed noise (docs/fleet.md, the ablation).
``fleet_refine=False`` skips step 3.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uavai.errors import ParameterError
from uavai.learning.world_model import MODES
from uavai.network.airspace import flight_table
from uavai.network.scenario import Scenario
from uavai.params import check_int
from uavai.planners.active_inference import insertion_surprise, predicted_time_cost, word_prediction, world_of
from uavai.planners.base import check_seed
from uavai.planners.fleet import FleetComposite, check_assign, check_depots
from uavai.planners.registry import planner_factory
from uavai.routing import improve_fleet


def surprise_1d(mu: float, var: float, pref_var: float) -> float:
    """Bhattacharyya distance (eq. 7) between N(mu, var) and the preference N(0, pref_var)."""
    s = 0.5 * (var + pref_var)
    return 0.125 * mu * mu / s + 0.5 * np.log(s / np.sqrt(var * pref_var))


class FleetAInPlanner(FleetComposite):
    name = "fleet-ain"
    single_method = "ain"

    def __init__(self, bundle: Any, *, seed: int = 0, kicks: int | None = None, mode: str = "pooled",
                 fleet_refine: bool = True, **options: Any) -> None:
        if kicks is not None:
            check_int("fleet-ain: kicks", kicks)
        if not isinstance(fleet_refine, bool | np.bool_):
            raise ParameterError(f"fleet-ain: fleet_refine expected true or false, got {fleet_refine!r}")
        self.fleet_refine = bool(fleet_refine)
        if mode not in MODES:
            raise ParameterError(f"fleet-ain: mode expected one of {', '.join(MODES)}, got {mode!r}")
        self.world = world_of(bundle)
        self.fleet_kicks = kicks
        self.mode = mode
        super().__init__(bundle, seed=check_seed(self.name, seed), mode=mode, **options)

    # --- tables ------------------------------------------------------------------------------
    def _tables(self, scenario: Scenario, depots: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Node tables (mean, cov) for each UAV's depot (node 0), hotspots 1..N (shared when equal)."""
        out: list[tuple[np.ndarray, np.ndarray]] = []
        seen: dict[tuple[float, float], tuple[np.ndarray, np.ndarray]] = {}
        for d in depots:
            key = (float(d[0]), float(d[1]))
            if key not in seen:
                seen[key] = self.world.node_tables(scenario.ids, scenario.centres, d, mode=self.mode,
                                                   flight_m=flight_table(scenario, depot=d))
            out.append(seen[key])
        return out

    def fleet_time_cost(self, tables: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
        """Symmetric (K + N)^2 predicted edge times: K depots, then the hotspots."""
        k = len(tables)
        base = predicted_time_cost(tables[0][0])
        n = len(base) - 1
        c = np.zeros((k + n, k + n))
        c[k:, k:] = base[1:, 1:]
        for j, (mean, _) in enumerate(tables):
            row = base[0, 1:] if j == 0 else predicted_time_cost(mean)[0, 1:]
            c[j, k:] = row
            c[k:, j] = row
        return c

    # --- plan ---------------------------------------------------------------------------------
    def split(self, scenario: Scenario, depots: np.ndarray) -> list[np.ndarray]:
        """Step 1: letters to UAVs by least expected surprise of the predicted completion times."""
        tables = self._tables(scenario, depots)
        k, n = len(depots), scenario.n
        obs = self.world.obs_var
        mean0 = tables[0][0]
        service = np.array([mean0[v, v, 1] for v in range(1, n + 1)])
        pref_var = max(float((service.sum() + predicted_time_cost(mean0)[0, 1:].mean()) / k) ** 2, 1e-12)
        seqs = [np.array([0, 0], dtype=np.int64) for _ in range(k)]
        mu = np.zeros((k, 2))
        cov = np.zeros((k, 2, 2))
        for j in range(k):
            mu[j], cov[j] = word_prediction(tables[j][0], tables[j][1], seqs[j])
        for v in np.argsort(-service, kind="stable") + 1:
            best = (np.inf, -1, -1)
            for j in range(k):
                mean, cv = tables[j]
                ups = insertion_surprise(mean, cv, seqs[j], int(v), obs, ref=(mu[j], cov[j]))
                t = int(np.argmin(ups))
                a, b = seqs[j][t], seqs[j][t + 1]
                m1 = mu[j, 1] - mean[a, b, 1] + mean[a, v, 1] + mean[v, b, 1]
                c1 = cov[j, 1, 1] - cv[a, b, 1, 1] + cv[a, v, 1, 1] + cv[v, b, 1, 1]
                d = surprise_1d(m1, c1 + obs, pref_var)
                if d < best[0]:
                    best = (d, j, t)
            _, j, t = best
            mean, cv = tables[j]
            a, b = seqs[j][t], seqs[j][t + 1]
            mu[j] += mean[a, v] + mean[v, b] - mean[a, b]
            cov[j] += cv[a, v] + cv[v, b] - cv[a, b]
            seqs[j] = np.insert(seqs[j], t + 1, v)
        return [np.sort(s[1:-1] - 1) for s in seqs]

    def refine(self, scenario: Scenario, depots: np.ndarray, routes: list[np.ndarray]) -> list[np.ndarray]:
        """Step 3: the fleet local search on the predicted times (largest: the predicted makespan);
        ``fleet_refine=False`` keeps the words of steps 1-2 (the ablation of docs/fleet.md)."""
        if not self.fleet_refine:
            return routes
        k = len(depots)
        c = self.fleet_time_cost(self._tables(scenario, depots))
        kicks = scenario.n if self.fleet_kicks is None else self.fleet_kicks
        out = improve_fleet(c, np.arange(k), [np.asarray(r, dtype=np.int64) + k for r in routes],
                            kicks=kicks, seed=self.seed)
        return [r - k for r in out]

    # --- online ---------------------------------------------------------------------------------
    def assign(self, scenario: Scenario, depots: np.ndarray, starts: np.ndarray,
               routes: list[np.ndarray], added: int, active: np.ndarray,
               ready_s: np.ndarray | None = None) -> int:
        """Step 4: the UAV whose plan's expected surprise grows least with the new letter (its predicted
        completion time counted from now: ``ready_s`` first, in flight)."""
        depots, starts, active = check_assign(self.name, depots, starts, routes, active)
        ready = np.zeros(len(depots)) if ready_s is None else np.asarray(ready_s, dtype=float)
        obs = self.world.obs_var
        cands = []
        for j in np.flatnonzero(active):
            r = np.asarray(routes[j], dtype=np.int64)
            nodes = np.concatenate([r, [int(added)]])
            mean, cv = self.world.node_tables([scenario.ids[i] for i in nodes], scenario.centres[nodes],
                                              depots[j], mode=self.mode, start_xy=starts[j],
                                              flight_m=flight_table(scenario, depot=depots[j], keep=nodes,
                                                                    start_xy=starts[j]))
            m = len(r)
            seq = np.concatenate([[m + 2], np.arange(1, m + 1), [0]]).astype(np.int64)
            mu, p = word_prediction(mean, cv, seq)
            ups = insertion_surprise(mean, cv, seq, m + 1, obs, ref=(mu, p))
            t = int(np.argmin(ups))
            a, b = seq[t], seq[t + 1]
            m1 = mu[1] - mean[a, b, 1] + mean[a, m + 1, 1] + mean[m + 1, b, 1]
            c1 = p[1, 1] - cv[a, b, 1, 1] + cv[a, m + 1, 1, 1] + cv[m + 1, b, 1, 1]
            r0 = float(ready[j]) / float(self.world.scale[1])       # s -> the tables' scaled time
            cands.append((int(j), float(mu[1]) + r0, float(p[1, 1]), float(m1) + r0, float(c1)))
        pref_var = max(max(c[3] for c in cands) ** 2, 1e-12)
        growth = [surprise_1d(m1, c1 + obs, pref_var) - surprise_1d(m0, c0 + obs, pref_var)
                  for _, m0, c0, m1, c1 in cands]
        return cands[int(np.argmin(growth))][0]

    def plan_fleet(self, scenario: Scenario, depots: np.ndarray) -> list[np.ndarray]:
        return super().plan_fleet(scenario, check_depots(depots))


@planner_factory(kind="learned", needs_model=True,
                 description="fleet AIn: allocation and replanning by expected surprise (docs/fleet.md)")
def factory(bundle: Any, *, seed: int = 0, **options: Any) -> FleetAInPlanner:
    """``make_planner("fleet-ain", bundle)``; options ``kicks`` and ``fleet_refine`` (the fleet
    refinement) and ``ain``'s."""
    return FleetAInPlanner(bundle, seed=seed, **options)
