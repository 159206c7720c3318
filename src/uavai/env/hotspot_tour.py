"""Gymnasium environments of a mission: ``uavai/HotspotTour-v0`` and ``uavai/DynamicMission-v0``.

The mission is :class:`uavai.mission.stepper.SteppedMission`, i.e. the mission simulator's own code
(flight at speed v, hover for tau_n = demand / R_n of eq. 1, the scenario's events) with the agent in
the planner's place: every step the agent chooses the next hotspot (docs/environment.md).

- Observation (a Dict, padded to ``max_hotspots`` slots): ``uav`` and ``depot`` (x, y in m),
  ``hotspots`` (slot centres, m), ``active`` and ``served`` (0/1 per slot), ``sum_rate_mbps`` (R_n of
  eq. 1 for the hotspot's users now) and ``service_s`` (tau_n, the hover time it would take),
  ``elapsed_s`` (mission time). Slots 0..N-1 are the scenario's hotspots in order; a hotspot that
  appears takes the next free slot (or its old one when it appears again).
- Action: a slot (``Discrete(max_hotspots)``). Valid: an active hotspot not served (``info
  ["action_mask"]``, equal to ``active & ~served``). The UAV flies there, serves it and the step ends at
  the next decision; when nothing is pending it flies back to the depot and the episode terminates.
- Invalid action (a padded, inactive or served slot, or any other value): a no-op: nothing moves, no
  time passes, reward ``-invalid_penalty_s``, ``info["invalid_action"]`` is True.
- Reward: minus the mission time the step took (s; the first valid step also pays a wait on the
  ground before the first decision), so the return of an episode without invalid actions is minus
  the completion time; ``info`` has the sum-rate collected and the distance flown.
- Truncation after ``max_steps`` steps (default 4 x ``max_hotspots``), e.g. a policy stuck on invalid
  actions.
"""

from __future__ import annotations

import math
import os
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from uavai.errors import ParameterError, ScenarioError
from uavai.mission.simulator import MissionResult
from uavai.mission.stepper import SteppedMission
from uavai.network.airspace import leg_lengths_m, scenario_airspace
from uavai.network.events import APPEAR, DISAPPEAR, USERS, EventSchedule, generate_events_for
from uavai.network.scenario import MapSpec, Scenario, random_scenario
from uavai.params import ScenarioParams, check_int, check_range

#: Bound of every coordinate in the observation (m); a scenario beyond it is refused at reset.
COORD_LIMIT = 1e9
#: Bound of sum-rates (Mbit/s), hover times and the elapsed time (s) in the observation.
VALUE_LIMIT = 1e30
#: Default reward of an invalid action, s (our choice: the time to fly 1 km at 10 m/s; docs/model.md).
INVALID_PENALTY_S = 100.0

#: Hotspots of a drawn scenario when ``n_hotspots`` is not given (at most ``max_hotspots``).
DEFAULT_HOTSPOTS = 20

_OPTIONS = ("scenario", "events", "start_xy", "pending")


def _box(shape: tuple[int, ...], lo: float, hi: float) -> spaces.Box:
    return spaces.Box(np.float32(lo), np.float32(hi), shape=shape, dtype=np.float32)


