"""Scenario files: JSON read and write (docs/model.md §7; format in docs/scenario.md).

A file holds the depot and the active hotspots (``id``, ``x``, ``y``); everything else is optional
and takes a documented default: ``seed`` (of the users drawn for hotspots without explicit users),
``params`` (:class:`~uavai.params.ScenarioParams` keys), ``uav``, ``channel``, per hotspot ``users``
(explicit, as :func:`save_scenario` writes them) or ``n_users``, and ``events`` (reserved for
time-varying missions, kept raw for :mod:`uavai.network.events`); version 2 adds a city's
``buildings`` and ``zones`` (:mod:`uavai.network.city`, docs/city.md).

Loading checks, in order: the file can be read and is UTF-8 JSON (:mod:`uavai.network.scenario_json`);
no NaN or infinite number anywhere; the shipped JSON Schema (``uavai/network/schemas/scenario.schema.json``;
:mod:`uavai.network.scenario_checks`); then, while the document is read here, what the schema cannot
express (parameter ranges, coordinates inside the area, unique ids). The first problem found is raised
as one :class:`~uavai.errors.ScenarioError` line ``<source>: <field path>: <problem>``.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any

import numpy as np

from uavai.errors import ParameterError, ScenarioError
from uavai.fileio import atomic_write
from uavai.network.fleet import Fleet, fleet_from_dict
from uavai.network.scenario import DEPOT_ID, Scenario, Users, draw_users, user_counts
from uavai.network.scenario_checks import (
    AREA_NOTE,
    check_document,
    check_range,
    fail,
    params_section,
    scenario_schema,
    show,
)
from uavai.network.scenario_json import Overflow, parse_json, read_text
from uavai.params import (
    MAX_DEMAND_INTENSITY,
    MAX_DEMAND_MBIT,
    MAX_USERS,
    ChannelParams,
    ScenarioParams,
    UAVParams,
)

#: Version written by :func:`save_scenario` for a scenario without buildings or zones (the open field).
FORMAT_VERSION = 1
#: Version written for a city scenario: version 1 plus ``buildings`` and ``zones`` (docs/city.md).
CITY_FORMAT_VERSION = 2
#: Seed of the users drawn for hotspots without explicit users when the file gives none.
DEFAULT_SEED = 0


# ----------------------------------------------------------------------------------------- reading


def load_scenario_document(path: str | os.PathLike) -> tuple[Scenario, dict[str, Any]]:
    """Read a scenario file; return the scenario and the raw (validated) document.

    The document gives callers the fields the scenario does not hold, e.g. ``events``.

    Raises
    ------
    ScenarioError
        One line naming the file, the field path and the problem, for any unreadable or invalid file.
    """
    text, source = read_text(path)
    try:
        data = parse_json(text, source, exact=False)
        return _scenario(data, source, parsed=True), data
    except Overflow:          # a number too large for a float: parsed again, to name it as written
        data = parse_json(text, source, exact=True)
        return scenario_from_dict(data, source=source), data


def load_scenario(path: str | os.PathLike) -> Scenario:
    """Read a scenario file (see :func:`load_scenario_document`)."""
    return load_scenario_document(path)[0]


def fleet_of(scenario: Scenario, data: dict[str, Any], source: str = "scenario") -> Fleet:
    """The fleet of a loaded document's ``fleet`` section (one UAV at the depot without it)."""
    return fleet_from_dict(data.get("fleet"), scenario.depot, scenario.params.width_m,
                           scenario.params.height_m, source)


