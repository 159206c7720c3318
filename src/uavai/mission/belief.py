"""What the UAV believes in flight: hidden demand, the world model's Kalman filter, abnormality and
replanning on it, and decisions against a deadline taken on the belief (docs/mission.md).

:class:`InFlight` is handed to :func:`uavai.mission.simulator.simulate_mission` (``inflight=``). The
simulator always uses the truth (users, R_n, tau_n) for what happens; the UAV's *decisions* use:

- **hidden demand** (``hidden_demand=True``): the planner sees only hotspot positions; a hotspot's
  service time and data are the world model's predictions (the letter's learned [R, tau] for a normal
  letter, the channel-model prior for a novel one) until the UAV arrives and sees its users;
- **the believed clock**: the Kalman belief of T_cum (:class:`uavai.learning.filtering.InFlightFilter`)
  at the last hotspot event plus the time flown since; with ``filtering=False`` (open loop) the belief
  is only predicted (eq. 3c), never corrected, so it drifts by the errors of the predicted service times;
- **abnormality**: a hotspot whose observation's surprise exceeds the model's threshold is abnormal;
  the planner then replans the remaining route (``replan="abnormal"``; ``"every"`` replans at every
  hotspot, ``"never"`` not at all) with the hotspots it had dropped for the deadline added back;
- **the deadline** T: a plan (and every replan) is cut to fit T on the belief by the prize-collecting
  budget step (:func:`uavai.routing.prize.step.prize_collect`, prize = the predicted data of a hotspot in
  Mbit); the UAV never leaves for a hotspot it believes it could not reach, serve and return from by
  T, and (hidden demand) never starts a service it believes it could not finish and return by T.

:class:`DeadlineOptimizer` is the prize-collecting optimizer with a deadline as a planner: on the true
problem (full knowledge), or on the world model's expectations re-solved from the believed clock.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from uavai.errors import ParameterError, SolverError
from uavai.learning.filtering import (
    IN_FLIGHT_OBS_NOISE,
    FilterEvent,
    InFlightFilter,
    model_obs_noise,
    model_threshold,
)
from uavai.learning.world_model import WorldModel
from uavai.network.airspace import scenario_airspace
from uavai.network.scenario import Scenario
from uavai.params import TSPWPParams
from uavai.routing import Problem, prize_collect, solve
from uavai.routing.prize.step import prize_rounds

#: Kicks per hotspot of the optimizer's re-solve in flight (:class:`DeadlineOptimizer`).
REPLAN_KICKS = 10
#: The re-solve's prize-search rounds are ``prize_rounds(n) // REPLAN_ROUND_DIVISOR``: a third of ``ils``'s
#: default (its kicks are a third of the default's), and a quarter of that, since the search starts from
#: the rest of the current route (docs/mission.md, "Deadline experiment").
REPLAN_ROUND_DIVISOR = 12


def replan_rounds(n: int) -> int:
    """Prize-search rounds of the in-flight optimizer's re-solve over ``n`` pending hotspots."""
    return prize_rounds(n) // REPLAN_ROUND_DIVISOR


#: When the planner replans on observations.
REPLAN_POLICIES = ("abnormal", "every", "never")