class HotspotTourEnv(gym.Env):
    """Static mission: every hotspot of the scenario is active from take-off; no events.

    ``scenario``: a :class:`~uavai.network.scenario.Scenario` or a scenario file flown every episode;
    without one each reset draws ``n_hotspots`` (default 20, at most ``max_hotspots``) hotspots of
    the test map with new users from the reset's random generator
    (:func:`~uavai.network.scenario.random_scenario`, ``scenario_params``).
    ``reset(options={"scenario": ...})`` flies another scenario (object or file) for that episode.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}
    dynamic = False

    def __init__(self, scenario: Scenario | str | os.PathLike | None = None, *,
                 n_hotspots: int | None = None, max_hotspots: int = 100,
                 invalid_penalty_s: float = INVALID_PENALTY_S, max_steps: int | None = None,
                 scenario_params: ScenarioParams | None = None, normalize: bool = False) -> None:
        own = type(self).__name__
        self.n_hotspots, self.max_hotspots, self.invalid_penalty_s = check_episode_sizes(
            own, n_hotspots, max_hotspots, invalid_penalty_s)
        self.max_steps = (4 * self.max_hotspots if max_steps is None
                          else check_int(f"{own}: max_steps", max_steps, 1))
        if not isinstance(normalize, bool | np.bool_):
            raise ParameterError(f"{own}: normalize: expected True or False, got {normalize!r}")
        self.normalize = bool(normalize)
        self.scenario_params = check_scenario_params(own, scenario_params)
        self._fixed = None if scenario is None else self._load(scenario, "scenario")
        if n_hotspots is None and self._fixed is None:     # the default size: what max_hotspots holds
            n = self.n_hotspots
            while n > 1 and n + self._drawn_appear(n) > self.max_hotspots:
                n -= 1
            self.n_hotspots = n
        self._check_resettable()
        m = self.max_hotspots
        self.observation_space = spaces.Dict({
            "uav": _box((2,), -COORD_LIMIT, COORD_LIMIT),
            "depot": _box((2,), -COORD_LIMIT, COORD_LIMIT),
            "hotspots": _box((m, 2), -COORD_LIMIT, COORD_LIMIT),
            "active": spaces.MultiBinary(m),
            "served": spaces.MultiBinary(m),
            "sum_rate_mbps": _box((m,), 0.0, VALUE_LIMIT),
            "service_s": _box((m,), 0.0, VALUE_LIMIT),
            "elapsed_s": _box((1,), 0.0, VALUE_LIMIT),
        } | ({                                             # per slot, relative to the UAV (scaled units)
            "offset": _box((m, 2), -2 * COORD_LIMIT, 2 * COORD_LIMIT),
            "distance": _box((m,), 0.0, 3 * COORD_LIMIT),
            "to_depot": _box((m,), 0.0, 3 * COORD_LIMIT),
        } if self.normalize else {}))
        self.action_space = spaces.Discrete(m)
        self._mission: SteppedMission | None = None
        self._length_unit = self._time_unit = 1.0        # normalize: the area's side (m), T_ref (s)
        self._space = None          # normalize on a map with no-fly obstacles: their airspace (flights)

    def _check_resettable(self) -> None:
        """Refuse at construction an environment whose reset without options would fail: a drawn
        scenario larger than its map, or episodes that need more slots than ``max_hotspots`` (N plus
        the hotspots that appear: a fixed scenario's own events, or ``round(appear_frac N)`` drawn
        with a drawn scenario; a fixed scenario without events may be given its events at reset)."""
        own = type(self).__name__
        if self._fixed is None:
            n = self.n_hotspots
            size = MapSpec(kind="test").size_for(n, self.scenario_params)
            if n > size:
                raise ParameterError(f"{own}: n_hotspots {n}: the test map has {size} hotspots")
            given = None
        else:
            n = self._fixed[0].n
            given = self._fixed[1] if self.dynamic else None
        if self._fixed is not None:
            appear = 0 if given is None else len({e.hotspot for e in given if e.kind == APPEAR}
                                                 - set(self._fixed[0].ids))
        else:
            appear = self._drawn_appear(n)
        if n + appear > self.max_hotspots:
            raise ParameterError(f"{own}: episodes of {n} hotspots" + (f" and {appear} that appear"
                                 if appear else "") + f" need {n + appear} slots, more than max_hotspots "
                                 f"= {self.max_hotspots}; raise max_hotspots")

    def _drawn_appear(self, n: int) -> int:
        """Hotspots that appear in an episode of ``n`` hotspots whose events are drawn (none here)."""
        return 0

    # --- episodes ------------------------------------------------------------------------------
    def _load(self, source: Any, what: str) -> tuple[Scenario, EventSchedule | None]:
        """(scenario, the file's schedule or None) of a Scenario or a scenario file path."""
        return load_source(type(self).__name__, source, what)

    def _draw(self) -> tuple[Scenario, int]:
        seed = int(self.np_random.integers(2**62))
        return random_scenario(self.n_hotspots, seed, params=self.scenario_params), seed

    def _schedule(self, scenario: Scenario, given: EventSchedule | None, seed: int | None) -> EventSchedule:
        """The events of an episode: none for the static tour."""
        return EventSchedule()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode (options: ``scenario``, ``events``; ``start_xy``, ``pending`` to start
        mid-mission, as :class:`~uavai.env.policy.PolicyPlanner` does)."""
        super().reset(seed=seed)
        own = type(self).__name__
        options = dict(options or {})
        unknown = [k for k in options if k not in _OPTIONS]
        if unknown:
            raise ParameterError(f"{own}.reset: unknown option {unknown[0]!r}; expected some of "
                                 f"{', '.join(_OPTIONS)}")
        given: EventSchedule | None = None
        draw_seed: int | None = None
        if options.get("scenario") is not None:
            scenario, given = self._load(options["scenario"], "options['scenario']")
        elif self._fixed is not None:
            scenario, given = self._fixed
        else:
            scenario, draw_seed = self._draw()
        if options.get("events") is not None:
            given = events_option(own, options["events"], scenario.ids, self.dynamic,
                                  "uavai/DynamicMission-v0")
        schedule = self._schedule(scenario, given, draw_seed)
        try:
            schedule.check(scenario.ids, scenario)     # appearing hotspots inside the area, as a mission
        except ScenarioError as exc:
            raise ScenarioError(f"{own}.reset: events: {exc}") from None
        pending = options.get("pending")
        start_xy = options.get("start_xy")
        if pending is not None:
            idx = np.asarray(pending).reshape(-1)
            bad = idx.size and (not np.issubdtype(idx.dtype, np.integer) or idx.min() < 0
                                or idx.max() >= scenario.n or len(np.unique(idx)) != idx.size)
            if bad:
                raise ParameterError(f"{own}.reset: options['pending']: expected distinct hotspot "
                                     f"indices in 0..{scenario.n - 1}")
            pending = [scenario.ids[i] for i in idx.tolist()]
        if start_xy is not None:
            try:
                start_xy = np.asarray(start_xy, dtype=float).reshape(-1)
            except (TypeError, ValueError):
                start_xy = np.full(1, np.nan)          # not numbers: refused below
            if start_xy.shape != (2,) or not np.all(np.abs(start_xy) <= COORD_LIMIT):
                raise ParameterError(f"{own}.reset: options['start_xy']: expected two finite coordinates "
                                     f"within +-{COORD_LIMIT:g} m")
        self._start(scenario, schedule, start_xy, pending)
        if self.normalize:
            self._space = scenario_airspace(scenario)
            self._length_unit = float(max(scenario.params.width_m, scenario.params.height_m))
            self._time_unit = reference_tour_s(scenario, start_xy, pending)
        return self._obs(), self._info(False)

    def _start(self, scenario: Scenario, schedule: EventSchedule, start_xy: np.ndarray | None,
               pending: list[str] | None) -> None:
        own = type(self).__name__
        fresh = {e.hotspot for e in schedule if e.kind == APPEAR} - set(scenario.ids)
        slots = scenario.n + len(fresh)
        if slots > self.max_hotspots:
            raise ParameterError(f"{own}: the episode has {scenario.n} hotspots"
                                 + (f" and {len(fresh)} that appear" if fresh else "")
                                 + f", more than max_hotspots = {self.max_hotspots}")
        points = [scenario.centres, scenario.depot[None, :]]
        points += [e.centre[None, :] for e in schedule if e.kind == APPEAR]
        if any(np.any(np.abs(p) > COORD_LIMIT) for p in points):
            raise ParameterError(f"{own}: coordinates beyond +-{COORD_LIMIT:g} m")
        m = self.max_hotspots
        self._hot = np.zeros((m, 2), dtype=np.float32)
        self._active = np.zeros(m, dtype=np.int8)
        self._served = np.zeros(m, dtype=np.int8)
        self._rate = np.zeros(m, dtype=np.float32)
        self._service = np.zeros(m, dtype=np.float32)
        n = scenario.n
        self._hot[:n] = scenario.centres
        self._active[:n] = 1
        self._set_values(slice(0, n), scenario.sum_rate_mbps, scenario.service_s)
        self._ids = list(scenario.ids)
        self._slot = {h: i for i, h in enumerate(self._ids)}
        self._depot = scenario.depot.astype(np.float32)
        self._to_depot_m = np.zeros(0)      # normalize on a zone map: the flights home of slots 0..k-1
        self._home_of = np.zeros((0, 2))    # ... and the slot centres they were computed for
        self._steps = 0
        self._n_log = self._n_served = self._n_legs = self._n_rates = 0
        self._distance = self._sum_rate = 0.0
        self._t_charged = 0.0                        # mission time already paid in rewards
        self._mission = SteppedMission(scenario, schedule, start_xy=start_xy, pending=pending,
                                       method=type(self).__name__)
        if pending is not None:
            done = np.ones(n, dtype=bool)
            done[[self._slot[h] for h in pending]] = False
            self._served[:n][done] = 1
        self._sync()

    def _set_values(self, where: Any, rate: Any, service: Any) -> None:
        rate, service = np.asarray(rate, dtype=float), np.asarray(service, dtype=float)
        if not (np.all(np.isfinite(rate)) and np.all(np.isfinite(service))
                and np.all(rate <= VALUE_LIMIT) and np.all(service <= VALUE_LIMIT)):
            raise ParameterError(f"{type(self).__name__}: a sum-rate or service time beyond {VALUE_LIMIT:g}")
        self._rate[where] = rate
        self._service[where] = service

    def _sync(self) -> None:
        """Bring the observation arrays up to the mission: services done, then events, in order."""
        m = self._mission
        served = m.served
        for h in served[self._n_served:]:
            self._served[self._slot[h]] = 1
        self._n_served = len(served)
        log = m.log
        for e in log[self._n_log:]:
            kind = e.kind
            if kind == APPEAR:
                h = e.hotspot
                slot = self._slot.get(h)
                if slot is None:
                    slot = self._slot[h] = len(self._ids)
                    self._ids.append(h)
                k = m.known[h]
                self._hot[slot] = k.centre
                if not m.done:
                    self._active[slot], self._served[slot] = 1, 0
                self._set_values(slot, k.rate, k.service)
            elif kind == DISAPPEAR:
                self._active[self._slot[e.hotspot]] = 0
            elif kind == USERS:
                k = m.known[e.hotspot]
                self._set_values(self._slot[e.hotspot], k.rate, k.service)
        self._n_log = len(log)
        legs, rates = m.legs, m.rates
        if len(legs) > self._n_legs:
            self._distance += math.fsum(legs[self._n_legs:])
            self._n_legs = len(legs)
        if len(rates) > self._n_rates:
            self._sum_rate += math.fsum(rates[self._n_rates:])
            self._n_rates = len(rates)

    # --- steps ---------------------------------------------------------------------------------
    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        m = self._mission
        if m is None or m.done or self._steps >= self.max_steps:
            raise gym.error.ResetNeeded("the episode is over: call reset()")
        self._steps += 1
        if isinstance(action, int | np.integer):
            a = int(action)
        else:                                        # e.g. a one-element array; anything else is invalid
            arr = np.asarray(action)
            a = int(arr.item()) if arr.size == 1 and np.issubdtype(arr.dtype, np.integer) else -1
        if 0 <= a < len(self._ids) and self._active[a] and not self._served[a]:
            m.choose(self._ids[a])
            m.run()
            self._sync()
            reward = self._t_charged - m.t        # a wait on the ground before the first decision too
            self._t_charged = m.t
            invalid = False
        else:
            reward = -self.invalid_penalty_s
            invalid = True
        reward /= self._time_unit
        terminated = bool(m.done)
        truncated = not terminated and self._steps >= self.max_steps
        return self._obs(), float(reward), terminated, truncated, self._info(invalid)

    def _obs(self) -> dict[str, np.ndarray]:
        m = self._mission
        if self.normalize:
            length, time_ = self._length_unit, self._time_unit
            uav = (m.pos / length).astype(np.float32)
            hot = self._hot / np.float32(length)
            used = len(self._ids)                    # slots a hotspot ever took; the rest stay 0
            offset = np.zeros_like(hot)
            offset[:used] = hot[:used] - uav
            distance = np.zeros(len(hot), dtype=np.float32)
            to_depot = np.zeros(len(hot), dtype=np.float32)
            if self._space is None:                  # the open field: straight lines
                distance[:used] = np.hypot(offset[:used, 0], offset[:used, 1])
                to_depot[:used] = np.hypot(*(self._hot[:used] - self._depot).T) / np.float32(length)
            else:                                    # the flights around the no-fly obstacles
                here = np.broadcast_to(np.asarray(m.pos, dtype=float), (used, 2))
                centres = self._hot[:used].astype(float)
                distance[:used] = leg_lengths_m(self._space, here, centres) / length
                # a slot's flight home, computed again only where the slot's centre is new
                have = np.full((used, 2), np.nan)
                have[:len(self._home_of)] = self._home_of[:used]
                home = np.zeros(used)
                home[:len(self._to_depot_m)] = self._to_depot_m[:used]
                new = np.flatnonzero(np.any(have != centres, axis=1))
                if len(new):
                    depot = np.broadcast_to(self._depot.astype(float), (len(new), 2))
                    home[new] = leg_lengths_m(self._space, centres[new], depot)
                self._home_of, self._to_depot_m = centres, home
                to_depot[:used] = home / length
            return {
                "uav": uav,
                "depot": self._depot / np.float32(length),
                "hotspots": hot,
                "active": self._active.copy(),
                "served": self._served.copy(),
                "sum_rate_mbps": self._rate / np.float32(max(float(self._rate.max()), 1e-30)),
                "service_s": self._service / np.float32(time_),
                "elapsed_s": np.array([m.t / time_], dtype=np.float32),
                "offset": offset,
                "distance": distance,
                "to_depot": to_depot,
            }
        return {
            "uav": m.pos.astype(np.float32),
            "depot": self._depot.copy(),
            "hotspots": self._hot.copy(),
            "active": self._active.copy(),
            "served": self._served.copy(),
            "sum_rate_mbps": self._rate.copy(),
            "service_s": self._service.copy(),
            "elapsed_s": np.array([m.t], dtype=np.float32),
        }

    def _info(self, invalid: bool) -> dict[str, Any]:
        mask = self._active & (1 - self._served)
        return {"action_mask": mask, "sum_rate_mbps": self._sum_rate, "distance_m": self._distance,
                "elapsed_s": float(self._mission.t), "served": self._n_served, "invalid_action": invalid}

    def action_masks(self) -> np.ndarray:
        """The valid actions now, as booleans (the ``action_masks`` method of sb3-contrib's
        MaskablePPO; the same as ``info["action_mask"]``). Before the first reset: the slots a reset
        without options starts with (0..N-1; sb3-contrib asks a fresh vector environment)."""
        if self._mission is None:
            n = self._fixed[0].n if self._fixed is not None else self.n_hotspots
            mask = np.zeros(self.max_hotspots, dtype=bool)
            mask[:n] = True
            return mask
        return (self._active & (1 - self._served)).astype(bool)

    # --- after an episode ----------------------------------------------------------------------
    @property
    def mission(self) -> SteppedMission | None:
        """The mission of the current episode."""
        return self._mission

    def result(self) -> MissionResult:
        """The finished episode as a :class:`~uavai.mission.simulator.MissionResult` (as ``uavai
        mission --json`` reports one)."""
        if self._mission is None:
            raise gym.error.ResetNeeded("no episode yet: call reset()")
        return self._mission.result()


def reference_tour_s(scenario: Scenario, start_xy: Any = None, pending: list[str] | None = None) -> float:
    """T_ref of ``normalize=True``: the completion time (s) of the nearest-neighbour tour from the
    start (the depot, or ``start_xy``) over the episode's hotspots (``pending`` ids, else all) and back
    to the depot: flight at the UAV's speed plus every hover time. A cheap, policy-free unit in which
    a return of -1 is nearest neighbour's and the optimizer's is above it. On a map with no-fly
    obstacles the tour's legs are the flights around them (docs/airspace.md)."""
    idx = (np.arange(scenario.n) if pending is None
           else np.array([scenario.ids.index(h) for h in pending], dtype=np.int64))
    here = scenario.depot.astype(float) if start_xy is None else np.asarray(start_xy, dtype=float)
    left = scenario.centres[idx].astype(float)
    space = scenario_airspace(scenario)
    if space is not None:                # nearest neighbour on the table of flights
        pts = np.vstack([here[None, :], scenario.depot[None, :].astype(float), left])
        table = space.flights(pts).matrix
        todo, at, flight = list(range(2, len(pts))), 0, 0.0
        while todo:
            j = min(todo, key=lambda k: table[at, k])
            flight += float(table[at, j])
            at = j
            todo.remove(j)
        flight += float(table[at, 1])
        total = flight / float(scenario.uav.speed_mps) + float(np.sum(scenario.service_s[idx]))
        return total if total > 0 else 1.0
    flight = 0.0
    while len(left):
        d = np.hypot(*(left - here).T)
        j = int(np.argmin(d))
        flight += float(d[j])
        here = left[j]
        left = np.delete(left, j, axis=0)
    flight += float(np.hypot(*(scenario.depot - here)))
    total = flight / float(scenario.uav.speed_mps) + float(np.sum(scenario.service_s[idx]))
    return total if total > 0 else 1.0


def load_source(own: str, source: Any, what: str, *,
                events: bool = True) -> tuple[Scenario, EventSchedule | None]:
    """(scenario, the file's event schedule or None) of a Scenario or a scenario file path; ``events``
    False ignores a file's events. ``own`` names the environment in the error line."""
    if isinstance(source, Scenario):
        return source, None
    if isinstance(source, str | os.PathLike):
        from uavai.network.scenario_io import load_scenario_document

        scenario, doc = load_scenario_document(source)
        listed = doc.get("events")
        return scenario, (EventSchedule.from_list(listed, scenario.ids, where=f"{source}: events")
                          if listed and events else None)
    raise ParameterError(f"{own}: {what}: expected a Scenario or a scenario file path, "
                         f"got {type(source).__name__}")


def events_option(own: str, events: Any, ids: Any, dynamic: bool, dynamic_env: str) -> EventSchedule:
    """The schedule of ``reset(options={"events": ...})`` (an EventSchedule or its list form); a static
    environment (``dynamic`` False) refuses it, naming ``dynamic_env``."""
    if not dynamic:
        raise ParameterError(f"{own}.reset: options['events']: the static tour has no events; "
                             f"use {dynamic_env}")
    return events if isinstance(events, EventSchedule) else EventSchedule.from_list(
        events, ids, where="options['events']")


def check_scenario_params(own: str, value: Any) -> ScenarioParams:
    """``scenario_params`` of an environment: None (the defaults) or a ScenarioParams."""
    if value is None:
        return ScenarioParams()
    if not isinstance(value, ScenarioParams):
        raise ParameterError(f"{own}: scenario_params: expected a uavai.params.ScenarioParams (e.g. "
                             f"ScenarioParams(users_mean=10.0)), got {type(value).__name__}")
    return value


def check_episode_sizes(own: str, n_hotspots: int | None, max_hotspots: int,
                        invalid_penalty_s: float) -> tuple[int, int, float]:
    """(n_hotspots, max_hotspots, invalid_penalty_s) of an environment, checked; ``n_hotspots`` None is
    the default size (at most ``max_hotspots``)."""
    max_n = check_int(f"{own}: max_hotspots", max_hotspots, 1, numpy=True)
    n = (min(DEFAULT_HOTSPOTS, max_n) if n_hotspots is None
         else check_int(f"{own}: n_hotspots", n_hotspots, 1, numpy=True))
    if n > max_n:
        raise ParameterError(f"{own}: n_hotspots {n_hotspots} exceeds max_hotspots {max_hotspots}")
    check_range(own, "invalid_penalty_s", invalid_penalty_s, 0.0, VALUE_LIMIT)
    return n, max_n, float(invalid_penalty_s)


def check_event_fractions(own: str, appear_frac: float, disappear_frac: float, users_frac: float) -> None:
    """The event fractions of a dynamic environment: each in [0, 1], disappear + users-change <= 1."""
    for name, value in (("appear_frac", appear_frac), ("disappear_frac", disappear_frac),
                        ("users_frac", users_frac)):
        check_range(own, name, value, 0.0, 1.0)
    if disappear_frac + users_frac > 1.0:
        raise ParameterError(f"{own}: disappear_frac + users_frac must be <= 1")


class DynamicMissionEnv(HotspotTourEnv):
    """Dynamic mission: hotspots appear, disappear and change users during the flight (the scenario's
    ``events`` schedule: a scenario file's ``events``, ``options["events"]``, or, when there are none,
    a schedule drawn per reset as ``uavai scenario --appear --disappear --users-change`` does, with
    ``round(frac x N)`` events of each kind, :func:`~uavai.network.events.generate_events_for`)."""

    dynamic = True

    def __init__(self, scenario: Scenario | str | os.PathLike | None = None, *, appear_frac: float = 0.1,
                 disappear_frac: float = 0.1, users_frac: float = 0.05, **kwargs: Any) -> None:
        check_event_fractions(type(self).__name__, appear_frac, disappear_frac, users_frac)
        self.appear_frac, self.disappear_frac, self.users_frac = appear_frac, disappear_frac, users_frac
        super().__init__(scenario, **kwargs)

    def _drawn_appear(self, n: int) -> int:
        return round(self.appear_frac * n)

    def _schedule(self, scenario: Scenario, given: EventSchedule | None, seed: int | None) -> EventSchedule:
        if given is not None:
            return given
        if seed is None:
            seed = int(self.np_random.integers(2**62))
        n = scenario.n
        disappear = min(round(self.disappear_frac * n), n)
        users = min(round(self.users_frac * n), n - disappear)
        return generate_events_for(scenario, seed, n_appear=round(self.appear_frac * n),
                                   n_disappear=disappear, n_users=users)


__all__ = ["COORD_LIMIT", "INVALID_PENALTY_S", "VALUE_LIMIT", "DynamicMissionEnv", "HotspotTourEnv",
           "reference_tour_s"]
