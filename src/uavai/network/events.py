"""Event schedules of a dynamic mission (paper §2, Fig. 1; docs/model.md §6 "time-varying missions").

An *event* happens at time ``s`` (seconds after take-off) to one hotspot ``h``:

- ``appear``: ``h`` becomes active, at centre ``(x, y)`` with its users;
- ``disappear``: ``h`` stops being active (its users leave);
- ``users``: the users of ``h`` change (new positions and demands, so new R_n and tau_n).

A schedule is checked against the hotspots active at take-off: a hotspot may appear only when it is
not active, may disappear or change users only while it is active. These scenario events are not the
paper's events e (the UAV's arrivals at hotspots); :mod:`uavai.mission.simulator` records both.

In a scenario file the schedule is the top-level ``events`` list, one object per event::

    {"time_s": 120.0, "kind": "appear", "id": "h071", "x": 310.5, "y": 1742.0,
     "users": [{"x": 305.1, "y": 1720.9, "demand_mbit": 400.0}, ...]}
    {"time_s": 300.0, "kind": "disappear", "id": "h012"}
    {"time_s": 450.0, "kind": "users", "id": "h003", "users": [...]}
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uavai.errors import ScenarioError
from uavai.network.scenario import DEPOT_ID, HotspotMap, Scenario, Users, draw_users, make_maps
from uavai.params import MAX_DEMAND_MBIT, MAX_TIME_S, ScenarioParams, check_int, is_finite_number

APPEAR, DISAPPEAR, USERS = "appear", "disappear", "users"
#: Most fresh hotspots (on no map) a generated schedule may add: ten times the test map, so that an
#: absurd ``--appear`` is an error line instead of an out-of-memory traceback.
MAX_FRESH = 1000
KINDS = (APPEAR, DISAPPEAR, USERS)
_KEYS = {APPEAR: {"time_s", "kind", "id", "x", "y", "users"},
         DISAPPEAR: {"time_s", "kind", "id"},
         USERS: {"time_s", "kind", "id", "users"}}


def _number(value: Any, where: str) -> float:
    if not is_finite_number(value):
        raise ScenarioError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


@dataclass(frozen=True, eq=False)
class Event:
    """One scenario event: at ``time_s``, hotspot ``hotspot`` appears, disappears or changes users.

    ``centre`` (2,) is given for ``appear`` only; ``user_xy`` (K, 2) and ``user_demand_mbit`` (K,)
    for ``appear`` and ``users`` only, with K >= 1 (docs/model.md §1: at least one user per hotspot).
    """

    time_s: float
    kind: str
    hotspot: str
    centre: np.ndarray | None = None
    user_xy: np.ndarray | None = None
    user_demand_mbit: np.ndarray | None = None

    def __post_init__(self) -> None:
        where = f"event {self.kind!r} of {self.hotspot!r}"
        if self.kind not in KINDS:
            raise ScenarioError(f"event kind: expected one of {', '.join(KINDS)}, got {self.kind!r}")
        if not isinstance(self.hotspot, str) or not self.hotspot:
            raise ScenarioError(f"event id: expected a non-empty string, got {self.hotspot!r}")
        if self.hotspot == DEPOT_ID:
            raise ScenarioError(f"{where}: the depot cannot appear, disappear or change users")
        t = _number(self.time_s, f"{where}: time_s")
        if t < 0:
            raise ScenarioError(f"{where}: time_s must be >= 0, got {t:g}")
        if t > MAX_TIME_S:
            raise ScenarioError(f"{where}: time_s must be <= {MAX_TIME_S:g} (docs/limits.md), got {t:g}")
        object.__setattr__(self, "time_s", t)
        if self.kind == APPEAR:
            if self.centre is None:
                raise ScenarioError(f"{where}: an appearing hotspot needs its centre x, y")
            centre = np.asarray(self.centre, dtype=float).reshape(-1)
            if centre.shape != (2,) or not np.all(np.isfinite(centre)):
                raise ScenarioError(f"{where}: centre must be two finite numbers, got {self.centre!r}")
            object.__setattr__(self, "centre", centre)
        elif self.centre is not None:
            raise ScenarioError(f"{where}: only an appearing hotspot has a centre")
        if self.kind == DISAPPEAR:
            if self.user_xy is not None or self.user_demand_mbit is not None:
                raise ScenarioError(f"{where}: a disappearing hotspot has no users")
            return
        if self.user_xy is None or self.user_demand_mbit is None:
            raise ScenarioError(f"{where}: users are required")
        xy = np.asarray(self.user_xy, dtype=float)
        demand = np.asarray(self.user_demand_mbit, dtype=float)
        if xy.ndim != 2 or xy.shape[1:] != (2,) or demand.shape != (len(xy),):
            raise ScenarioError(f"{where}: users need one (x, y) and one demand_mbit each")
        if len(xy) == 0:
            raise ScenarioError(f"{where}: at least one user is required")
        if not (np.all(np.isfinite(xy)) and np.all(np.isfinite(demand))):
            raise ScenarioError(f"{where}: user positions and demands must be finite numbers")
        if np.any(demand < 0):
            raise ScenarioError(f"{where}: user demand_mbit must be >= 0, got {float(demand.min()):g}")
        if np.any(demand > MAX_DEMAND_MBIT):
            raise ScenarioError(f"{where}: user demand_mbit must be <= {MAX_DEMAND_MBIT:g} (docs/limits.md),"
                                f" got {float(demand.max()):g}")
        object.__setattr__(self, "user_xy", xy)
        object.__setattr__(self, "user_demand_mbit", demand)

    def to_dict(self) -> dict[str, Any]:
        """The event as one object of a scenario file's ``events`` list."""
        out: dict[str, Any] = {"time_s": self.time_s, "kind": self.kind, "id": self.hotspot}
        if self.centre is not None:
            out["x"], out["y"] = float(self.centre[0]), float(self.centre[1])
        if self.user_xy is not None:
            out["users"] = [{"x": float(x), "y": float(y), "demand_mbit": float(d)}
                            for (x, y), d in zip(self.user_xy, self.user_demand_mbit, strict=True)]
        return out

    @classmethod
    def from_dict(cls, data: Any, where: str = "event") -> Event:
        """Parse one object of a scenario file's ``events`` list; errors name ``where`` and the key."""
        if not isinstance(data, dict):
            raise ScenarioError(f"{where}: expected an object, got {type(data).__name__}")
        kind = data.get("kind")
        if kind not in KINDS:
            raise ScenarioError(f"{where}.kind: expected one of {', '.join(KINDS)}, got {kind!r}")
        missing = sorted(_KEYS[kind] - set(data))
        if missing:
            raise ScenarioError(f"{where}: missing key(s) {', '.join(missing)} for a {kind!r} event")
        unknown = sorted(set(data) - _KEYS[kind])
        if unknown:
            raise ScenarioError(f"{where}: unknown key(s) {', '.join(unknown)} for a {kind!r} event;"
                                f" expected {', '.join(sorted(_KEYS[kind]))}")
        hid = data["id"]
        if not isinstance(hid, str) or not hid:
            raise ScenarioError(f"{where}.id: expected a non-empty string, got {hid!r}")
        time_s = _number(data["time_s"], f"{where}.time_s")
        centre = None
        if kind == APPEAR:
            centre = np.array([_number(data["x"], f"{where}.x"), _number(data["y"], f"{where}.y")])
        xy = demand = None
        if kind != DISAPPEAR:
            users = data["users"]
            if not isinstance(users, list) or not users:
                raise ScenarioError(f"{where}.users: expected a non-empty list of users")
            xy = np.zeros((len(users), 2))
            demand = np.zeros(len(users))
            for k, user in enumerate(users):
                uw = f"{where}.users[{k}]"
                if not isinstance(user, dict) or set(user) != {"x", "y", "demand_mbit"}:
                    raise ScenarioError(f"{uw}: expected an object with keys x, y, demand_mbit")
                xy[k] = _number(user["x"], f"{uw}.x"), _number(user["y"], f"{uw}.y")
                demand[k] = _number(user["demand_mbit"], f"{uw}.demand_mbit")
        try:
            return cls(time_s, kind, hid, centre, xy, demand)
        except ScenarioError as exc:
            raise ScenarioError(f"{where}: {exc}") from None


