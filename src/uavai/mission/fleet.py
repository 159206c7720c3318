"""Fleet missions: K UAVs fly at once through the same scenario events (docs/fleet.md).

Each UAV is one single-UAV mission of :mod:`uavai.mission.simulator` (the same motion, hover, deadline,
take-off and missed-hotspot rules) on its own view of the scenario: the hotspots the fleet planner gave
it, its depot. The fleet planner (:class:`~uavai.planners.base.FleetPlanner`) plans the K routes
together; at a scenario event every UAV is first moved to the event's time, then

- an **appearing** hotspot goes to the UAV chosen by the planner's ``assign`` among the UAVs still out
  (or waiting on the ground for a first task), which then replans with the planner's ``replan`` on its
  view; when every UAV is back, the hotspot is missed as "appeared after the UAV returned";
- a **disappearance** or a **users change** goes to the UAV that owns the hotspot, as in a single-UAV
  mission (hotspots the plan left out belong to UAV 0, where they are missed as skipped).

The replanning time of an event is ``assign`` plus the owner's ``replan``. With one UAV the result of
that UAV is exactly :func:`~uavai.mission.simulator.simulate_mission`'s with the fleet planner's
single-UAV planner (tested).

**In flight** (``inflight=``, an :class:`~uavai.mission.belief.InFlight`): each UAV observes the
hotspots it serves with its own Kalman filter and believed clock (:meth:`InFlight.sharing`), and the
fleet shares one belief: the predictions and the hotspots whose users any UAV has seen. The UAVs then
fly in time order (every arrival of any UAV is an instant of the fleet), and an observation the belief
wants a replan for (abnormal; every one with ``replan="every"``) makes the fleet **re-allocate**: the
observing UAV's pending hotspots and every hotspot any UAV left out (deadline, skipped) are handed out
again one by one by the planner's ``assign`` (with ``ready_s``: the believed rest of each UAV's
service), and every UAV whose hotspots changed replans (``replan``, then the deadline fit on its own
belief). With hidden demand the planner sees :meth:`InFlight.believed_scenario`. With one UAV (or one
UAV still out) the re-allocation is that UAV's single-UAV replan, so K = 1 is exactly
``simulate_mission(..., inflight=)`` (tested).
"""

from __future__ import annotations

import inspect
import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from uavai.mission.simulator import (
    ABNORMAL,
    OBSERVED,
    MissionEvent,
    MissionParams,
    MissionResult,
    _Mission,
    city_of,
    mission_result,
)
from uavai.network.events import APPEAR, EventSchedule
from uavai.network.scenario import Scenario, Users
from uavai.planners.base import PlannerError
from uavai.planners.fleet import uav_view
from uavai.planners.registry import PluginPlanner
from uavai.routing import validate_routes

if TYPE_CHECKING:
    from uavai.mission.belief import InFlight


class _UAVView:
    """The planner one UAV's mission talks to: its planned route, then the fleet planner's replan."""

    def __init__(self, planner: Any, route: np.ndarray, inflight: InFlight | None = None) -> None:
        self.fleet, self.route, self.inflight = planner, route, inflight
        self.name = getattr(planner, "name", type(planner).__name__)

    def plan(self, scenario: Scenario) -> np.ndarray:
        return self.route

    def replan(self, scenario: Scenario, start_xy: np.ndarray, route: np.ndarray,
               added: np.ndarray) -> np.ndarray:
        if self.inflight is not None:
            scenario = self.inflight.believed_scenario(scenario)
        return self.fleet.replan(scenario, start_xy, route, added)


class _FleetUAV(_Mission):
    """One UAV of an in-flight fleet mission: an observation that wants a replan waits for the fleet
    (which re-allocates once every UAV has reached the same instant)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.surprise: tuple[str, Any] | None = None

    def replan_on_observation(self, hid: str, event: Any) -> None:
        self.surprise = (hid, event)

    def next_instant(self) -> float:
        """When this UAV's next arrival or end of service happens as things stand (inf: none)."""
        if self.done or self.grounded:
            return math.inf
        if self.hovering is not None:
            return self.hover_end
        if self.target is None:
            return math.inf
        return self.t + self.to_go_m() / self.v

    def pending(self) -> list[str]:
        return ([self.target] if self.target is not None else []) + self.route

    def start_xy(self) -> np.ndarray:
        return self.known[self.hovering].centre if self.hovering else self.pos

    def ready_s(self) -> float:
        """The believed time (s) from now until the UAV is free where it is (the rest of its service)."""
        assert self.inflight is not None
        return max(0.0, self.inflight.clock_s(self.t) - self.t) if self.hovering else 0.0