def load_fleet_scenario(path: str | os.PathLike, uavs: int | None = None
                        ) -> tuple[Scenario, Fleet, dict[str, Any]]:
    """Read a scenario file with its fleet: ``(scenario, fleet, document)``. ``uavs``, when given,
    overrides the file's number of UAVs (all at the depot; a file with one depot per UAV must agree)."""
    scenario, data = load_scenario_document(path)
    fleet = fleet_of(scenario, data, os.fspath(path))
    if uavs is not None:
        if fleet.k == 1 and "fleet" not in data:
            fleet = Fleet.shared(scenario.depot, uavs)
        else:
            try:
                fleet = fleet.with_uavs(uavs)
            except ScenarioError as exc:
                raise ScenarioError(f"{os.fspath(path)}: {exc}") from None
    return scenario, fleet, data


# -------------------------------------------------------------------------------------- validation
def _read_parameters(data: dict[str, Any], source: str
                     ) -> tuple[np.ndarray, ScenarioParams, UAVParams, ChannelParams]:
    """The depot (inside the area) and the three parameter sections, defaults filled in."""
    depot = data["depot"]
    for axis in "xy":
        given = data.get("params", {}).get(f"depot_{axis}")
        if given is not None and given != depot[axis]:
            raise fail(source, ("params", f"depot_{axis}"),
                        f"{show(given)} disagrees with depot.{axis} = {show(depot[axis])};"
                        " omit it (the depot is given by depot)")
    area = params_section(data, "params", source, {"depot_x": 0.0, "depot_y": 0.0})
    x = check_range(source, ("depot", "x"), depot["x"], 0.0, area.width_m, AREA_NOTE["x"])
    y = check_range(source, ("depot", "y"), depot["y"], 0.0, area.height_m, AREA_NOTE["y"])
    params = params_section(data, "params", source, {"depot_x": x, "depot_y": y})
    return (np.array([x, y]), params, params_section(data, "uav", source, {}),
            params_section(data, "channel", source, {}))


def _read_city(data: dict[str, Any], source: str) -> tuple[tuple[Any, ...], tuple[Any, ...]]:
    """The document's ``buildings`` and ``zones`` (version 2, docs/city.md), each polygon checked by
    :func:`uavai.network.city.polygon_array` (at least 3 vertices, finite, simple) and named by its path."""
    if "buildings" not in data and "zones" not in data:
        return (), ()
    if data.get("version", CITY_FORMAT_VERSION) != CITY_FORMAT_VERSION:
        raise fail(source, ("version",), f"{show(data['version'])} has no buildings or zones; a city file"
                    f" is version {CITY_FORMAT_VERSION} (docs/city.md)")
    from uavai.network.city import MAX_FEATURES, Building, Zone, polygon_array

    count = len(data.get("buildings", ())) + len(data.get("zones", ()))
    if count > MAX_FEATURES:
        raise fail(source, ("buildings",), f"{count:,} buildings and zones; at most {MAX_FEATURES:,} in all"
                    " (docs/limits.md)")

    def where(kind: str, i: int, item: dict[str, Any]) -> str:
        name = f" ({item['id']!r})" if "id" in item else ""
        return f"{source}: {kind}[{i}]{name}"
    buildings = []
    for i, b in enumerate(data.get("buildings", ())):
        footprint = polygon_array(b["footprint"], f"{where('buildings', i, b)}.footprint")
        buildings.append(Building(footprint, float(b["height_m"]), b.get("id")))
    zones = []
    for i, z in enumerate(data.get("zones", ())):
        polygon = polygon_array(z["polygon"], f"{where('zones', i, z)}.polygon")
        ceiling = z.get("ceiling_m")
        zones.append(Zone(polygon, None if ceiling is None else float(ceiling), z.get("id")))
    return tuple(buildings), tuple(zones)


def _read_intensity(hotspots: list[dict[str, Any]], source: str) -> np.ndarray | None:
    """Each hotspot's ``demand_intensity`` (default 1; None when no hotspot gives one)."""
    if not any("demand_intensity" in h for h in hotspots):
        return None
    lam = np.ones(len(hotspots))
    for i, h in enumerate(hotspots):
        if "demand_intensity" in h:
            lam[i] = check_range(source, ("hotspots", i, "demand_intensity"), h["demand_intensity"], 0.0,
                                 MAX_DEMAND_INTENSITY, " (and > 0)")
    return lam