class InFlight:
    """The in-flight belief of one mission (module docstring). Made fresh for every mission."""

    def __init__(self, world: WorldModel, *, threshold: float | None = None, filtering: bool = True,
                 hidden_demand: bool = False, replan: str = "abnormal",
                 obs_noise: float = IN_FLIGHT_OBS_NOISE) -> None:
        if replan not in REPLAN_POLICIES:
            raise ParameterError(f"in-flight replan: expected one of {', '.join(REPLAN_POLICIES)}, "
                                 f"got {replan!r}")
        if not isinstance(world, WorldModel):
            raise ParameterError(f"in-flight belief: expected a world model, got {type(world).__name__}")
        self.world = world
        self.filter = InFlightFilter(world, threshold=threshold, filtering=filtering, obs_noise=obs_noise)
        self.obs_noise = float(obs_noise)
        self.hidden_demand = bool(hidden_demand)
        self.replan_policy = replan if filtering else "never"
        self.scale = np.asarray(world.scale, dtype=float)
        self.mean: dict[str, np.ndarray] = {}        # predicted [R, tau] per hotspot (scaled)
        self.cov: dict[str, np.ndarray] = {}
        self.revealed: set[str] = set()               # hotspots whose users the UAV has seen
        self.event_end_s = 0.0                         # true time of the last event's end
        self.offset_s = 0.0                            # take-off wait (the belief counts from take-off)
        self.deadline_s: float | None = None           # set by the mission
        self.now_s = 0.0                               # the mission's time at the last planner call

    @classmethod
    def from_model(cls, bundle: Any, path: str | None = None, *, filtering: bool = True,
                   hidden_demand: bool = False, replan: str = "abnormal") -> InFlight:
        """The belief with a model file's world model, abnormality threshold and observation noise
        (a model without a threshold: one :class:`~uavai.errors.ModelFileError`)."""
        return cls(bundle.world, threshold=model_threshold(bundle, path), filtering=filtering,
                   hidden_demand=hidden_demand, replan=replan, obs_noise=model_obs_noise(bundle))

    def sharing(self) -> InFlight:
        """The belief of another UAV of the same fleet: its own filter and believed clock (its own
        T_cum), the same predictions and the same revealed hotspots: the fleet knows what every UAV
        observed (docs/fleet.md)."""
        other = InFlight(self.world, threshold=self.filter.threshold, filtering=self.filtering,
                         hidden_demand=self.hidden_demand, replan=self.replan_policy,
                         obs_noise=self.obs_noise)
        other.mean, other.cov, other.revealed = self.mean, self.cov, self.revealed
        other.deadline_s = self.deadline_s
        return other

    def believed_scenario(self, scenario: Scenario) -> Scenario:
        """``scenario`` as the planner may see it: with hidden demand, each hotspot's R_n, tau_n and
        data are the belief's (the prediction until its users are seen); else ``scenario`` itself."""
        if not self.hidden_demand:
            return scenario
        self.know(scenario.ids, scenario.centres)
        seen = scenario.sum_rate_mbps, scenario.service_s, scenario.demand_mbit
        ids = scenario.ids
        rate = np.array([r if h in self.revealed else float(self.mean[h][0] * self.scale[0])
                         for h, r in zip(ids, seen[0], strict=True)], dtype=float)
        serv = np.array([self.service_s(h, x) for h, x in zip(ids, seen[1], strict=True)],
                        dtype=float)
        data = np.array([self.data_mbit(h, x) for h, x in zip(ids, seen[2], strict=True)],
                        dtype=float)
        out = dataclasses.replace(scenario)
        out.__dict__.update(sum_rate_mbps=rate, service_s=serv, demand_mbit=data)   # the cached values
        return out

    @property
    def filtering(self) -> bool:
        return self.filter.filtering

    @property
    def events(self) -> list[FilterEvent]:
        return self.filter.events

    # --- predictions --------------------------------------------------------------------------
    def know(self, ids: tuple[str, ...] | list[str], centres: np.ndarray) -> None:
        """Make the world model's predictions for hotspots (at take-off, or when they appear)."""
        new = [k for k, h in enumerate(ids) if h not in self.mean]
        if not new:
            return
        mean, cov = self.world.letter_predictions([ids[k] for k in new], np.asarray(centres)[new])
        for j, k in enumerate(new):
            self.mean[ids[k]], self.cov[ids[k]] = mean[j], cov[j]

    def predicted_service_s(self, hid: str) -> float:
        return float(self.mean[hid][1] * self.scale[1])

    def predicted_data_mbit(self, hid: str) -> float:
        return float(self.mean[hid][0] * self.scale[0] * self.mean[hid][1] * self.scale[1])

    def service_s(self, hid: str, true_s: float) -> float:
        """What the UAV believes ``hid``'s service takes: the truth unless demand is hidden and unseen."""
        if self.hidden_demand and hid not in self.revealed:
            return self.predicted_service_s(hid)
        return float(true_s)

    def data_mbit(self, hid: str, true_mbit: float) -> float:
        if self.hidden_demand and hid not in self.revealed:
            return self.predicted_data_mbit(hid)
        return float(true_mbit)

    # --- the belief ---------------------------------------------------------------------------
    def clock_s(self, t: float) -> float:
        """The believed time at true time ``t``: the belief at the last event plus the time flown since."""
        return self.offset_s + self.filter.time_s + max(0.0, t - self.event_end_s)

    def budget_left_s(self) -> float | None:
        """Time the UAV believes it has left before the deadline, at the last planner call (None: no
        deadline)."""
        if self.deadline_s is None:
            return None
        return self.deadline_s - self.clock_s(self.now_s)

    def take_off(self, t: float) -> None:
        self.offset_s = t
        self.event_end_s = t

    def observe(self, hid: str, t_arrive: float, flight_s: float, rate_mbps: float,
                service_s: float) -> FilterEvent:
        """The UAV arrived at ``hid`` (after ``flight_s`` of flight) and sees its users: one filter event."""
        self.revealed.add(hid)
        event = self.filter.observe(hid, self.mean[hid], self.cov[hid], flight_s, rate_mbps, service_s)
        self.event_end_s = t_arrive + service_s
        return event

    def skip_service(self, t_arrive: float, rate_mbps: float, service_s: float) -> None:
        """The UAV leaves the hotspot it just observed without serving it."""
        self.filter.unserve(rate_mbps, service_s)
        self.event_end_s = t_arrive

    def wants_replan(self, event: FilterEvent) -> bool:
        return self.replan_policy == "every" or (self.replan_policy == "abnormal" and bool(event.abnormal))

    # --- the deadline -------------------------------------------------------------------------
    def fit_deadline(self, ids: list[str], centres: np.ndarray, true_service_s: np.ndarray,
                     true_data_mbit: np.ndarray, depot: np.ndarray, start: np.ndarray, speed_mps: float,
                     budget_s: float, airspace: Any = None) -> list[str]:
        """The route ``ids`` (open path start -> ids -> depot) cut to fit ``budget_s`` on the belief:
        the prize-collecting budget step with prize = believed data (Mbit), service = believed tau;
        ``airspace``: the no-fly obstacles the flights go around (None: straight lines)."""
        if not ids:
            return []
        if budget_s <= 0:
            return []
        service = np.array([self.service_s(h, s) for h, s in zip(ids, true_service_s, strict=True)])
        data = np.array([self.data_mbit(h, d) for h, d in zip(ids, true_data_mbit, strict=True)])
        problem = Problem(depot, centres, data, service, speed_mps, TSPWPParams(budget_s=float(budget_s)),
                          start=np.asarray(start, dtype=float), airspace=airspace)
        try:
            route = prize_collect(problem, np.arange(len(ids), dtype=np.int64))
        except SolverError:          # not even the way home fits: nothing more to serve
            return []
        return [ids[k] for k in route]