def _hand_over(h: str, src: _Mission, dst: _Mission) -> None:
    """Hotspot ``h`` (its current life) moves from UAV ``src`` to UAV ``dst``."""
    src.alive.remove(h)
    src.changed = True
    src.missed.pop(h, None)
    src.life_handed.add(src.life_of.pop(h))
    dst.known[h] = src.known[h]
    dst.alive.append(h)
    dst.changed = True
    dst.life_of[h] = len(dst.life_ids)
    dst.life_ids.append(h)


@dataclass(frozen=True)
class Assignment:
    """Hotspot ``hotspot`` appeared at ``time_s`` and went to UAV ``uav`` (``assign_ms``: the choice)."""

    time_s: float
    hotspot: str
    uav: int
    assign_ms: float


@dataclass(frozen=True, eq=False)
class FleetMissionResult:
    """One :class:`MissionResult` per UAV, and the fleet's figures."""

    method: str
    uavs: tuple[MissionResult, ...]
    depots: np.ndarray
    plan_ms: float
    assignments: tuple[Assignment, ...]
    event_ms: tuple[float, ...]
    params: MissionParams
    inflight: dict[str, Any] | None = None
    reallocations: int = 0

    @property
    def observations(self) -> tuple[tuple[int, Any], ...]:
        """(UAV, filter event) of every observation, UAV by UAV (in-flight missions)."""
        return tuple((k, o) for k, u in enumerate(self.uavs) for o in u.observations)

    @property
    def abnormalities(self) -> tuple[str, ...]:
        return tuple(h for u in self.uavs for h in u.abnormalities)

    @property
    def makespan_s(self) -> float:
        """The mission's completion time: the last UAV's return."""
        return max(u.completion_time_s for u in self.uavs)

    @property
    def completion_time_s(self) -> float:
        return self.makespan_s

    @property
    def distance_m(self) -> float:
        return float(sum(u.distance_m for u in self.uavs))

    @property
    def sum_rate_mbps(self) -> float:
        return float(sum(u.sum_rate_mbps for u in self.uavs))

    @property
    def served(self) -> tuple[str, ...]:
        return tuple(h for u in self.uavs for h in u.served)

    @property
    def missed(self) -> tuple[tuple[str, str, int], ...]:
        """(hotspot, reason, UAV) of every life no UAV served."""
        return tuple((h, r, k) for k, u in enumerate(self.uavs) for h, r in u.missed)

    @property
    def replan_ms(self) -> np.ndarray:
        """Replanning time of every scenario event that made the fleet replan (assign + replan), ms."""
        return np.asarray(self.event_ms, dtype=float)

    @property
    def deadline_met(self) -> bool | None:
        met = [u.deadline_met for u in self.uavs]
        return None if met[0] is None else all(met)

    def to_dict(self) -> dict[str, Any]:
        """The JSON of ``uavai mission --uavs K --json``: the fleet's figures, then ``uavs`` (each
        UAV's single-mission object with its ``uav`` index and ``depot``) and ``assignments``."""
        rp = self.replan_ms
        per = []
        for k, u in enumerate(self.uavs):
            d = u.to_dict()
            per.append({"uav": k, "depot": {"x": float(self.depots[k, 0]), "y": float(self.depots[k, 1])},
                        **d})
        return {
            "method": self.method,
            "n_uavs": len(self.uavs),
            "served": list(self.served),
            "missed": [{"hotspot": h, "reason": r, "uav": k} for h, r, k in self.missed],
            "makespan_s": self.makespan_s,
            "completion_time_s": self.makespan_s,
            "distance_m": self.distance_m,
            "sum_rate_mbps": self.sum_rate_mbps,
            "plan_ms": self.plan_ms,
            "replan_ms_p50": float(np.median(rp)) if rp.size else None,
            "replan_ms_max": float(rp.max()) if rp.size else None,
            "deadline_s": self.params.deadline_s,
            "deadline_met": self.deadline_met,
            "energy_j": float(sum(u.energy_j or 0.0 for u in self.uavs)),
            "assignments": [{"time_s": a.time_s, "hotspot": a.hotspot, "uav": a.uav, "assign_ms": a.assign_ms}
                            for a in self.assignments],
            "uavs": per,
            **({} if self.inflight is None else {
                **self.inflight, "reallocations": self.reallocations,
                "observations": [{"uav": k, **o} for k, u in enumerate(per) for o in u["observations"]],
                "abnormalities": list(self.abnormalities)}),
        }