def _read_hotspots(hotspots: list[dict[str, Any]], params: ScenarioParams, source: str
                   ) -> tuple[np.ndarray, dict[int, tuple[np.ndarray, np.ndarray]], dict[int, int]]:
    """Centres (N, 2), explicit users {index: (xy, demand)} and fixed counts {index: n_users}.

    Checked in hotspot order: a unique id, the centre in the area, not both ``users`` and
    ``n_users``, every user's demand in [0, MAX_DEMAND_MBIT], then each user's x and y in the area
    grown by the user radius. The users' checks run once on one array of all of them; when one fails,
    every user is checked one by one in that order, for the first problem's message."""
    centres = np.zeros((len(hotspots), 2))
    sizes = (("x", params.width_m), ("y", params.height_m))
    radius = params.user_radius_m
    users = _all_users(hotspots, params.width_m, params.height_m, radius)
    first_at: dict[str, int] = {}
    explicit: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    fixed_counts: dict[int, int] = {}
    start = 0
    for i, h in enumerate(hotspots):
        if h["id"] in first_at:
            raise fail(source, ("hotspots", i, "id"),
                        f"duplicate id {json.dumps(h['id'])} (first at hotspots[{first_at[h['id']]}])")
        first_at[h["id"]] = i
        for j, (axis, size) in enumerate(sizes):
            centres[i, j] = check_range(source, ("hotspots", i, axis), h[axis], 0.0, size, AREA_NOTE[axis])
        if "users" in h and "n_users" in h:
            raise fail(source, ("hotspots", i), "give users or n_users, not both")
        if "users" in h:
            if users is not None:
                stop = start + len(h["users"])
                explicit[i] = (np.ascontiguousarray(users[start:stop, :2]),
                               np.ascontiguousarray(users[start:stop, 2]))
                start = stop
                continue
            for k, u in enumerate(h["users"]):
                check_range(source, ("hotspots", i, "users", k, "demand_mbit"), u["demand_mbit"], 0.0,
                             MAX_DEMAND_MBIT)
            xy = np.array([[check_range(source, ("hotspots", i, "users", k, axis), u[axis], -radius,
                                         size + radius, " (the area grown by params.user_radius_m)")
                            for axis, size in sizes] for k, u in enumerate(h["users"])]).reshape(-1, 2)
            explicit[i] = (xy, np.array([float(u["demand_mbit"]) for u in h["users"]]))
        elif "n_users" in h:
            fixed_counts[i] = int(h["n_users"])
    return centres, explicit, fixed_counts


def _all_users(hotspots: list[dict[str, Any]], width: float, height: float, radius: float
               ) -> np.ndarray | None:
    """(x, y, demand) of every explicit user of every hotspot, in order, when all of them pass the
    checks of :func:`_read_hotspots` (the same values as ``float`` of each); else None."""
    try:
        arr = np.fromiter((v for h in hotspots for u in h.get("users", ())
                           for v in (u["x"], u["y"], u["demand_mbit"])), dtype=float).reshape(-1, 3)
    except (OverflowError, TypeError, ValueError):
        return None
    x, y, d = arr[:, 0], arr[:, 1], arr[:, 2]
    ok = (((d >= 0.0) & (d <= MAX_DEMAND_MBIT)).all() and ((x >= -radius) & (x <= width + radius)).all()
          and ((y >= -radius) & (y <= height + radius)).all())
    return arr if ok else None