@dataclass(frozen=True, eq=False)
class EventSchedule:
    """Scenario events in time order (ties keep their given order).

    ``given_index[k]`` is the position event ``k`` had in the sequence given (its index in the file's
    ``events`` list), so that messages name the event as the file does.
    """

    events: tuple[Event, ...] = ()
    given_index: tuple[int, ...] = field(init=False, repr=False, default=())

    def __post_init__(self) -> None:
        events = tuple(self.events)
        for e in events:
            if not isinstance(e, Event):
                raise ScenarioError(f"events: expected Event objects, got {type(e).__name__}")
        order = sorted(range(len(events)), key=lambda i: events[i].time_s)
        object.__setattr__(self, "events", tuple(events[i] for i in order))
        object.__setattr__(self, "given_index", tuple(order))

    def __len__(self) -> int:
        return len(self.events)

    def __iter__(self):
        return iter(self.events)

    def check(self, active_ids: Iterable[str], scenario: Scenario | None = None) -> None:
        """Raise :class:`ScenarioError` unless every event is possible, given the hotspots active at
        take-off: appear only when not active, disappear or change users only while active.

        With ``scenario`` (the one at take-off), an appearing centre must lie in its area, users in
        the area grown by the user radius, and every new hotspot's sum-rate and hover time must be
        computable (:meth:`~uavai.network.scenario.Scenario.check_service`).
        """
        active = set(active_ids)
        centre_of = dict(zip(scenario.ids, scenario.centres, strict=True)) if scenario is not None else {}
        for i, e in enumerate(self.events):
            where = f"events[{self.given_index[i]}] at {e.time_s:g} s"
            if scenario is not None:
                if e.kind == APPEAR:
                    centre_of[e.hotspot] = e.centre
                self._check_in_world(e, scenario, centre_of.get(e.hotspot), where)
            if e.kind == APPEAR:
                if e.hotspot in active:
                    raise ScenarioError(f"{where}: hotspot {e.hotspot} appears but is already active")
                active.add(e.hotspot)
            else:
                if e.hotspot not in active:
                    verb = "disappears" if e.kind == DISAPPEAR else "changes users"
                    raise ScenarioError(f"{where}: hotspot {e.hotspot} {verb} but is not active")
                if e.kind == DISAPPEAR:
                    active.discard(e.hotspot)

    @staticmethod
    def _check_in_world(e: Event, scenario: Scenario, centre: np.ndarray | None, where: str) -> None:
        """The event's centre and users inside ``scenario``'s area; its hotspot can be served."""
        p = scenario.params
        size = np.array([p.width_m, p.height_m])
        if e.centre is not None and not np.all((e.centre >= 0) & (e.centre <= size)):
            raise ScenarioError(f"{where}: hotspot {e.hotspot}: x, y = {e.centre[0]:g}, {e.centre[1]:g} lie"
                                f" outside the area [0, {p.width_m:g}] x [0, {p.height_m:g}]")
        if e.user_xy is None or centre is None:
            return
        r = p.user_radius_m
        if not np.all((e.user_xy >= -r) & (e.user_xy <= size + r)):
            raise ScenarioError(f"{where}: hotspot {e.hotspot}: a user lies outside the area grown by"
                                f" params.user_radius_m ([{-r:g}, {p.width_m + r:g}] x"
                                f" [{-r:g}, {p.height_m + r:g}])")
        users = Users(e.user_xy, np.zeros(len(e.user_xy), dtype=np.int64), e.user_demand_mbit)
        one = Scenario(scenario.depot, (e.hotspot,), np.asarray(centre).reshape(1, 2), users, p, scenario.uav,
                       scenario.channel, buildings=scenario.buildings, zones=scenario.zones)
        try:
            one.check_service()
        except ScenarioError as exc:
            raise ScenarioError(f"{where}: {exc}") from None

    def to_list(self) -> list[dict[str, Any]]:
        """The schedule as a scenario file's ``events`` list."""
        return [e.to_dict() for e in self.events]

    @classmethod
    def from_list(cls, data: Any, active_ids: Iterable[str] | None = None,
                  where: str = "events", *, scenario: Scenario | None = None) -> EventSchedule:
        """Parse a scenario file's ``events`` list (``None`` = no events) and, given the hotspots
        active at take-off (and the ``scenario`` at take-off), check it (:meth:`check`)."""
        if data is None:
            data = []
        if not isinstance(data, list):
            raise ScenarioError(f"{where}: expected a list of events, got {type(data).__name__}")
        sched = cls(tuple(Event.from_dict(d, f"{where}[{i}]") for i, d in enumerate(data)))
        if active_ids is not None or scenario is not None:
            sched.check(active_ids if active_ids is not None else scenario.ids, scenario)
        return sched


