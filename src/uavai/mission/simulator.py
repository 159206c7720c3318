"""The mission simulator (paper §2): the UAV flies its route, hovers to serve each hotspot, and
replans online when hotspots appear, disappear or change users (§3.2, last paragraph).

Time is continuous: the simulator moves from one instant to the next (take-off, arrivals, ends of
service, scenario events, return) and the UAV moves in straight lines at speed v in between, so the
figures are exact. The time slots of the paper (duration t, q_u(1) = q_u(M),
||q_u(t) - q_u(t-1)|| <= v t) are only a sampling of that path: :meth:`MissionResult.trajectory`.

Rules (docs/mission.md):

- the paper's events e are the UAV's *arrivals* at hotspots; scenario events come from an
  :class:`~uavai.network.events.EventSchedule`;
- at a scenario event that changes what is left to do, the planner replans from where the UAV is:
  mid-flight from its current position (it may turn at once), mid-hover from the hotspot it is
  serving, which it finishes first; the time of :meth:`Planner.replan` is ``replan_ms``;
- a hotspot being served that disappears stops the service at once (nothing collected); a users
  change of a hotspot being served or already served does not alter that service;
- with a deadline T the UAV never leaves for a hotspot it could not reach, serve and return to the
  depot from by T; such hotspots are missed with the reason ``deadline``;
- with a battery (``UAVParams.battery_wh``, docs/energy.md) the same decision in joules: the UAV never
  leaves for a hotspot it could not reach, serve and return to the depot from without crossing the
  reserve (flight P(v) d / v, hover P0 + Pi per second); at an arrival a service the battery cannot
  pay (demand hidden until then) is not started; such hotspots are missed with the reason
  ``battery``. The state of charge therefore never falls below the reserve;
- while its plan is empty at take-off the UAV waits on the ground at the depot, until an event gives
  it something to do (``takeoff_s``; a mission whose hotspots all appear later); once airborne, its
  return to the depot ends the mission and later appearances are missed;
- every hotspot that was ever active ends in ``served`` or in ``missed`` with its reason, once per
  life (a hotspot that disappears and appears again has two).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from uavai.errors import ParameterError, RouteError
from uavai.network.airspace import scenario_airspace
from uavai.network.channel import hotspot_sum_rates, service_times_s
from uavai.network.energy import battery_j, energy_per_metre_j, hover_power_w, usable_j
from uavai.network.events import APPEAR, DISAPPEAR, Event, EventSchedule
from uavai.network.scenario import Scenario, Users
from uavai.params import MAX_TIME_S, check_range
from uavai.planners.base import Planner
from uavai.routing import validate_route

if TYPE_CHECKING:
    from uavai.mission.belief import InFlight

#: Reasons a hotspot was not served.
SKIPPED = "skipped by the planner"
VANISHED = "vanished before service"
VANISHED_DURING = "vanished during service"
TOO_LATE = "appeared after the UAV returned"
DEADLINE = "deadline"
BATTERY = "battery"

ARRIVE, RETURN = "arrive", "return"
#: Mission events of the in-flight belief (docs/mission.md): a replan on an abnormal observation, or on
#: every observation (``replan="every"``).
ABNORMAL, OBSERVED = "abnormal", "observed"
_EPS = 1e-9

#: Most time slots :meth:`MissionResult.trajectory` samples (a slot far too short for the mission is an
#: error, not an out-of-memory traceback).
MAX_SLOTS = 1_000_000


class SlotTooShortError(ParameterError):
    """A trajectory slot that would give more than :data:`MAX_SLOTS` slots over the mission; known only
    once the mission has flown. ``problem`` words it without naming the argument (a command names its
    own option)."""

    def __init__(self, slot_s: float, mission_s: float) -> None:
        self.slot_s, self.mission_s = slot_s, mission_s
        least = mission_s / (MAX_SLOTS - 2)
        self.problem = (f"{slot_s:g} s gives {mission_s / slot_s + 2:.3g} slots over the {mission_s:g} s"
                        f" mission; at most {MAX_SLOTS:,} (use a slot >= {least:.3g} s)")
        super().__init__(f"trajectory: slot_s {self.problem}")

    def __reduce__(self) -> tuple[Any, tuple[float, float]]:     # pickled by a worker process
        return type(self), (self.slot_s, self.mission_s)


@dataclass(frozen=True)
class MissionParams:
    """Slot duration t (s) of the recorded trajectory and the optional deadline T (s)."""

    slot_s: float = 1.0
    deadline_s: float | None = None

    def __post_init__(self) -> None:
        check_range("MissionParams", "slot_s", self.slot_s, 0.0, MAX_TIME_S, lo_open=True)
        if self.deadline_s is not None:
            check_range("MissionParams", "deadline_s", self.deadline_s, 0.0, MAX_TIME_S)


@dataclass(frozen=True)
class MissionEvent:
    """An arrival (the paper's event e), a scenario event, or the return to the depot.

    ``replan_ms`` is the planner's time for a scenario event that made it replan, else ``None``.
    """

    time_s: float
    kind: str
    hotspot: str | None
    replan_ms: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return {"time_s": self.time_s, "kind": self.kind, "hotspot": self.hotspot,
                "replan_ms": self.replan_ms}


@dataclass(frozen=True)
class Visit:
    """A completed service: the UAV hovered over ``hotspot`` from ``arrive_s`` to ``depart_s``."""

    hotspot: str
    arrive_s: float
    depart_s: float
    sum_rate_mbps: float


@dataclass(frozen=True, eq=False)
class MissionResult:
    """What a mission achieved, in the docs/model.md §6 metrics, plus its path and events.

    ``distance_m`` is the length flown, ``completion_time_s`` = ``takeoff_s`` + distance / v + total
    hover time (once airborne the UAV is always flying or hovering until it is back; ``takeoff_s`` is
    0 unless it had to wait on the ground for a first task; a UAV that never takes off completes at
    0), ``sum_rate_mbps`` the sum of R_n over the hotspots served (R_n with the users at arrival).
    """

    method: str
    served: tuple[str, ...]
    missed: tuple[tuple[str, str], ...]
    events: tuple[MissionEvent, ...]
    visits: tuple[Visit, ...]
    waypoints: np.ndarray
    distance_m: float
    completion_time_s: float
    sum_rate_mbps: float
    plan_ms: float
    speed_mps: float
    params: MissionParams = field(default_factory=MissionParams)
    takeoff_s: float = 0.0
    observations: tuple[Any, ...] = ()
    inflight: dict[str, Any] | None = None
    energy_j: float | None = None
    battery_j: float | None = None
    hover_energy_j: float | None = None

    @property
    def state_of_charge_j(self) -> float | None:
        """Battery left at the end (J); None without a battery."""
        return None if self.battery_j is None or self.energy_j is None else self.battery_j - self.energy_j

    @property
    def abnormalities(self) -> tuple[str, ...]:
        """Hotspots whose observation was abnormal (in-flight filtering only)."""
        return tuple(o.hotspot for o in self.observations if o.abnormal)

    @property
    def deadline_met(self) -> bool | None:
        """``None`` without a deadline."""
        t = self.params.deadline_s
        return None if t is None else self.completion_time_s <= t + _EPS

    @property
    def replan_ms(self) -> np.ndarray:
        """Replanning time of every scenario event that caused a replan, ms."""
        return np.array([e.replan_ms for e in self.events if e.replan_ms is not None], dtype=float)

    def trajectory(self, slot_s: float | None = None) -> np.ndarray:
        """q_u(t) at every time slot: (M, 3) rows [t, x, y], t = 0, t, 2t, ... and the return time.

        q_u(1) = q_u(M) = the depot and ||q_u(k) - q_u(k-1)|| <= v t (the last slot may be shorter).
        At most :data:`MAX_SLOTS` rows: a shorter slot raises :class:`ParameterError`.
        """
        slot = self.params.slot_s if slot_s is None else slot_s
        check_range("trajectory", "slot_s", slot, 0.0, None, lo_open=True)
        end = self.completion_time_s
        if end / slot + 2 > MAX_SLOTS:
            raise SlotTooShortError(slot, end)
        times = np.arange(math.floor(end / slot) + 1, dtype=float) * slot
        times = times[times < end - _EPS] if end > 0 else times[:1]
        if end > 0:
            times = np.append(times, end)
        wt, wx, wy = self.waypoints.T
        return np.column_stack([times, np.interp(times, wt, wx), np.interp(times, wt, wy)])

    def to_dict(self) -> dict[str, Any]:
        """The JSON of ``uavai mission --json``."""
        rp = self.replan_ms
        return {
            "method": self.method,
            "served": list(self.served),
            "missed": [{"hotspot": h, "reason": r} for h, r in self.missed],
            "events": [e.to_dict() for e in self.events],
            "distance_m": self.distance_m,
            "completion_time_s": self.completion_time_s,
            "sum_rate_mbps": self.sum_rate_mbps,
            "plan_ms": self.plan_ms,
            "replan_ms_p50": float(np.median(rp)) if rp.size else None,
            "replan_ms_max": float(rp.max()) if rp.size else None,
            "deadline_s": self.params.deadline_s,
            "deadline_met": self.deadline_met,
            "slot_s": self.params.slot_s,
            "takeoff_s": self.takeoff_s,
            "energy_j": self.energy_j,
            "hover_energy_j": self.hover_energy_j,
            "battery_j": self.battery_j,
            "state_of_charge_j": self.state_of_charge_j,
            "visits": [{"hotspot": v.hotspot, "arrive_s": v.arrive_s, "depart_s": v.depart_s,
                        "sum_rate_mbps": v.sum_rate_mbps} for v in self.visits],
            **({} if self.inflight is None else {
                **self.inflight, "observations": [_finite(o.to_dict()) for o in self.observations],
                "abnormalities": list(self.abnormalities)}),
        }


def _finite(d: dict[str, Any]) -> dict[str, Any]:
    """NaN (an open-loop surprise: nothing observed) as JSON null."""
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


class _Hotspot:
    """A hotspot the mission knows of: centre, users, and R_n, tau_n for those users."""

    __slots__ = ("centre", "demand", "id", "rate", "service", "xy")

    def __init__(self, hid: str, centre: np.ndarray, xy: np.ndarray, demand: np.ndarray,
                 rate: float, service: float) -> None:
        self.id, self.centre, self.xy, self.demand = hid, centre, xy, demand
        self.rate, self.service = rate, service


def city_of(scenario: Scenario) -> dict[str, Any]:
    """The city features of ``scenario`` (buildings, zones) as keywords of a derived Scenario."""
    return {k: getattr(scenario, k) for k in ("buildings", "zones") if getattr(scenario, k, ())}


def _distance(a: np.ndarray, b: np.ndarray) -> float:
    """Euclidean distance computed as in :attr:`uavai.routing.problem.Problem.dist_m`."""
    d = a - b
    return float(np.sqrt(d[0] * d[0] + d[1] * d[1]))


class _Mission:
    """The state of one simulation (see :func:`simulate_mission`)."""

    def __init__(self, scenario: Scenario, planner: Planner, params: MissionParams,
                 inflight: InFlight | None = None) -> None:
        self.base, self.planner, self.params = scenario, planner, params
        self.inflight = inflight
        self.observations: list[Any] = []
        if inflight is not None:
            inflight.know(scenario.ids, scenario.centres)
            inflight.deadline_s = params.deadline_s
        self.v = scenario.uav.speed_mps
        self.space = scenario_airspace(scenario)     # no-fly obstacles (None: straight lines)
        self.leg_path: list[np.ndarray] | None = None  # corners still to round on the way to the goal
        uav = scenario.uav
        self.j_per_m, self.hover_w = energy_per_metre_j(uav), hover_power_w(uav)
        usable = usable_j(uav)                      # the battery less its reserve, with a margin of
        self.usable_j = None if usable is None else usable - 1e-9 * float(battery_j(uav) or 0.0)  # rounding
        self.depot = scenario.depot.copy()
        self.known: dict[str, _Hotspot] = {}
        users = scenario.users
        order = np.argsort(users.hotspot, kind="stable")     # each hotspot's users, in their order
        ends = np.cumsum(np.bincount(users.hotspot, minlength=scenario.n)).tolist()
        xy, demand = users.xy[order], users.demand_mbit[order]
        centres = scenario.centres.copy()
        rates, service = scenario.sum_rate_mbps.tolist(), scenario.service_s.tolist()
        start = 0
        for i, hid in enumerate(scenario.ids):
            end = ends[i]
            self.known[hid] = _Hotspot(hid, centres[i], xy[start:end], demand[start:end], rates[i],
                                       service[i])
            start = end
        self.alive: list[str] = list(scenario.ids)   # active now (served ones included), in order
        self.changed = False                          # does self.base still describe self.alive?
        self.t = 0.0
        self.pos = self.depot.copy()
        self.route: list[str] = []                   # pending, after the current target
        self.target: str | None = None               # flying to it (None: to the depot)
        self.hovering: str | None = None
        self.hover_start = self.hover_end = 0.0
        self.done = False
        self.idle = False                            # stopped for the caller's decision (SteppedMission)
        self.grounded = False                        # waiting at the depot for a first task
        self.takeoff_s = 0.0
        self.legs: list[float] = []
        self.hovers: list[float] = []
        self.rates: list[float] = []
        self.served: list[str] = []
        self.visits: list[Visit] = []
        self.missed: dict[str, str] = {}             # why the CURRENT life of a hotspot was not served
        # a hotspot may appear again after it disappeared: each life (active at take-off, or one appear
        # event) ends served or missed, so lives are numbered in the order they begin
        self.life_ids: list[str] = list(scenario.ids)
        self.life_of: dict[str, int] = {h: k for k, h in enumerate(scenario.ids)}
        self.life_served: set[int] = set()
        self.life_handed: set[int] = set()            # lives handed to another UAV (fleet missions)
        self.life_missed: dict[int, str] = {}         # reasons of lives that are over
        self.log: list[MissionEvent] = []
        self.waypoints: list[tuple[float, float, float]] = [(0.0, *self.depot)]

    # --- planner calls -------------------------------------------------------------------------
    def scenario_now(self) -> Scenario:
        """Every hotspot active now (served, pending, new) as a :class:`Scenario`."""
        if not self.changed:
            return self.base
        hs = [self.known[h] for h in self.alive]
        counts = [len(h.xy) for h in hs]
        users = Users(np.concatenate([h.xy for h in hs]) if hs else np.zeros((0, 2)),
                      np.repeat(np.arange(len(hs), dtype=np.int64), counts),
                      np.concatenate([h.demand for h in hs]) if hs else np.zeros(0))
        b = self.base
        scn = Scenario(self.depot, tuple(self.alive), np.array([h.centre for h in hs]).reshape(-1, 2),
                       users, b.params, b.uav, b.channel, b.seed, **city_of(b))
        scn.sum_rate_mbps, scn.service_s  # noqa: B018 - the channel model runs here, not in replan_ms
        return scn

    def _check(self, route: np.ndarray, scenario: Scenario, allowed: set[str], what: str) -> list[str]:
        name = getattr(self.planner, "name", type(self.planner).__name__)
        try:
            r = validate_route(route, scenario.n)
        except RouteError as exc:
            raise RouteError(f"planner {name}: {what} returned an invalid route: {exc}") from None
        ids = [scenario.ids[i] for i in r]
        bad = [h for h in ids if h not in allowed]
        if bad:
            raise RouteError(f"planner {name}: {what} returned hotspot {bad[0]}, which is not pending")
        return ids

    def plan(self) -> float:
        start = time.perf_counter()
        route = self.planner.plan(self.base)
        ms = (time.perf_counter() - start) * 1e3
        self.route = self._check(route, self.base, set(self.base.ids), "plan")
        for h in self.base.ids:
            if h not in self.route:
                self.missed[h] = SKIPPED
        self.route = self.fit(self.route, self.depot)
        return ms

    def fit(self, ids: list[str], start_xy: np.ndarray) -> list[str]:
        """With an in-flight belief and a deadline: the route cut to fit the deadline on the belief."""
        if self.inflight is None or self.params.deadline_s is None:
            return ids
        self.inflight.now_s = self.t
        hs = [self.known[h] for h in ids]
        kept = self.inflight.fit_deadline(
            ids, np.array([h.centre for h in hs]).reshape(-1, 2), np.array([h.service for h in hs]),
            np.array([float(h.demand.sum()) for h in hs]), self.depot, start_xy, self.v,
            float(self.inflight.budget_left_s()), airspace=self.space)
        for h in ids:
            if h not in kept:
                self.missed[h] = DEADLINE
        return kept

    def replanned(self, remaining: list[str], added: list[str],
                  start_xy: np.ndarray) -> tuple[list[str], float | None]:
        """The planner's new route (ids) from ``start_xy``, and its time (ms)."""
        scn = self.scenario_now()
        index = {h: i for i, h in enumerate(scn.ids)}
        route = np.array([index[h] for h in remaining], dtype=np.int64)
        new = np.array([index[h] for h in added], dtype=np.int64)
        if self.inflight is not None:
            self.inflight.now_s = self.t
        t0 = time.perf_counter()
        out = self.planner.replan(scn, start_xy.copy(), route, new)
        ms = (time.perf_counter() - t0) * 1e3
        return self._check(out, scn, set(remaining) | set(added), "replan"), ms

    def replan(self, added: list[str]) -> float | None:
        """Replan the rest of the mission from where the UAV is; returns the planner's time (ms)."""
        remaining = ([self.target] if self.target is not None else []) + self.route
        start_xy = self.known[self.hovering].centre if self.hovering else self.pos
        ids, ms = self.replanned(remaining, added, start_xy)
        for h in set(remaining) | set(added):
            if h not in ids:
                self.missed[h] = SKIPPED
        self.route = self.fit(ids, start_xy)
        if self.hovering is None:
            self.next_target()
        if self.grounded and self.target is not None:
            self.grounded, self.takeoff_s = False, self.t
            self.waypoints.append((self.t, *self.pos))
            if self.inflight is not None:
                self.inflight.take_off(self.t)
        return ms

    # --- motion --------------------------------------------------------------------------------
    def flight_m(self, a: np.ndarray, b: np.ndarray) -> float:
        """Flight distance (m) from ``a`` to ``b``: straight, or around the no-fly obstacles."""
        return _distance(a, b) if self.space is None else self.space.distance(a, b)

    def to_go_m(self) -> float:
        """What is left (m) of the flight to the current goal (target or depot)."""
        goal = self.target_xy()
        if self.space is None:
            return _distance(self.pos, goal)
        path = self._leg(goal)
        return sum(_distance(a, b) for a, b in zip([self.pos, *path[:-1]], path, strict=True))

    def _leg(self, goal: np.ndarray) -> list[np.ndarray]:
        """The corners (then ``goal``) still to fly to on the shortest flight to ``goal``."""
        if self.leg_path is None or not np.array_equal(self.leg_path[-1], goal):
            self.leg_path = list(self.space.path(self.pos, goal)[1:])
            self.leg_path[-1] = np.asarray(goal, dtype=float).copy()
        return self.leg_path

    def target_xy(self) -> np.ndarray:
        return self.depot if self.target is None else self.known[self.target].centre

    def used_j(self) -> float:
        """Energy spent so far (J): the legs flown and the hovers finished or cut, plus the hover under
        way (up to now)."""
        hover = float(np.sum(np.asarray(self.hovers))) if self.hovers else 0.0
        if self.hovering is not None:
            hover += self.t - self.hover_start
        flown = float(np.sum(np.asarray(self.legs))) if self.legs else 0.0
        return self.j_per_m * flown + self.hover_w * hover

    def battery_allows(self, h: _Hotspot, service_s: float, here: np.ndarray) -> bool:
        """Whether the UAV at ``here`` can fly to ``h``, serve it for ``service_s`` and fly home without
        crossing the reserve (always, without a battery): the deadline's decision in joules."""
        if self.usable_j is None:
            return True
        there = self.flight_m(here, h.centre) + self.flight_m(h.centre, self.depot)
        need = self.used_j() + self.j_per_m * there + self.hover_w * service_s
        return need <= self.usable_j

    def next_target(self) -> None:
        """Head for the next pending hotspot that fits the deadline and the battery, else for the depot."""
        deadline = self.params.deadline_s
        self.target = None
        self.leg_path = None
        while self.route:
            h = self.known[self.route.pop(0)]
            if self.usable_j is not None:
                service = h.service if self.inflight is None else self.inflight.service_s(h.id, h.service)
                if not self.battery_allows(h, service, self.pos):
                    self.missed[h.id] = BATTERY
                    continue
            if deadline is not None:
                now, service = self.t, h.service
                if self.inflight is not None:      # decided on the belief (hidden demand, open loop)
                    now, service = self.inflight.clock_s(self.t), self.inflight.service_s(h.id, h.service)
                need = (now + self.flight_m(self.pos, h.centre) / self.v + service
                        + self.flight_m(h.centre, self.depot) / self.v)
                if need > deadline + _EPS:
                    self.missed[h.id] = DEADLINE
                    continue
            self.target = h.id
            return

    def advance(self, until: float) -> None:
        """Move the simulation to ``until`` (or to the return, if sooner), phase by phase."""
        while not (self.done or self.idle):
            if self.grounded:
                if math.isinf(until):         # no task ever came: the UAV never took off
                    self.t, self.done = 0.0, True
                else:
                    self.t = until
                return
            if self.hovering is not None:
                if self.hover_end > until:
                    self.t = until
                    return
                self.finish_service()
                continue
            goal = self.target_xy()
            if self.space is not None:           # around the zones: corner by corner, then the goal
                path = self._leg(goal)
                corner = path[0]
                if len(path) > 1:
                    if not self.fly_to(corner, until):
                        return
                    path.pop(0)
                    continue
            if not self.fly_to(goal, until):
                return
            self.leg_path = None
            if self.target is None:
                self.done = True
                self.log.append(MissionEvent(self.t, RETURN, None))
            else:
                h = self.known[self.target]
                self.log.append(MissionEvent(self.t, ARRIVE, h.id))
                self.hovering, self.target = h.id, None
                self.hover_start, self.hover_end = self.t, self.t + h.service
                if self.inflight is not None:
                    self.observe(h)
                if self.hovering == h.id and not self.battery_allows(h, h.service, h.centre):
                    self.refuse_service(h)

    def fly_to(self, goal: np.ndarray, until: float) -> bool:
        """Fly straight towards ``goal``: True on arrival, False when ``until`` comes first (the UAV
        then stops on the way)."""
        leg = _distance(self.pos, goal)
        arrive = self.t + leg / self.v
        if arrive > until:
            if until > self.t:
                step = (until - self.t) * self.v
                self.pos = self.pos + (goal - self.pos) * (step / leg)
                self.legs.append(step)
                self.t = until
                self.waypoints.append((self.t, *self.pos))
            return False
        self.legs.append(leg)
        self.t, self.pos = arrive, goal.copy()
        self.waypoints.append((self.t, *self.pos))
        return True

    def observe(self, h: _Hotspot) -> None:
        """In-flight belief at an arrival: the users are seen; filter event (surprise, abnormality); the
        service is not started if the UAV believes it could not finish it and be back by the deadline
        (hidden demand); replan on an abnormality (or at every hotspot, by the belief's policy)."""
        inf = self.inflight
        assert inf is not None
        event = inf.observe(h.id, self.t, self.t - inf.event_end_s, h.rate, h.service)
        self.observations.append(event)
        deadline = self.params.deadline_s
        fits = (not inf.hidden_demand or deadline is None
                or inf.clock_s(self.t) + self.flight_m(h.centre, self.depot) / self.v <= deadline + _EPS)
        if not fits:
            inf.skip_service(self.t, h.rate, h.service)
            self.hovering = None
            self.missed[h.id] = DEADLINE
        if inf.wants_replan(event):
            self.replan_on_observation(h.id, event)
        elif not fits:
            self.next_target()

    def refuse_service(self, h: _Hotspot) -> None:
        """At an arrival: the service (now known) would cross the reserve; leave without serving."""
        self.hovering = None
        self.missed[h.id] = BATTERY
        if self.inflight is not None:
            self.inflight.skip_service(self.t, h.rate, h.service)
        self.next_target()

    def replan_on_observation(self, hid: str, event: Any) -> None:
        """Replan after the observation of ``hid`` (abnormal, or every one by the belief's policy), with
        the hotspots left out added back; logged as an ``abnormal`` (or ``observed``) event. A fleet
        mission overrides this: the fleet re-allocates (docs/fleet.md)."""
        ms = self.replan(self.dropped(hid))
        self.log.append(MissionEvent(self.t, ABNORMAL if event.abnormal else OBSERVED, hid, ms))

    def dropped(self, current: str | None = None) -> list[str]:
        """Hotspots left out for the deadline (or by the planner), which may fit an updated belief again:
        alive, this life not served, not pending or being served, not ``current``."""
        return [x for x in self.alive if self.missed.get(x) in (DEADLINE, SKIPPED) and x != current
                and self.life_of[x] not in self.life_served and x not in self.route
                and x != self.target and x != self.hovering]

    def finish_service(self) -> None:
        h = self.known[self.hovering]
        self.hovers.append(h.service)
        self.rates.append(h.rate)
        self.served.append(h.id)
        self.life_served.add(self.life_of[h.id])
        self.visits.append(Visit(h.id, self.hover_start, self.hover_end, h.rate))
        self.t = self.hover_end
        self.waypoints.append((self.t, *self.pos))
        self.hovering = None
        self.next_target()

    # --- scenario events -----------------------------------------------------------------------
    def apply(self, e: Event) -> None:
        """Apply scenario event ``e`` at the current time and replan if it changes what is left."""
        h = e.hotspot
        if e.kind == APPEAR:
            self.new_life(h)
        if self.done:
            if e.kind == APPEAR:
                self.missed[h] = TOO_LATE
            self.log.append(MissionEvent(e.time_s, e.kind, h))
            return
        added: list[str] = []
        affects = False
        if e.kind == APPEAR:
            self.known[h] = self._hotspot(h, e.centre, e.user_xy, e.user_demand_mbit)
            self.alive.append(h)
            if self.inflight is not None:
                self.inflight.know([h], np.asarray(e.centre, dtype=float).reshape(1, 2))
            added, affects = [h], True
        elif e.kind == DISAPPEAR:
            self.alive.remove(h)
            if self.hovering == h:
                self.hovers.append(self.t - self.hover_start)
                self.waypoints.append((self.t, *self.pos))
                self.hovering = None
                self.missed[h] = VANISHED_DURING
                affects = True
            elif self.target == h or h in self.route:
                if h in self.route:
                    self.route.remove(h)
                else:
                    self.target = None
                self.missed[h] = VANISHED
                affects = True
        else:
            old = self.known[h]
            self.known[h] = self._hotspot(h, old.centre, e.user_xy, e.user_demand_mbit)
            if self.hovering == h:          # the service under way keeps its users
                self.known[h].rate, self.known[h].service = old.rate, old.service
            affects = self.target == h or h in self.route
        self.changed = True
        ms = self.replan(added) if affects else None
        self.log.append(MissionEvent(e.time_s, e.kind, h, ms))

    def new_life(self, h: str) -> None:
        """Start a new life of ``h`` (it appears); an earlier, unserved life keeps its reason."""
        old = self.life_of.get(h)
        if old is not None and old not in self.life_served:
            self.life_missed[old] = self.missed.pop(h)
        self.missed.pop(h, None)
        self.life_of[h] = len(self.life_ids)
        self.life_ids.append(h)

    def outcomes_missed(self) -> tuple[tuple[str, str], ...]:
        """(hotspot, reason) of every life not served, in the order the lives began."""
        out = []
        for k, h in enumerate(self.life_ids):
            if k not in self.life_served and k not in self.life_handed:
                out.append((h, self.life_missed[k] if k in self.life_missed else self.missed[h]))
        return tuple(out)

    def _hotspot(self, hid: str, centre: np.ndarray, xy: np.ndarray, demand: np.ndarray) -> _Hotspot:
        b = self.base
        rate = hotspot_sum_rates(xy, np.zeros(len(xy), dtype=np.int64), centre[None, :],
                                 b.uav.altitude_m, b.channel, b.buildings)
        service = service_times_s(np.array([demand.sum()]), rate)
        return _Hotspot(hid, np.asarray(centre, dtype=float).copy(), xy, demand,
                        float(rate[0]), float(service[0]))


def simulate_mission(scenario: Scenario, planner: Planner, schedule: EventSchedule | None = None,
                     params: MissionParams | None = None, *,
                     inflight: InFlight | None = None) -> MissionResult:
    """Fly ``planner``'s plan for ``scenario``, replanning at every event of ``schedule``.

    Without events the figures are those of :func:`uavai.routing.problem.route_metrics` for the plan.
    ``inflight`` (:class:`uavai.mission.belief.InFlight`): the UAV's in-flight belief (hidden demand,
    Kalman filtering, abnormality replanning, deadline decisions on the belief; docs/mission.md).
    """
    params = params or MissionParams()
    schedule = schedule or EventSchedule()
    schedule.check(scenario.ids, scenario)
    m = _Mission(scenario, planner, params, inflight)
    plan_ms = m.plan()
    m.next_target()
    m.grounded = m.target is None and len(schedule) > 0
    for e in schedule:
        m.advance(e.time_s)
        m.apply(e)
    m.advance(math.inf)
    return mission_result(m, getattr(planner, "name", type(planner).__name__), plan_ms)


def mission_result(m: _Mission, method: str, plan_ms: float) -> MissionResult:
    """The :class:`MissionResult` of a finished mission ``m``."""
    inflight = m.inflight
    missed = m.outcomes_missed()
    distance = float(np.sum(np.asarray(m.legs))) if m.legs else 0.0
    hover = float(np.sum(np.asarray(m.hovers))) if m.hovers else 0.0
    completion = m.takeoff_s + distance / m.v + hover if m.legs else 0.0
    hover_j = m.hover_w * hover
    if abs(completion - m.t) > 1e-6 * max(1.0, m.t):  # pragma: no cover - an invariant
        raise AssertionError(f"mission clock {m.t} != distance / v + hover {completion}")
    return MissionResult(
        method=method,
        served=tuple(m.served), missed=missed, events=tuple(m.log), visits=tuple(m.visits),
        waypoints=np.array(m.waypoints, dtype=float), distance_m=distance, completion_time_s=completion,
        sum_rate_mbps=float(np.sum(np.asarray(m.rates))) if m.rates else 0.0, plan_ms=plan_ms,
        speed_mps=m.v, params=m.params, takeoff_s=m.takeoff_s, observations=tuple(m.observations),
        inflight=None if inflight is None else {
            "hidden_demand": inflight.hidden_demand, "filtering": inflight.filtering,
            "replan_on": inflight.replan_policy, "abnormality_threshold": inflight.filter.threshold},
        energy_j=m.j_per_m * distance + hover_j, battery_j=battery_j(m.base.uav), hover_energy_j=hover_j,
    )


__all__ = ["ABNORMAL", "BATTERY", "DEADLINE", "OBSERVED", "SKIPPED", "TOO_LATE", "VANISHED",
           "VANISHED_DURING", "MissionEvent", "MissionParams", "MissionResult", "Visit", "simulate_mission"]