def replan_policy(method: str) -> str:
    """When a method's planner replans in flight (``uavai mission``): the optimizer at every hotspot
    (its re-solve on the belief), the others on abnormal observations (docs/mission.md)."""
    return "every" if method == "optimizer" else "abnormal"


def deadline_problem(scenario: Scenario, data_mbit: np.ndarray, service_s: np.ndarray, budget_s: float | None,
                     start: np.ndarray | None = None, keep: np.ndarray | None = None) -> Problem:
    """The prize-collecting problem of a deadline mission: prize = data (Mbit), service times, budget."""
    keep = np.arange(scenario.n) if keep is None else np.asarray(keep, dtype=np.int64)
    with_budget = budget_s is not None and budget_s > 0
    weights = TSPWPParams(budget_s=float(budget_s)) if with_budget else TSPWPParams()
    return Problem(scenario.depot, scenario.centres[keep], np.asarray(data_mbit, float)[keep],
                   np.asarray(service_s, float)[keep], scenario.uav.speed_mps, weights,
                   start=None if start is None else np.asarray(start, dtype=float),
                   airspace=scenario_airspace(scenario))


class DeadlineOptimizer:
    """The prize-collecting optimizer with a deadline as a planner (``solver``, default ``"default"``).

    With ``inflight=None`` it knows the truth (users, data, service times): the upper bound of the
    deadline experiment. With an :class:`InFlight` it plans on the world model's expectations (hidden
    demand) and, at a replan, re-solves from the believed clock with the budget left (``budget_left``).
    The prize is the data of a hotspot (Mbit), so the budget step keeps the most data per second.
    A re-solve uses ``ils`` with :data:`REPLAN_KICKS` kicks per hotspot (one per hotspot served: the
    default solver's exact DP or 100 kicks per hotspot would cost 0.1-0.2 s each), warm-started from the
    rest of the current route (``ils``'s ``initial``) with :func:`replan_rounds` prize-search rounds.
    """

    name = "optimizer"

    def __init__(self, deadline_s: float | None, *, inflight: InFlight | None = None, solver: str = "default",
                 seed: int = 0) -> None:
        self.deadline_s = deadline_s
        self.inflight = inflight
        self.solver = solver
        self.seed = int(seed)

    def _beliefs(self, scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
        if self.inflight is None:
            return scenario.demand_mbit, scenario.service_s
        self.inflight.know(scenario.ids, scenario.centres)
        data = np.array([self.inflight.data_mbit(h, d) for h, d in zip(scenario.ids, scenario.demand_mbit,
                                                                        strict=True)])
        serv = np.array([self.inflight.service_s(h, s) for h, s in zip(scenario.ids, scenario.service_s,
                                                                        strict=True)])
        return data, serv

    def plan(self, scenario: Scenario) -> np.ndarray:
        data, serv = self._beliefs(scenario)
        problem = deadline_problem(scenario, data, serv, self.deadline_s)
        return solve(problem, self.solver, seed=self.seed).route

    def replan(self, scenario: Scenario, start_xy: np.ndarray, route: np.ndarray,
               added: np.ndarray) -> np.ndarray:
        pending = np.unique(np.concatenate([np.asarray(route, dtype=np.int64).reshape(-1),
                                            np.asarray(added, dtype=np.int64).reshape(-1)]))
        if pending.size == 0:
            return np.zeros(0, dtype=np.int64)
        budget = self.inflight.budget_left_s() if self.inflight is not None else None
        if budget is not None and budget <= 0:
            return np.zeros(0, dtype=np.int64)
        data, serv = self._beliefs(scenario)
        problem = deadline_problem(scenario, data, serv, budget, start=start_xy, keep=pending)
        # warm start: the rest of the current route (in ``pending``'s numbering; a hotspot given twice
        # counts once, where it first comes), the others addable
        rest = list(dict.fromkeys(np.asarray(route, dtype=np.int64).reshape(-1).tolist()))
        initial = np.searchsorted(pending, np.array(rest, dtype=np.int64))
        try:
            sol = solve(problem, "ils", seed=self.seed, kicks=REPLAN_KICKS * len(pending), initial=initial,
                        rounds=replan_rounds(len(pending)))
            return pending[sol.route]
        except SolverError:          # not even the way home fits what the UAV believes is left
            return np.zeros(0, dtype=np.int64)


def data_before_s(result: Any, deadline_s: float) -> float:
    """Data (Mbit) a mission delivered before ``deadline_s``: R_n x the hover time inside [0, T] of each
    service (a service that runs past T counts up to T)."""
    total = 0.0
    for v in result.visits:
        hover = min(v.depart_s, deadline_s) - v.arrive_s
        if hover > 0:
            total += v.sum_rate_mbps * hover
    return total


__all__ = ["REPLAN_KICKS", "REPLAN_POLICIES", "REPLAN_ROUND_DIVISOR", "DeadlineOptimizer", "InFlight",
           "data_before_s", "deadline_problem", "replan_policy", "replan_rounds"]