def default_window_s(scenario: Scenario) -> tuple[float, float]:
    """The default window of event times: [0, sum of tau_n over the hotspots active at take-off].

    Any plan that serves them all takes at least that long, so the events fall during the mission
    whatever the method (about 1.9e4 s at N = 100 with the default parameters (docs/model.md §1)).
    """
    return 0.0, float(np.sum(scenario.service_s))


def fresh_ids(taken: Iterable[str], k: int) -> list[str]:
    """``k`` ids ``new000``, ``new001``, ... that are not in ``taken``."""
    taken = set(taken)
    out: list[str] = []
    j = 0
    while len(out) < k:
        hid = f"new{j:03d}"
        if hid not in taken:
            out.append(hid)
        j += 1
    return out


def generate_events(scenario: Scenario, hmap: HotspotMap, rng: np.random.Generator, *,
                    n_appear: int = 0, n_disappear: int = 0, n_users: int = 0, n_fresh: int = 0,
                    window_s: tuple[float, float] | None = None,
                    params: ScenarioParams | None = None) -> EventSchedule:
    """A random schedule for ``scenario`` (paper Fig. 1: hotspots that appear or disappear).

    ``n_appear`` hotspots of ``hmap`` (the test map) not active in ``scenario`` appear, with users
    drawn as in docs/model.md §1; ``n_fresh`` further hotspots appear that are on no map (ids ``new000``, ...,
    centres uniform in the area shrunk by the user radius, as the maps' are: novel letters for any
    world model; needed when the map has no inactive hotspot left, e.g. N = 100 on the test map);
    ``n_disappear`` active hotspots disappear; ``n_users`` other active hotspots get new users.
    Distinct hotspots are drawn without replacement; every time is uniform over ``window_s``
    (default :func:`default_window_s`).
    """
    p = params or scenario.params
    active = set(scenario.ids)
    idle = [i for i, h in enumerate(hmap.ids) if h not in active]
    check_event_counts((("appear", n_appear, len(idle), "inactive hotspots of the map"),
                        ("fresh", n_fresh, MAX_FRESH, "fresh hotspots allowed (MAX_FRESH)"),
                        ("disappear + users" if n_users else "disappear", n_disappear + n_users,
                         scenario.n, "active hotspots")))
    lo, hi = event_window(scenario, window_s)
    new = np.sort(rng.choice(np.asarray(idle, dtype=np.int64), size=n_appear, replace=False))
    old = rng.choice(scenario.n, size=n_disappear + n_users, replace=False)
    times = rng.uniform(lo, hi, n_appear + n_disappear + n_users)
    events: list[Event] = []
    new_users = draw_users(hmap.centres[new], rng, p, intensity=hmap.intensities(new))
    for k, i in enumerate(new):
        mine = new_users.hotspot == k
        events.append(Event(times[k], APPEAR, hmap.ids[i], hmap.centres[i],
                            new_users.xy[mine], new_users.demand_mbit[mine]))
    changed = old[n_disappear:]
    redrawn = draw_users(scenario.centres[changed], rng, p, intensity=scenario.intensities[changed])
    events += active_events(scenario, old, times[n_appear:], n_disappear, redrawn)
    if n_fresh:
        r = p.user_radius_m
        centres = np.column_stack([rng.uniform(r, p.width_m - r, n_fresh),
                                   rng.uniform(r, p.height_m - r, n_fresh)])
        fresh_times = rng.uniform(lo, hi, n_fresh)
        fresh_users = draw_users(centres, rng, p)
        for k, hid in enumerate(fresh_ids(set(hmap.ids) | active, n_fresh)):
            mine = fresh_users.hotspot == k
            events.append(Event(fresh_times[k], APPEAR, hid, centres[k], fresh_users.xy[mine],
                                fresh_users.demand_mbit[mine]))
    sched = EventSchedule(tuple(events))
    sched.check(scenario.ids)
    return sched