def _assemble_users(centres: np.ndarray, explicit: dict[int, tuple[np.ndarray, np.ndarray]],
                    fixed_counts: dict[int, int], seed: int, params: ScenarioParams,
                    intensity: np.ndarray | None = None) -> Users:
    """Explicit users plus users drawn for the other hotspots (Poisson(users_mean lambda) each, lambda
    the hotspot's ``demand_intensity``), grouped by hotspot (stable)."""
    drawn_idx = np.array([i for i in range(len(centres)) if i not in explicit], dtype=np.int64)
    parts = [(xy, np.full(len(xy), i, dtype=np.int64), demand) for i, (xy, demand) in explicit.items()]
    if len(drawn_idx):
        rng = np.random.default_rng(seed)
        free = np.array([int(i) not in fixed_counts for i in drawn_idx])
        counts = np.array([fixed_counts.get(int(i), 0) for i in drawn_idx], dtype=np.int64)
        lam = None if intensity is None else intensity[drawn_idx[free]]
        counts[free] = user_counts(rng, params.users_mean, int(free.sum()), lam)
        drawn = draw_users(centres[drawn_idx], rng, params, counts=counts)
        parts.append((drawn.xy, drawn_idx[drawn.hotspot], drawn.demand_mbit))
    if not parts:
        return Users.empty()
    hotspot = np.concatenate([p[1] for p in parts])
    order = np.argsort(hotspot, kind="stable")
    return Users(np.concatenate([p[0] for p in parts])[order], hotspot[order],
                 np.concatenate([p[2] for p in parts])[order])


def scenario_from_dict(data: Any, *, source: str = "scenario") -> Scenario:
    """Build a scenario from a parsed document (the file format of docs/scenario.md).

    Users of hotspots without explicit ``users`` are drawn with ``numpy.random.default_rng(seed)``
    (``seed`` from the document, else :data:`DEFAULT_SEED`), in hotspot order, by
    :func:`uavai.network.scenario.draw_users` (``n_users`` fixes K_n; otherwise K_n = max(1, Poisson)).
    The scenario's ``seed`` is that seed, or None when nothing was drawn and the file gives none.

    Raises
    ------
    ScenarioError
        ``<source>: <field path>: <problem>`` for the first problem found.
    """
    return _scenario(data, source)


def _scenario(data: Any, source: str, *, parsed: bool = False) -> Scenario:
    """:func:`scenario_from_dict` (``parsed``: as :func:`_check_document`)."""
    check_document(data, source, parsed=parsed)
    depot, params, uav, channel = _read_parameters(data, source)
    buildings, zones = _read_city(data, source)
    hotspots = data["hotspots"]
    centres, explicit, fixed_counts = _read_hotspots(hotspots, params, source)
    intensity = _read_intensity(hotspots, source)
    free = [i for i in range(len(hotspots)) if i not in explicit and i not in fixed_counts]
    lam_free = float(intensity[free].sum()) if intensity is not None and free else float(len(free))
    expected = (sum(len(xy) for xy, _ in explicit.values()) + sum(fixed_counts.values())
                + max(float(len(free)), lam_free * params.users_mean))
    if expected > MAX_USERS:
        raise fail(source, ("hotspots",), f"about {expected:.0f} users (explicit, n_users and drawn with"
                    f" params.users_mean); at most {MAX_USERS} are allowed")
    seed = int(data.get("seed", DEFAULT_SEED))
    users = _assemble_users(centres, explicit, fixed_counts, seed, params, intensity)
    drew = len(explicit) < len(hotspots)
    fleet_from_dict(data.get("fleet"), depot, params.width_m, params.height_m, source)  # checked here
    try:
        scenario = Scenario(depot=depot, ids=tuple(h["id"] for h in hotspots), centres=centres, users=users,
                            params=params, uav=uav, channel=channel,
                            seed=seed if ("seed" in data or drew) else None, intensity=intensity,
                            buildings=buildings, zones=zones)
        scenario.check_service()
    except (ParameterError, ScenarioError) as exc:
        raise ScenarioError(f"{source}: {exc}") from None
    return scenario


# ----------------------------------------------------------------------------------------- writing


