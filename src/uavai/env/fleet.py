"""A PettingZoo parallel environment for K UAVs: ``FleetTourParallelEnv`` (docs/fleet.md).

K UAVs (agents ``uav_0`` .. ``uav_{K-1}``) serve the hotspots of one scenario together, all from the
depot, with the flight and hover model of the mission simulator (speed v, hover tau_n = demand / R_n of
eq. 1); on a map with no-fly zones (or buildings above the flight altitude) every leg is the shortest
flight around them, as the simulator flies it (docs/airspace.md), and the positions observed lie on
it. Time is continuous: a step ends at the next *decision*, when some UAV has finished a service (or
at the start) and hotspots are still unclaimed.

- Observation of each agent (a Dict, padded to ``max_hotspots`` slots): ``uav`` (its own position),
  ``others`` (the other UAVs' positions, in agent order), ``depot``, ``hotspots`` (slot centres),
  ``open`` (0/1: active and neither served nor claimed by a UAV), ``sum_rate_mbps``, ``service_s``,
  ``elapsed_s``.
- Action of each agent: ``Discrete(max_hotspots + 1)``: a slot to fly to and serve, or the last
  action, *wait* (no-op). Only an agent at a decision acts (``infos[agent]["action_mask"]``; a busy
  agent's mask has only *wait*, and whatever it sends is ignored). An agent that chooses a slot that is
  not open, or one that another agent with a lower index chose in the same step, is refused: it stays
  where it is, its reward gets ``-invalid_penalty_s``. An agent at a decision that waits while hotspots
  are open does nothing until the next decision.
- When no hotspot is open, every idle UAV flies back to the depot and is terminated when it lands.
- Reward (the same for every agent, a cooperative game): minus the time the step took (s) and minus
  the penalties, so that the episode's return is minus the makespan (the last UAV's return) when no
  action is refused. ``infos`` carry each agent's distance flown and the fleet's sum-rate.
- Truncation of every agent after ``max_steps`` steps.

``DynamicFleetParallelEnv`` adds the scenario's events, as ``uavai/DynamicMission-v0`` does for one UAV
(docs/mission.md): hotspots appear (the next free slot, or their old one), disappear and change users
while the UAVs fly; a step also ends at an event, and the rules are the mission simulator's:

- an **appearing** hotspot is open; a UAV flying home turns back into a decision where it is (a UAV
  that has landed is done);
- a hotspot that **disappears** closes; the UAV flying to it stops where it is, the UAV hovering over
  it stops the service at once (no rate; the hover so far counts in the time);
- a **users change** gives the hotspot its new R_n and tau_n; a UAV flying to it hovers the new tau_n
  and collects the new R_n, a UAV already hovering keeps the service it began.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from uavai.env.hotspot_tour import (
    COORD_LIMIT,
    INVALID_PENALTY_S,
    VALUE_LIMIT,
    check_episode_sizes,
    check_event_fractions,
    check_scenario_params,
    events_option,
    load_source,
)
from uavai.errors import ParameterError
from uavai.network.airspace import scenario_airspace
from uavai.network.events import APPEAR, DISAPPEAR, USERS, EventSchedule, generate_events_for
from uavai.network.fleet import MAX_UAVS
from uavai.network.scenario import Scenario, random_scenario
from uavai.params import ScenarioParams, check_int


def _box(shape: tuple[int, ...], lo: float, hi: float) -> spaces.Box:
    return spaces.Box(np.float32(lo), np.float32(hi), shape=shape, dtype=np.float32)


class FleetTourParallelEnv(ParallelEnv):
    """K UAVs serving one scenario's hotspots together (module docstring). ``scenario``: flown every
    episode; without one each reset draws ``n_hotspots`` test-map hotspots with new users."""

    metadata = {"name": "uavai_fleet_tour_v0", "render_modes": []}  # noqa: RUF012 - PettingZoo's API
    dynamic = False

    def __init__(self, scenario: Scenario | str | os.PathLike | None = None, *, uavs: int = 2,
                 n_hotspots: int | None = None, max_hotspots: int = 100,
                 invalid_penalty_s: float = INVALID_PENALTY_S, max_steps: int | None = None,
                 scenario_params: ScenarioParams | None = None) -> None:
        own = type(self).__name__
        self.k = check_int(f"{own}: uavs", uavs, 1, numpy=True)
        if self.k > MAX_UAVS:
            raise ParameterError(f"{own}: uavs expected at most {MAX_UAVS}, got {uavs}")
        self.n_hotspots, self.max_hotspots, self.invalid_penalty_s = check_episode_sizes(
            own, n_hotspots, max_hotspots, invalid_penalty_s)
        self.max_steps = (4 * (self.max_hotspots + self.k) if max_steps is None
                          else check_int(f"{own}: max_steps", max_steps, 1))
        self.scenario_params = check_scenario_params(own, scenario_params)
        self._fixed_events: EventSchedule | None = None
        if scenario is not None:
            scenario, self._fixed_events = self._load(scenario, "scenario")
        self._fixed = scenario
        if scenario is not None and scenario.n > self.max_hotspots:
            raise ParameterError(f"{own}: the scenario has {scenario.n} hotspots, more than max_hotspots "
                                 f"= {self.max_hotspots}")
        self.possible_agents = [f"uav_{j}" for j in range(self.k)]
        self.agents: list[str] = []
        self._rng = np.random.default_rng()
        self._scenario: Scenario | None = None

    def _load(self, source: Any, what: str) -> tuple[Scenario, EventSchedule | None]:
        """(scenario, the file's events or None) of a Scenario or a scenario file path."""
        return load_source(type(self).__name__, source, what, events=self.dynamic)

    def _schedule(self, scenario: Scenario, given: EventSchedule | None) -> EventSchedule:
        """The events of an episode: none for the static tour."""
        return EventSchedule()

    # --- spaces -----------------------------------------------------------------------------------
    @functools.cache  # noqa: B019 - one space per agent, as PettingZoo recommends
    def observation_space(self, agent: str) -> spaces.Dict:
        m = self.max_hotspots
        return spaces.Dict({
            "uav": _box((2,), -COORD_LIMIT, COORD_LIMIT),
            "others": _box((max(self.k - 1, 0), 2), -COORD_LIMIT, COORD_LIMIT),
            "depot": _box((2,), -COORD_LIMIT, COORD_LIMIT),
            "hotspots": _box((m, 2), -COORD_LIMIT, COORD_LIMIT),
            "open": spaces.MultiBinary(m),
            "sum_rate_mbps": _box((m,), 0.0, VALUE_LIMIT),
            "service_s": _box((m,), 0.0, VALUE_LIMIT),
            "elapsed_s": _box((1,), 0.0, VALUE_LIMIT),
        })

    @functools.cache  # noqa: B019
    def action_space(self, agent: str) -> spaces.Discrete:
        return spaces.Discrete(self.max_hotspots + 1)

    @property
    def wait(self) -> int:
        """The *wait* action (no-op)."""
        return self.max_hotspots

    # --- episodes ---------------------------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, dict], dict[str, dict]]:
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        options = dict(options or {})     # "scenario" and "events" are read (PettingZoo's test passes others)
        own = type(self).__name__
        given = self._fixed_events
        s = self._fixed
        if options.get("scenario") is not None:
            s, given = self._load(options["scenario"], "options['scenario']")
        if s is None:
            s = random_scenario(self.n_hotspots, int(self._rng.integers(2**62)), params=self.scenario_params)
        if s.n > self.max_hotspots:
            raise ParameterError(f"{own}.reset: options['scenario']: expected a Scenario "
                                 f"of at most {self.max_hotspots} hotspots")
        if options.get("events") is not None:
            given = events_option(own, options["events"], s.ids, self.dynamic, "DynamicFleetParallelEnv")
        schedule = self._schedule(s, given)
        schedule.check(s.ids, s)
        self._scenario = s
        n, k = s.n, self.k
        fresh = list(dict.fromkeys(e.hotspot for e in schedule
                                   if e.kind == APPEAR and e.hotspot not in s.ids))
        if n + len(fresh) > self.max_hotspots:
            raise ParameterError(f"{own}: the episode has {n} hotspots and {len(fresh)} that appear, "
                                 f"more than max_hotspots = {self.max_hotspots}")
        m = self.max_hotspots
        self._slot = {h: i for i, h in enumerate([*s.ids, *fresh])}
        self._hot = np.zeros((m, 2))                 # centres, R_n, tau_n in float64 (the dynamics');
        self._hot[:n] = s.centres                    # the observations are their float32 copies
        self._rate = np.zeros(m)
        self._rate[:n] = s.sum_rate_mbps
        self._service = np.zeros(m)
        self._service[:n] = s.service_s
        self._open = np.zeros(m, dtype=np.int8)
        self._open[:n] = 1
        self._events = [(e, *v) for e, v in zip(schedule, self._event_values(s, schedule), strict=True)]
        self._next_event = 0
        self._v = float(s.uav.speed_mps)
        self._t = 0.0
        self._from = np.tile(s.depot, (k, 1)).astype(float)      # where each UAV's current leg began
        self._to = self._from.copy()                                # where it ends
        self._space = scenario_airspace(s)                          # no-fly obstacles: legs fly around them
        self._path: list[np.ndarray | None] = [None] * k            # a leg's polyline around them, or None
        self._cum: list[np.ndarray | None] = [None] * k             # its cumulative lengths (m)
        self._leg_start = np.zeros(k)                               # when the leg began
        self._arrive = np.zeros(k)                                  # when the UAV gets there
        self._free = np.zeros(k)                                    # when its task ends (arrive + hover)
        self._task = np.full(k, -1)                                 # slot it serves, -1 none
        self._task_rate = np.zeros(k)                               # R_n it collects when the task ends
        self._home = np.zeros(k, dtype=bool)                        # flying home
        self._done = np.zeros(k, dtype=bool)
        self._waiting = np.zeros(k, dtype=bool)
        self._distance = np.zeros(k)
        self._sum_rate = 0.0
        self._served = 0
        self._vanished = 0
        self._steps = 0
        self.agents = list(self.possible_agents)
        self._settle()
        return {a: self._obs(j) for j, a in enumerate(self.possible_agents)}, self._infos(set())

    # --- dynamics ---------------------------------------------------------------------------------
    def _busy(self) -> np.ndarray:
        return (self._task >= 0) | self._home

    def _idle(self) -> np.ndarray:
        return ~self._busy() & ~self._done

    def _fly(self, j: int, goal: np.ndarray, hover: float) -> None:
        """UAV j flies from where it is to ``goal`` (straight, or around the no-fly obstacles, as the
        mission simulator flies: docs/airspace.md) and hovers ``hover`` s there."""
        pos = self._position(j)
        path = None if self._space is None else self._space.path(pos, goal)
        if path is None or len(path) == 2:
            leg = float(np.hypot(*(goal - pos)))
            self._path[j] = self._cum[j] = None
        else:
            cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
            leg = float(cum[-1])
            self._path[j], self._cum[j] = path, cum
        self._from[j], self._to[j] = pos, goal
        self._leg_start[j], self._arrive[j] = self._t, self._t + leg / self._v
        self._free[j] = self._arrive[j] + hover
        self._distance[j] += leg

    def _position(self, j: int) -> np.ndarray:
        if self._t >= self._arrive[j] or self._arrive[j] <= self._leg_start[j]:
            return self._to[j].copy()
        f = (self._t - self._leg_start[j]) / (self._arrive[j] - self._leg_start[j])
        path, cum = self._path[j], self._cum[j]
        if path is None or cum is None:
            return self._from[j] + f * (self._to[j] - self._from[j])
        s = f * cum[-1]                                   # the arc length flown along the polyline
        i = min(int(np.searchsorted(cum, s, side="right")) - 1, len(cum) - 2)
        part = (s - cum[i]) / (cum[i + 1] - cum[i]) if cum[i + 1] > cum[i] else 0.0
        return path[i] + part * (path[i + 1] - path[i])

    def _event_values(self, s: Scenario, schedule: EventSchedule) -> list[tuple[float, float]]:
        """R_n and tau_n (eq. 1) of each event's hotspot with its new users (appear, users; 0 for a
        removal), computed once at reset as the mission simulator does at the event."""
        from uavai.network.channel import hotspot_sum_rates, service_times_s

        centre = dict(zip(s.ids, s.centres, strict=True))
        out = []
        for e in schedule:
            if e.kind == APPEAR:
                centre[e.hotspot] = e.centre
            if e.kind == DISAPPEAR:
                out.append((0.0, 0.0))
                continue
            rate = hotspot_sum_rates(e.user_xy, np.zeros(len(e.user_xy), dtype=np.int64),
                                     np.asarray(centre[e.hotspot], dtype=float)[None, :], s.uav.altitude_m,
                                     s.channel, s.buildings)
            service = service_times_s(np.array([e.user_demand_mbit.sum()]), rate)
            if not (np.isfinite(rate[0]) and np.isfinite(service[0]) and rate[0] <= VALUE_LIMIT
                    and service[0] <= VALUE_LIMIT and np.all(np.abs(centre[e.hotspot]) <= COORD_LIMIT)):
                raise ParameterError(f"{type(self).__name__}: event of {e.hotspot!r}: a coordinate, sum-rate "
                                     f"or service time beyond the observation's bounds")
            out.append((float(rate[0]), float(service[0])))
        return out

    def _stop(self, j: int) -> None:
        """UAV j stops where it is now (its leg or service cut short): it is idle, at a decision."""
        pos = self._position(j)
        if self._t < self._arrive[j]:                    # flying: the rest of the leg is not flown
            self._distance[j] -= (self._arrive[j] - self._t) * self._v
        self._from[j] = self._to[j] = pos
        self._path[j] = self._cum[j] = None
        self._leg_start[j] = self._arrive[j] = self._free[j] = self._t
        self._task[j] = -1
        self._home[j] = False

    def _apply(self, e: Any, rate: float, service: float) -> None:
        slot = self._slot[e.hotspot]
        if e.kind == APPEAR:
            self._hot[slot] = e.centre
            self._rate[slot], self._service[slot] = rate, service
            self._open[slot] = 1
            for j in np.flatnonzero(self._home & ~self._done):     # on the way home: back to work
                self._stop(int(j))
        elif e.kind == DISAPPEAR:
            self._open[slot] = 0
            for j in np.flatnonzero(self._task == slot):
                self._vanished += 1
                self._stop(int(j))
        elif e.kind == USERS:
            self._rate[slot], self._service[slot] = rate, service
            for j in np.flatnonzero(self._task == slot):
                if self._t < self._arrive[j]:                        # not hovering yet: the new users
                    self._task_rate[j] = rate
                    self._free[j] = self._arrive[j] + service
        self._waiting[:] = False

    def _settle(self) -> None:
        """Advance to the next decision: an idle, not waiting UAV with hotspots open; send idle UAVs
        home when nothing is open; apply the events on the way; stop when every UAV is back or nothing
        can happen."""
        depot = self._scenario.depot.astype(float)
        events = self._events
        while True:
            while self._next_event < len(events) and events[self._next_event][0].time_s <= self._t:
                self._apply(*events[self._next_event])
                self._next_event += 1
            if not self._open.any():
                for j in np.flatnonzero(self._idle()):
                    self._home[j] = True
                    self._fly(int(j), depot, 0.0)
            elif (self._idle() & ~self._waiting).any():
                return
            busy = np.flatnonzero(self._busy())
            t_free = float(self._free[busy].min()) if busy.size else np.inf
            t_event = (float(events[self._next_event][0].time_s)
                       if self._next_event < len(events) and not self._done.all() else np.inf)
            if t_free == np.inf and t_event == np.inf:
                return
            if t_event < t_free:
                self._t = max(self._t, t_event)
                continue
            self._t = max(self._t, t_free)
            for j in busy:
                if self._free[j] <= t_free:
                    if self._home[j]:
                        self._home[j], self._done[j] = False, True
                    else:
                        self._sum_rate += float(self._task_rate[j])
                        self._served += 1
                        self._task[j] = -1
                    self._from[j] = self._to[j]
                    self._path[j] = self._cum[j] = None
            self._waiting[:] = False

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        if not self.agents:
            raise ParameterError(f"{type(self).__name__}.step: the episode is over: call reset()")
        if not isinstance(actions, Mapping):
            raise gym.error.InvalidAction(f"{type(self).__name__}.step: expected a dict of actions by agent "
                                          f"(e.g. {{'uav_0': 3}}), got {type(actions).__name__}")
        unknown = [a for a in actions if a not in self.possible_agents]
        if unknown:
            raise gym.error.InvalidAction(f"{type(self).__name__}.step: unknown agent {unknown[0]!r}; the "
                                          f"agents are {', '.join(self.possible_agents)}")
        live = list(self.agents)
        self._steps += 1
        t0 = self._t
        penalty = dict.fromkeys(live, 0.0)
        refused: set[str] = set()
        idle = self._idle()
        for j, a in enumerate(self.possible_agents):
            if a not in live or not idle[j]:
                continue
            act = actions.get(a, self.wait)
            arr = np.asarray(act)
            slot = int(arr.item()) if arr.size == 1 and np.issubdtype(arr.dtype, np.integer) else -1
            if slot == self.wait:
                self._waiting[j] = True
            elif 0 <= slot < self.max_hotspots and self._open[slot]:
                self._open[slot] = 0
                self._task[j] = slot
                self._task_rate[j] = float(self._rate[slot])
                self._fly(j, self._hot[slot].copy(), float(self._service[slot]))
            else:
                penalty[a] = self.invalid_penalty_s
                refused.add(a)
                self._waiting[j] = True
        self._settle()
        dt = self._t - t0
        truncated = self._steps >= self.max_steps
        obs = {a: self._obs(self.possible_agents.index(a)) for a in live}
        rewards = {a: float(-dt - penalty[a]) for a in live}
        terms = {a: bool(self._done[self.possible_agents.index(a)]) for a in live}
        truncs = {a: bool(truncated and not terms[a]) for a in live}
        infos = self._infos(refused, live)
        self.agents = [a for a in live if not (terms[a] or truncs[a])]
        return obs, rewards, terms, truncs, infos

    # --- observations -----------------------------------------------------------------------------
    def _obs(self, j: int) -> dict[str, np.ndarray]:
        pos = np.array([self._position(i) for i in range(self.k)], dtype=np.float32)
        return {
            "uav": pos[j],
            "others": np.delete(pos, j, axis=0).reshape(-1, 2),
            "depot": self._scenario.depot.astype(np.float32),
            "hotspots": self._hot.astype(np.float32),
            "open": self._open.copy(),
            "sum_rate_mbps": self._rate.astype(np.float32),
            "service_s": self._service.astype(np.float32),
            "elapsed_s": np.array([self._t], dtype=np.float32),
        }

    def _infos(self, refused: set[str], live: list[str] | None = None) -> dict[str, dict]:
        idle = self._idle()
        out = {}
        for j, a in enumerate(self.possible_agents):
            if live is not None and a not in live:
                continue
            mask = np.zeros(self.max_hotspots + 1, dtype=np.int8)
            mask[self.wait] = 1
            if idle[j]:
                mask[: self.max_hotspots] = self._open
            out[a] = {"action_mask": mask, "distance_m": float(self._distance[j]),
                      "sum_rate_mbps": self._sum_rate, "elapsed_s": self._t, "invalid_action": a in refused,
                      "served": self._served, "vanished_during_task": self._vanished,
                      "events": self._next_event}
        return out

    @property
    def makespan_s(self) -> float:
        """The last UAV's return once every UAV is back (the episode's completion time)."""
        return self._t


def parallel_env(**kwargs: Any) -> FleetTourParallelEnv:
    """PettingZoo's constructor convention: ``uavai.env.fleet.parallel_env(uavs=3)``."""
    return FleetTourParallelEnv(**kwargs)




class DynamicFleetParallelEnv(FleetTourParallelEnv):
    """K UAVs through a dynamic mission (module docstring): the scenario's events (a scenario file's
    ``events``, ``reset(options={"events": ...})``, or, when there are none, a schedule drawn per reset
    as ``uavai scenario --appear --disappear --users-change --uavs K`` does: ``round(frac x N)`` events of
    each kind at times uniform over [0, sum tau_n / K], :func:`~uavai.network.events.generate_events_for`)."""

    metadata = {"name": "uavai_dynamic_fleet_v0", "render_modes": []}  # noqa: RUF012 - PettingZoo's API
    dynamic = True

    def __init__(self, scenario: Scenario | str | os.PathLike | None = None, *, appear_frac: float = 0.1,
                 disappear_frac: float = 0.1, users_frac: float = 0.05, **kwargs: Any) -> None:
        check_event_fractions(type(self).__name__, appear_frac, disappear_frac, users_frac)
        self.appear_frac, self.disappear_frac, self.users_frac = appear_frac, disappear_frac, users_frac
        super().__init__(scenario, **kwargs)

    def _schedule(self, scenario: Scenario, given: EventSchedule | None) -> EventSchedule:
        if given is not None:
            return given
        n = scenario.n
        disappear = min(round(self.disappear_frac * n), n)
        users = min(round(self.users_frac * n), n - disappear)
        return generate_events_for(scenario, int(self._rng.integers(2**62)),
                                   n_appear=round(self.appear_frac * n), n_disappear=disappear,
                                   n_users=users, window_s=(0.0, float(scenario.service_s.sum()) / self.k))


def dynamic_parallel_env(**kwargs: Any) -> DynamicFleetParallelEnv:
    """``uavai.env.fleet.dynamic_parallel_env(uavs=3)``: the fleet environment with events."""
    return DynamicFleetParallelEnv(**kwargs)


__all__ = ["DynamicFleetParallelEnv", "FleetTourParallelEnv", "dynamic_parallel_env", "parallel_env"]