def check_event_counts(counts: Iterable[tuple[str, Any, int | None, str]]) -> None:
    """Each ``(name, k, limit, pool)``: ``k`` an integer >= 0 and, with a ``limit``, at most it (one
    :class:`ScenarioError` naming ``name`` and ``pool`` otherwise)."""
    for name, k, limit, pool in counts:
        check_int(f"{name}:", k, error=ScenarioError, numpy=True)
        if limit is not None and k > limit:
            raise ScenarioError(f"{name}: {k} events asked for but only {limit} {pool}")


def event_window(scenario: Scenario, window_s: tuple[float, float] | None) -> tuple[float, float]:
    """``window_s`` (default :func:`default_window_s`), checked: finite, 0 <= start <= end."""
    lo, hi = window_s if window_s is not None else default_window_s(scenario)
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= hi):
        raise ScenarioError(f"event window: expected 0 <= start <= end, got ({lo!r}, {hi!r})")
    return lo, hi


def active_events(scenario: Scenario, old: np.ndarray, times: np.ndarray, n_disappear: int,
                  redrawn: Users) -> list[Event]:
    """The events of active hotspots (indices ``old``): the first ``n_disappear`` disappear, the rest
    get ``redrawn``'s users (its hotspot k is ``old[n_disappear + k]``), at ``times`` in that order."""
    events = [Event(times[k], DISAPPEAR, scenario.ids[i]) for k, i in enumerate(old[:n_disappear])]
    for k, i in enumerate(old[n_disappear:]):
        mine = redrawn.hotspot == k
        events.append(Event(times[n_disappear + k], USERS, scenario.ids[i], None, redrawn.xy[mine],
                            redrawn.demand_mbit[mine]))
    return events