def scenario_to_dict(scenario: Scenario, *, events: list[Any] | None = None,
                     fleet: Fleet | None = None) -> dict[str, Any]:
    """The document :func:`save_scenario` writes: every parameter and every user explicit.

    ``params`` is written without ``depot_x``/``depot_y``: the depot is ``depot``. A city scenario
    (buildings or zones) is written as version 2 with ``buildings`` and ``zones``; any other as version 1,
    as before. Users are listed
    under their hotspot, in their order in ``scenario.users``. ``events`` (a list), when given, is
    stored as it is; ``fleet``, when it is not the default one UAV at the depot, as ``fleet``.
    """
    if DEPOT_ID in scenario.ids:  # pragma: no cover - Scenario itself refuses it
        raise ScenarioError(f"hotspot id {DEPOT_ID!r} is reserved for the depot")
    users = scenario.users
    order = np.argsort(users.hotspot, kind="stable")
    hotspot = users.hotspot[order]
    xy = users.xy[order].tolist()
    demand = users.demand_mbit[order].tolist()
    bounds = np.searchsorted(hotspot, np.arange(scenario.n + 1))
    hotspots = []
    for i, (hid, (x, y)) in enumerate(zip(scenario.ids, scenario.centres.tolist(), strict=True)):
        lo, hi = int(bounds[i]), int(bounds[i + 1])
        entry: dict[str, Any] = {"id": hid, "x": x, "y": y}
        if scenario.intensity is not None:
            entry["demand_intensity"] = float(scenario.intensity[i])
        entry["users"] = [{"x": xy[k][0], "y": xy[k][1], "demand_mbit": demand[k]} for k in range(lo, hi)]
        hotspots.append(entry)
    params = scenario.params.to_dict()
    del params["depot_x"], params["depot_y"]
    city = bool(scenario.buildings or scenario.zones)
    doc: dict[str, Any] = {"version": CITY_FORMAT_VERSION if city else FORMAT_VERSION}
    if scenario.seed is not None:
        doc["seed"] = int(scenario.seed)
    doc["depot"] = {"x": float(scenario.depot[0]), "y": float(scenario.depot[1])}
    doc["params"] = params
    doc["uav"] = scenario.uav.to_dict()
    doc["channel"] = scenario.channel.to_dict()
    if city:
        doc["buildings"] = [b.to_dict() for b in scenario.buildings]
        doc["zones"] = [z.to_dict() for z in scenario.zones]
    doc["hotspots"] = hotspots
    if events is not None:
        doc["events"] = list(events)
    section = fleet.to_dict(scenario.depot) if fleet is not None else None
    if section is not None:
        doc["fleet"] = section
    return doc


def _dumps(doc: dict[str, Any]) -> str:
    """JSON text with one line per top-level field, hotspot, user and event."""
    def one(value: Any) -> str:
        return json.dumps(value, allow_nan=False)

    lines = ["{"]
    keys = list(doc)
    for k, key in enumerate(keys):
        comma = "," if k + 1 < len(keys) else ""
        value = doc[key]
        if key == "hotspots" and value:
            lines.append('  "hotspots": [')
            for i, h in enumerate(value):
                end = "," if i + 1 < len(value) else ""
                head = {kk: vv for kk, vv in h.items() if kk != "users"}
                if not h.get("users"):
                    lines.append(f"    {one(h)}{end}")
                    continue
                lines.append(f"    {one(head)[:-1]}, \"users\": [")
                users = h["users"]
                lines.extend(f"      {one(u)}{',' if j + 1 < len(users) else ''}"
                             for j, u in enumerate(users))
                lines.append(f"    ]}}{end}")
            lines.append(f"  ]{comma}")
        elif key in ("events", "buildings", "zones") and value:
            lines.append(f'  "{key}": [')
            lines.extend(f"    {one(e)}{',' if j + 1 < len(value) else ''}" for j, e in enumerate(value))
            lines.append(f"  ]{comma}")
        else:
            lines.append(f"  {one(key)}: {one(value)}{comma}")
    lines.append("}")
    return "\n".join(lines) + "\n"