def _fleet_state(missions: list[_Mission], e: Any) -> tuple[Scenario, np.ndarray, list[np.ndarray], int]:
    """Every hotspot known to any UAV now plus the one appearing, where each UAV is, what it has left."""
    scn = _fleet_scenario(missions, e)
    index = {h: i for i, h in enumerate(scn.ids)}
    starts = np.array([m.known[m.hovering].centre if m.hovering else m.pos for m in missions], dtype=float)
    routes = [np.array([index[h] for h in (([m.target] if m.target is not None else []) + m.route)],
                       dtype=np.int64) for m in missions]
    return scn, starts, routes, scn.n - 1


def _fleet_scenario(missions: list[_Mission], e: Any = None) -> Scenario:
    """Every hotspot alive in any UAV's mission (UAV by UAV), then ``e``'s appearing one if given."""
    ids: list[str] = []
    centres, xy, owner_of_user, demand = [], [], [], []
    for m in missions:
        for h in m.alive:
            hs = m.known[h]
            owner_of_user.append(np.full(len(hs.xy), len(ids), dtype=np.int64))
            ids.append(h)
            centres.append(hs.centre)
            xy.append(hs.xy)
            demand.append(hs.demand)
    if e is not None:
        owner_of_user.append(np.full(len(e.user_xy), len(ids), dtype=np.int64))
        ids.append(e.hotspot)
        centres.append(e.centre)
        xy.append(e.user_xy)
        demand.append(e.user_demand_mbit)
    b = missions[0].base
    scn = Scenario(missions[0].depot, tuple(ids), np.array(centres).reshape(-1, 2),
                   Users(np.concatenate(xy).reshape(-1, 2), np.concatenate(owner_of_user),
                         np.concatenate(demand)), b.params, b.uav, b.channel, b.seed, **city_of(b))
    scn.sum_rate_mbps, scn.service_s  # noqa: B018 - the channel model runs here, not in assign_ms
    return scn