def generate_events_for(scenario: Scenario, seed: int, *, n_appear: int = 0, n_disappear: int = 0,
                        n_users: int = 0, window_s: tuple[float, float] | None = None,
                        hmap: HotspotMap | None = None) -> EventSchedule:
    """The schedule ``uavai scenario --appear K --disappear J`` stores for scenario seed ``seed``.

    Drawn by :func:`generate_events` with :func:`events_rng` (``seed``): the K appearing hotspots are
    the inactive ones of ``hmap`` (default: the test map) as far as there are any, the rest fresh ones
    (on no map).
    """
    test_map = hmap if hmap is not None else make_maps(scenario.params)[1]
    active = set(scenario.ids)
    idle = sum(h not in active for h in test_map.ids)
    check_int("appear:", n_appear, error=ScenarioError, numpy=True)
    from_map = min(n_appear, idle)
    if n_appear - from_map > MAX_FRESH:
        where = "the test map" if hmap is None else "the map"
        raise ScenarioError(f"appear: {n_appear} hotspots asked for, but {where} has {idle} inactive"
                            f" ones and at most {MAX_FRESH} fresh ones (on no map) are added")
    return generate_events(scenario, test_map, events_rng(seed), n_appear=from_map,
                           n_fresh=n_appear - from_map, n_disappear=n_disappear, n_users=n_users,
                           window_s=window_s)


def busy_events(scenario: Scenario, hmap: HotspotMap, rng: np.random.Generator, *,
                skip: Iterable[str] = ()) -> list[Event]:
    """The busy hours of ``scenario``'s hotspots as users-change events (docs/model.md §1b): for each
    active hotspot that is busy on the map ``hmap`` (:func:`uavai.network.maps.place_busy`), at the
    window's start its users are drawn anew, Poisson(users_mean lambda busy_factor) (lambda: its demand
    intensity), and at its end anew at Poisson(users_mean lambda). Hotspots in ``skip`` (e.g. those
    that disappear during the mission) get none. Users drawn from ``rng``, hotspot by hotspot."""
    p = scenario.params
    if hmap.busy_start is None:
        return []
    where = {h: i for i, h in enumerate(hmap.ids)}
    lam = scenario.intensities
    skip = set(skip)
    out: list[Event] = []
    for k, hid in enumerate(scenario.ids):
        i = where.get(hid)
        if i is None or hid in skip or not np.isfinite(hmap.busy_start[i]):
            continue
        start = float(hmap.busy_start[i])
        centre = scenario.centres[k:k + 1]
        busy = draw_users(centre, rng, p, intensity=np.array([lam[k] * p.busy_factor]))
        calm = draw_users(centre, rng, p, intensity=np.array([lam[k]]))
        out.append(Event(start, USERS, hid, None, busy.xy, busy.demand_mbit))
        out.append(Event(start + p.busy_window_s, USERS, hid, None, calm.xy, calm.demand_mbit))
    return out


def events_rng(seed: int) -> np.random.Generator:
    """The generator of a schedule drawn for scenario seed ``seed``: an independent stream
    (``SeedSequence(seed).spawn``'s second child), so adding events never changes the scenario."""
    return np.random.default_rng(np.random.SeedSequence(seed).spawn(2)[1])


__all__ = ["APPEAR", "DISAPPEAR", "KINDS", "MAX_FRESH", "USERS", "Event", "EventSchedule", "active_events",
           "busy_events", "check_event_counts", "default_window_s", "event_window", "events_rng", "fresh_ids",
           "generate_events", "generate_events_for"]