def _dumps_scenario(scenario: Scenario, events: list[Any] | None, fleet: Fleet | None = None) -> str:
    """``_dumps(scenario_to_dict(scenario, events=events, fleet=fleet))``, the same bytes, written
    straight from the arrays (10,000 hotspots x 25 users in a fraction of a second instead of seconds):
    ``json.dumps`` writes a finite float as its ``repr``."""
    head = scenario_to_dict(scenario.subset(np.zeros(0, dtype=np.int64)), events=events, fleet=fleet)
    del head["hotspots"]
    trailing = {k: head.pop(k) for k in ("events", "fleet") if k in head}
    lines = _dumps(head).rstrip("\n").split("\n")[:-1]     # without the closing brace
    lines[-1] += ","
    users = scenario.users
    order = np.argsort(users.hotspot, kind="stable")
    bounds = np.searchsorted(users.hotspot[order], np.arange(scenario.n + 1)).tolist()
    ux, uy = users.xy[order, 0].tolist(), users.xy[order, 1].tolist()
    ud = users.demand_mbit[order].tolist()
    if not all(math.isfinite(v) for v in ud) or not np.isfinite(users.xy).all():
        raise ValueError("Out of range float values are not JSON compliant")
    lams = None if scenario.intensity is None else scenario.intensity.tolist()
    body: list[str] = []
    if scenario.n:
        body.append('  "hotspots": [')
        for i, (hid, (x, y)) in enumerate(zip(scenario.ids, scenario.centres.tolist(), strict=True)):
            end = "," if i + 1 < scenario.n else ""
            lo, hi = bounds[i], bounds[i + 1]
            lam = "" if lams is None else f'"demand_intensity": {lams[i]!r}, '
            start = f'    {{"id": {json.dumps(hid)}, "x": {x!r}, "y": {y!r}, {lam}"users": '
            if lo == hi:
                body.append(f"{start}[]}}{end}")
                continue
            body.append(start + "[")
            body.extend([f'      {{"x": {ux[k]!r}, "y": {uy[k]!r}, "demand_mbit": {ud[k]!r}}},'
                         for k in range(lo, hi)])
            body[-1] = body[-1][:-1]
            body.append(f"    ]}}{end}")
        body.append("  ]" + ("," if trailing else ""))
    else:
        body.append('  "hotspots": []' + ("," if trailing else ""))
    if trailing:
        tail = _dumps(trailing).rstrip("\n").split("\n")[1:-1]
        body.extend(tail)
    return "\n".join([*lines, *body, "}"]) + "\n"


def save_scenario(path: str | os.PathLike, scenario: Scenario, *, events: list[Any] | None = None,
                  fleet: Fleet | None = None) -> None:
    """Write ``scenario`` (and ``events`` and ``fleet``, if given) to ``path`` atomically; reloads exactly.

    Raises
    ------
    ScenarioError
        When ``events`` cannot be written as JSON (e.g. it holds NaN) or ``path`` cannot be written.
    """
    try:
        text = _dumps_scenario(scenario, events, fleet)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"{os.fspath(path)}: cannot write as JSON: {exc}") from None
    try:
        with atomic_write(path, "w", encoding="utf-8") as fh:
            fh.write(text)
    except OSError as exc:
        raise ScenarioError(f"{os.fspath(path)}: cannot write: {exc.strerror or exc}") from None


__all__ = [
    "CITY_FORMAT_VERSION",
    "DEFAULT_SEED",
    "FORMAT_VERSION",
    "fleet_of",
    "load_fleet_scenario",
    "load_scenario",
    "load_scenario_document",
    "save_scenario",
    "scenario_from_dict",
    "scenario_schema",
    "scenario_to_dict",
]