def simulate_fleet(scenario: Scenario, depots: Any, planner: Any, schedule: EventSchedule | None = None,
                   params: MissionParams | None = None, *,
                   inflight: InFlight | None = None, reallocate: bool = True) -> FleetMissionResult:
    """Fly ``planner``'s K routes (``depots`` (K, 2), or a :class:`~uavai.network.fleet.Fleet`) at once,
    with every event of ``schedule`` (module docstring); ``inflight``: UAV 0's belief, the others'
    share it (:meth:`~uavai.mission.belief.InFlight.sharing`); ``reallocate=False``: on a surprise only
    the observing UAV replans, as a single UAV would (the ablation of docs/fleet.md)."""
    depots = np.asarray(getattr(depots, "depots", depots), dtype=float)
    for m in ("plan_fleet", "assign", "replan"):
        if not callable(getattr(planner, m, None)):
            raise PlannerError(f"planner {getattr(planner, 'name', planner)!r} is not a fleet planner "
                               f"(no {m})")
    params = params or MissionParams()
    schedule = schedule or EventSchedule()
    schedule.check(scenario.ids, scenario)
    k = len(depots)
    name = getattr(planner, "name", type(planner).__name__)
    beliefs: list[Any] = [None] * k
    if inflight is not None:
        beliefs = [inflight, *(inflight.sharing() for _ in range(k - 1))]
    seen = scenario if inflight is None else inflight.believed_scenario(scenario)
    t0 = time.perf_counter()
    routes = planner.plan_fleet(seen, depots)
    plan_ms = (time.perf_counter() - t0) * 1e3
    routes = validate_routes(routes, scenario.n, k)
    owner = np.zeros(scenario.n, dtype=np.int64)             # hotspots left out belong to UAV 0
    for j, r in enumerate(routes):
        owner[r] = j
    missions: list[Any] = []
    owner_of: dict[str, int] = {}
    for j in range(k):
        part = np.flatnonzero(owner == j)                     # scenario order
        local = np.searchsorted(part, routes[j])
        view = uav_view(scenario, part, depots[j])
        kind = _Mission if inflight is None else _FleetUAV
        m = kind(view, _UAVView(planner, local, beliefs[j]), params, beliefs[j])
        m.plan()
        m.next_target()
        m.grounded = m.target is None and len(schedule) > 0
        missions.append(m)
        owner_of.update({h: j for h in view.ids})
    own = planner.planner if isinstance(planner, PluginPlanner) else planner     # a plug-in's own assign
    with_ready = inflight is not None and "ready_s" in _parameters(own.assign)
    assignments: list[Assignment] = []
    event_ms: list[float] = []
    counts = {"reallocations": 0}

    def choose(scn: Scenario, starts: np.ndarray, left: list[np.ndarray], added: int,
               active: np.ndarray) -> tuple[int, float]:
        """``assign``'s choice (checked) and its time (ms); ``scn`` as the planner may see it."""
        extra = {"ready_s": np.array([m.ready_s() for m in missions])} if with_ready else {}
        t0 = time.perf_counter()
        got = planner.assign(scn, depots, starts, left, added, active, **extra)
        ms = (time.perf_counter() - t0) * 1e3
        if isinstance(got, bool) or not isinstance(got, int | np.integer) or not (
                0 <= got < k and active[got]):
            raise PlannerError(f"planner {name}: assign returned {got!r}, not the index of a UAV "
                               "that can take work")
        return int(got), ms

    def on_surprise(j: int, hid: str) -> float:
        """The fleet's answer to UAV ``j``'s observation of ``hid`` (module docstring); its time (ms)."""
        m = missions[j]
        active = np.array([not x.done for x in missions])
        if active.sum() <= 1 or not reallocate:
            return m.replan(m.dropped(hid))
        counts["reallocations"] += 1
        old = [x.pending() for x in missions]
        pool = [(h, j) for h in old[j]]
        pool += [(h, i) for i, x in enumerate(missions) for h in x.dropped(hid if i == j else None)]
        scn = inflight.believed_scenario(_fleet_scenario(missions))
        index = {h: n for n, h in enumerate(scn.ids)}
        starts = np.array([x.start_xy() for x in missions], dtype=float)
        plan = [list(p) for p in old]
        plan[j] = []
        given: list[list[str]] = [[] for _ in range(k)]
        ms = 0.0
        for h, _ in pool:
            left = [np.array([index[x] for x in p], dtype=np.int64) for p in plan]
            i, t_ms = choose(scn, starts, left, index[h], active)
            ms += t_ms
            plan[i].append(h)
            given[i].append(h)
        for i in range(k):
            if i != j and not given[i]:
                continue
            for h, src in pool:
                if h in given[i] and src != i:
                    _hand_over(h, missions[src], missions[i])
                    owner_of[h] = i
            x = missions[i]
            kept = [h for h in old[i] if h in given[i]] if i == j else old[i]
            x.target, x.route = None, kept
            ms += x.replan([h for h in given[i] if h not in kept])
        return ms

    def fly_to(until: float) -> None:
        """Every UAV to time ``until``; in flight, instant by instant, re-allocating on surprises."""
        if inflight is None:
            for m in missions:
                m.advance(until)
            return
        while True:
            instants = [m.next_instant() for m in missions]
            t_next = min([until, *instants])
            for m, t in zip(missions, instants, strict=True):
                if t <= t_next:                # only the UAVs with something happening move now
                    m.advance(t_next)
            if not any(m.surprise is not None for m in missions):
                if t_next >= until:
                    for m in missions:
                        m.advance(until)
                    return
                continue
            for m in missions:                 # the fleet re-allocates with every UAV at t_next
                m.advance(t_next)
            for j, m in enumerate(missions):
                if m.surprise is not None:
                    hid, event = m.surprise
                    m.surprise = None
                    ms = on_surprise(j, hid)
                    m.log.append(MissionEvent(m.t, ABNORMAL if event.abnormal else OBSERVED, hid, ms))
                    event_ms.append(ms)
            if t_next >= until:
                for m in missions:
                    m.advance(until)
                return

    for e in schedule:
        fly_to(e.time_s)
        ms_assign = 0.0
        if e.kind == APPEAR:
            active = np.array([not m.done for m in missions])
            if active.sum() > 1:
                scn, starts, left, added = _fleet_state(missions, e)
                if inflight is not None:
                    scn = inflight.believed_scenario(scn)
                j, ms_assign = choose(scn, starts, left, added, active)
            else:
                j = int(np.flatnonzero(active)[0]) if active.any() else owner_of.get(e.hotspot, 0)
            owner_of[e.hotspot] = j
            assignments.append(Assignment(e.time_s, e.hotspot, j, ms_assign))
        else:
            j = owner_of[e.hotspot]
        missions[j].apply(e)
        ms = missions[j].log[-1].replan_ms
        if ms is not None:
            event_ms.append(ms + ms_assign)
    fly_to(math.inf)
    uavs = tuple(mission_result(m, name, plan_ms) for m in missions)
    summary = None if inflight is None else {
        "hidden_demand": inflight.hidden_demand, "filtering": inflight.filtering,
        "replan_on": inflight.replan_policy, "abnormality_threshold": inflight.filter.threshold}
    return FleetMissionResult(name, uavs, depots, plan_ms, tuple(assignments), tuple(event_ms), params,
                              summary, counts["reallocations"])


def _parameters(fn: Any) -> set[str]:
    try:
        return set(inspect.signature(fn).parameters)
    except (TypeError, ValueError):
        return set()


__all__ = ["Assignment", "FleetMissionResult", "simulate_fleet"]
