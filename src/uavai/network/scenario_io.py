"""Scenario files: JSON read and write (docs/model.md §7; format in docs/scenario.md).

A file holds the depot and the active hotspots (``id``, ``x``, ``y``); everything else is optional
and takes a documented default: ``seed`` (of the users drawn for hotspots without explicit users),
``params`` (:class:`~uavai.params.ScenarioParams` keys), ``uav``, ``channel``, per hotspot ``users``
(explicit, as :func:`save_scenario` writes them) or ``n_users``, and ``events`` (reserved for
time-varying missions, kept raw for :mod:`uavai.network.events`).

Loading checks, in order: the file can be read and is UTF-8 JSON; no NaN or infinite number anywhere;
the shipped JSON Schema (``uavai/network/schemas/scenario.schema.json``); then what the schema cannot express
(parameter ranges, coordinates inside the area, unique ids). The first problem found is raised as one
:class:`~uavai.errors.ScenarioError` line ``<source>: <field path>: <problem>``.
"""

from __future__ import annotations

import json
import math
import os
import sys
from collections.abc import Iterator, Mapping
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from uavai.errors import ParameterError, ScenarioError
from uavai.fileio import atomic_write
from uavai.network.fleet import Fleet, fleet_from_dict
from uavai.network.scenario import DEPOT_ID, Scenario, Users, draw_users
from uavai.params import (
    MAX_DEMAND_MBIT,
    MAX_EVENTS,
    MAX_HOTSPOTS,
    MAX_USERS,
    MAX_USERS_PER_HOTSPOT,
    ChannelParams,
    ScenarioParams,
    UAVParams,
    is_finite_number,
)

#: Version written by :func:`save_scenario` (the only one there is).
FORMAT_VERSION = 1
#: Seed of the users drawn for hotspots without explicit users when the file gives none.
DEFAULT_SEED = 0

#: Largest scenario file read (bytes); a 100,000-hotspot file with 25 users each is about 180 MB.
MAX_FILE_BYTES = 512 * 2**20

_PARAM_SECTIONS: dict[str, type] = {"params": ScenarioParams, "uav": UAVParams, "channel": ChannelParams}


# ----------------------------------------------------------------------------------------- reading


class _NonFinite:
    """Stands for a NaN or infinite number met while parsing, so that its field can be named."""

    def __init__(self, text: str) -> None:
        self.text = text

    def __repr__(self) -> str:
        return self.text


def _parse_float(text: str) -> float | _NonFinite:
    value = float(text)
    return value if math.isfinite(value) else _NonFinite(f"{text} (overflows to infinity)")


def _parse_int(text: str) -> int | _NonFinite:
    """An integer, or a stand-in when it has more digits than Python converts (4300 by default)."""
    try:
        return int(text)
    except ValueError:
        digits = len(text.lstrip("-"))
        return _NonFinite(f"{text[:12]}... ({digits} digits, overflows to infinity)")


class _DuplicateKey(Exception):
    pass


def _no_duplicate_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKey(key)
        out[key] = value
    return out


class _Overflow(Exception):
    """A number of a document parsed without the exact hooks overflowed a float (or Python's int
    conversion): the document is parsed again with them, so that the message shows it as written."""


def _read_text(path: str | os.PathLike) -> tuple[str, str]:
    """The text of ``path`` (UTF-8, at most :data:`MAX_FILE_BYTES`) and the source name of messages."""
    source = os.fspath(path)
    if not source:
        raise ScenarioError("scenario file: expected a file name, got ''")
    try:
        with Path(path).open("rb") as fh:   # at most one byte past the limit (a device never ends)
            raw = fh.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise ScenarioError(f"{source}: no such file") from None
    except IsADirectoryError:
        raise ScenarioError(f"{source}: is a directory, expected a scenario file") from None
    except PermissionError:
        raise ScenarioError(f"{source}: cannot read: permission denied") from None
    except OSError as exc:
        raise ScenarioError(f"{source}: cannot read: {exc.strerror or exc}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise ScenarioError(f"{source}: larger than {MAX_FILE_BYTES // 2**20} MiB, the largest scenario"
                            " file read (docs/limits.md)")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            f"{source}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start})") from None
    if not text.strip():
        raise ScenarioError(f"{source}: empty file, expected a JSON object")
    return text, source


def _parse(text: str, source: str, *, exact: bool) -> Any:
    """The JSON of ``text``. NaN and infinities become :class:`_NonFinite` stand-ins; with ``exact``,
    so does every number that overflows a float, with its text (each number through a Python hook);
    without it numbers are parsed by the C parser alone (a third less time for a big file), and one
    that overflows Python's int conversion raises :class:`_Overflow`."""
    hooks: dict[str, Any] = {"parse_float": _parse_float, "parse_int": _parse_int} if exact else {}
    try:
        return json.loads(text, parse_constant=_NonFinite, object_pairs_hook=_no_duplicate_keys, **hooks)
    except json.JSONDecodeError as exc:
        raise ScenarioError(
            f"{source}: not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}") from None
    except _DuplicateKey as exc:
        raise ScenarioError(f"{source}: duplicate key {json.dumps(exc.args[0])} in a JSON object") from None
    except RecursionError:
        raise ScenarioError(f"{source}: JSON nested too deeply") from None
    except ValueError:         # an integer of more digits than Python converts (exact: a stand-in)
        raise _Overflow from None


def load_scenario_document(path: str | os.PathLike) -> tuple[Scenario, dict[str, Any]]:
    """Read a scenario file; return the scenario and the raw (validated) document.

    The document gives callers the fields the scenario does not hold, e.g. ``events``.

    Raises
    ------
    ScenarioError
        One line naming the file, the field path and the problem, for any unreadable or invalid file.
    """
    text, source = _read_text(path)
    try:
        data = _parse(text, source, exact=False)
        return _scenario(data, source, parsed=True), data
    except _Overflow:          # a number too large for a float: parsed again, to name it as written
        data = _parse(text, source, exact=True)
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


def _field(path: Any) -> str:
    """``hotspots[3].x`` from a path of keys and indices."""
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _fail(source: str, path: Any, message: str) -> ScenarioError:
    where = _field(path)
    return ScenarioError(f"{source}: {where}: {message}" if where else f"{source}: {message}")


def _show(value: Any) -> str:
    """A value as the file spells it, shortened."""
    if isinstance(value, _NonFinite):
        return value.text
    if isinstance(value, float) and not math.isfinite(value):
        return "NaN" if math.isnan(value) else ("Infinity" if value > 0 else "-Infinity")
    if isinstance(value, dict):
        return "an object"
    if isinstance(value, list | tuple):
        return "a list"
    try:
        text = json.dumps(value)
    except (TypeError, ValueError):
        text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


#: Which scenario-file field sets the area's extent along each axis (named in out-of-area errors).
_AREA_NOTE = {"x": " (the area's width, params.width_m)", "y": " (the area's height, params.height_m)"}


def _area(data: Any) -> tuple[float, float, float]:
    """Width, height and user radius as the document gives them (defaults where it does not)."""
    defaults = ScenarioParams()
    params = data.get("params") if isinstance(data, dict) else None
    out = []
    for name in ("width_m", "height_m", "user_radius_m"):
        value = params.get(name) if isinstance(params, dict) else None
        out.append(float(value) if is_finite_number(value) else float(getattr(defaults, name)))
    return out[0], out[1], out[2]


def _coordinate_range(path: tuple, area: tuple[float, float, float]) -> tuple[float, float] | None:
    """The allowed range of a depot, hotspot or user coordinate at ``path``, else None."""
    width, height, radius = area
    if not path or path[-1] not in ("x", "y"):
        return None
    size = width if path[-1] == "x" else height
    if len(path) == 2 and path[0] == "depot":
        return 0.0, size
    if len(path) == 3 and path[0] == "hotspots":
        return 0.0, size
    if len(path) == 5 and path[0] == "hotspots" and path[2] == "users":
        return -radius, size + radius
    return None


def _range_words(path: tuple, area: tuple[float, float, float]) -> str | None:
    """'a number in [lo, hi] (which field sets that range)' for a coordinate at ``path``, else None."""
    rng = _coordinate_range(path, area)
    if rng is None:
        return None
    note = _AREA_NOTE[path[-1]]
    if len(path) == 5:
        note = note[:-1] + ", widened by params.user_radius_m)"
    return f"a number in [{rng[0]:g}, {rng[1]:g}]{note}"


def _overflows(value: Any) -> bool:
    """A NaN or infinite float, or an integer too large for a float (what :func:`_find_non_finite`
    reports besides the parser's stand-ins)."""
    if isinstance(value, float):
        return not math.isfinite(value)
    return isinstance(value, int) and abs(value) > sys.float_info.max


def _find_non_finite(value: Any, path: tuple = ()) -> Iterator[tuple[tuple, Any]]:
    """Every NaN or infinite number (or integer too large for a float) in the document, in order."""
    if isinstance(value, _NonFinite) or _overflows(value):
        yield path, value
    elif isinstance(value, dict):
        for key, item in value.items():
            yield from _find_non_finite(item, (*path, key))
    elif isinstance(value, list | tuple):
        for i, item in enumerate(value):
            yield from _find_non_finite(item, (*path, i))


def scenario_schema() -> dict[str, Any]:
    """The JSON Schema shipped in the package (``network/schemas/scenario.schema.json``), a fresh copy."""
    from importlib.resources import files

    text = files("uavai.network").joinpath("schemas", "scenario.schema.json").read_text(encoding="utf-8")
    return json.loads(text)


@cache
def _validator() -> Any:
    import jsonschema

    schema = scenario_schema()
    cls = jsonschema.validators.validator_for(schema)
    cls.check_schema(schema)
    return cls(schema)


_JSON_SCALARS = (str, int, float, bool, type(None))


def _json_native(value: Any) -> bool:
    """True when ``value`` holds only what JSON text parses to (dicts with string keys, lists, strings,
    ints, floats, booleans, None), exactly those types."""
    kind = type(value)
    if kind is dict:
        return all(type(k) is str and _json_native(v) for k, v in value.items())
    if kind is list:
        return all(_json_native(v) for v in value)
    return kind in _JSON_SCALARS


def _fast_valid(view: Any) -> bool:
    """True when ``view`` satisfies the schema, by the code fastjsonschema generated from it
    (``uavai.network._scenario_check``): 2 ms, where importing jsonschema and checking take 80 ms of a
    CLI call. False for anything else, which jsonschema then checks and describes; documents with
    types JSON text cannot hold (a tuple, a numpy scalar) always go to jsonschema."""
    if not _json_native(view):
        return False
    from fastjsonschema import JsonSchemaException

    from uavai.network._scenario_check import validate

    try:
        validate(view)
    except JsonSchemaException:
        return False
    return True


def _finite_number(v: Any) -> bool:
    """A number of the schema (int or float, not bool) that :func:`_find_non_finite` does not report."""
    return isinstance(v, int | float) and not isinstance(v, bool) and not _overflows(v)


def _plain_user(user: Any) -> bool:
    """True when ``user`` satisfies the schema's ``$defs/user`` (a fast, exact re-statement of it)
    and its three numbers are finite floats (so that neither the schema nor the scans for non-finite
    numbers and invalid text need to see it)."""
    if type(user) is not dict or len(user) != 3:
        return False
    x, y, d = user.get("x"), user.get("y"), user.get("demand_mbit")
    if type(x) is float and type(y) is float and type(d) is float:      # the common case, inlined
        return x - x == 0.0 and y - y == 0.0 and d - d == 0.0 and d >= 0.0
    return _finite_number(x) and _finite_number(y) and _finite_number(d) and d >= 0


def _schema_view(data: Any) -> Any:
    """``data`` with the user lists that are plainly valid (:func:`_plain_user`) left out, for a fast
    schema check and fast scans for non-finite numbers and invalid text.

    jsonschema takes about 40 us per object; a 100-hotspot file holds 2500 users. Lists with any
    user that is not plainly valid stay in, so the schema still reports the problem. The lists left
    out hold no string and no non-finite number, so each scan finds in the view the first problem it
    would find in ``data``, at the same path.
    """
    if not (isinstance(data, dict) and isinstance(data.get("hotspots"), list)):
        return data
    hotspots = []
    for h in data["hotspots"]:
        users = h.get("users") if isinstance(h, dict) else None
        if isinstance(users, list) and users and all(_plain_user(u) for u in users):
            h = {**h, "users": []}
        hotspots.append(h)
    return {**data, "hotspots": hotspots}


_TYPE_WORDS = {"number": "a number", "integer": "an integer", "string": "a string",
               "object": "an object", "array": "a list", "boolean": "true or false"}


def _schema_message(error: Any, area: tuple[float, float, float]) -> str:
    """One readable line for a jsonschema error."""
    kind, expected, got = error.validator, error.validator_value, error.instance
    if kind == "type":
        words = " or ".join(_TYPE_WORDS.get(t, t) for t in np.atleast_1d(expected))
        words = _range_words(tuple(error.absolute_path), area) or words
        return f"expected {words}, got {_show(got)}"
    if kind == "required":
        missing = [k for k in expected if k not in got]
        return f"missing key {', '.join(json.dumps(k) for k in missing)}"
    if kind == "additionalProperties":
        allowed = sorted(error.schema.get("properties", {}))
        extra = sorted(k for k in got if k not in allowed)
        return (f"unknown key {', '.join(json.dumps(k) for k in extra)};"
                f" expected some of {', '.join(allowed)}")
    if kind in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"):
        op = {"minimum": ">=", "maximum": "<=", "exclusiveMinimum": ">", "exclusiveMaximum": "<"}[kind]
        word = "an integer" if error.schema.get("type") == "integer" else "a number"
        return f"expected {word} {op} {expected:g}, got {_show(got)}"
    if kind == "minLength":
        return f"expected a non-empty string, got {_show(got)}"
    if kind == "minItems":
        return f"expected at least {expected} item(s), got none"
    if kind == "maxItems":
        return f"expected at most {expected} item(s), got {len(got)}"
    if kind == "const":
        return f"expected {_show(expected)}, got {_show(got)}"
    if kind == "enum":
        return f"expected one of {', '.join(str(v) for v in expected)}, got {_show(got)}"
    if kind == "not" and error.absolute_path and error.absolute_path[-1] == "id":
        return f"{_show(got)} is reserved for the depot"
    return error.message  # pragma: no cover - every keyword of the shipped schema is handled above


def _params_section(data: dict[str, Any], key: str, source: str, overrides: Mapping[str, Any]) -> Any:
    cls = _PARAM_SECTIONS[key]
    values = {**data.get(key, {}), **overrides}
    try:
        return cls.from_dict(values)
    except ParameterError as exc:
        text = str(exc)
        owner = f"{cls.__name__}."
        if text.startswith(owner):
            raise ScenarioError(f"{source}: {key}.{text[len(owner):]}") from None
        raise ScenarioError(f"{source}: {key}: {text}") from None


def _check_range(source: str, path: tuple, value: Any, lo: float, hi: float, note: str = "") -> float:
    """``value`` as a float, if it lies in [lo, hi]."""
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not lo <= number <= hi:
        raise _fail(source, path, f"expected a number in [{lo:g}, {hi:g}]{note}, got {_show(value)}")
    return number


def _check_sizes(data: Any, source: str) -> None:
    """The size limits of docs/limits.md (hotspots, users, events), before any other work."""
    if not isinstance(data, dict):
        return
    hotspots, events = data.get("hotspots"), data.get("events")
    if isinstance(hotspots, list) and len(hotspots) > MAX_HOTSPOTS:
        raise _fail(source, ("hotspots",), f"{len(hotspots)} hotspots; at most {MAX_HOTSPOTS} are allowed")
    if isinstance(events, list) and len(events) > MAX_EVENTS:
        raise _fail(source, ("events",), f"{len(events)} events; at most {MAX_EVENTS} are allowed")
    total = 0
    for i, h in enumerate(hotspots if isinstance(hotspots, list) else ()):
        users = h.get("users") if isinstance(h, dict) else None
        if isinstance(users, list):
            if len(users) > MAX_USERS_PER_HOTSPOT:
                raise _fail(source, ("hotspots", i, "users"),
                            f"{len(users)} users; at most {MAX_USERS_PER_HOTSPOT} per hotspot are allowed")
            total += len(users)
        if total > MAX_USERS:
            raise _fail(source, ("hotspots", i), f"more than {MAX_USERS} users in the scenario, the most"
                        " allowed")
    for i, e in enumerate(events if isinstance(events, list) else ()):
        users = e.get("users") if isinstance(e, dict) else None
        if isinstance(users, list) and len(users) > MAX_USERS_PER_HOTSPOT:
            raise _fail(source, ("events", i, "users"),
                        f"{len(users)} users; at most {MAX_USERS_PER_HOTSPOT} per hotspot are allowed")


def _check_text(value: Any, path: tuple = ()) -> Iterator[tuple[tuple, str]]:
    """Every string (key or value) of the document that is not valid Unicode (a lone surrogate)."""
    if isinstance(value, str):
        try:
            value.encode("utf-8")
        except UnicodeEncodeError:
            yield path, value
    elif isinstance(value, dict):
        for key, item in value.items():
            yield from _check_text(key, path)
            yield from _check_text(item, (*path, key))
    elif isinstance(value, list):
        for i, item in enumerate(value):
            if isinstance(item, str | dict | list):
                yield from _check_text(item, (*path, i))


def _check_document(data: Any, source: str, *, parsed: bool = False) -> None:
    """Steps 3 and 4 of the validation: sizes, no non-finite number or invalid text anywhere, then
    the JSON Schema. ``parsed``: ``data`` was parsed without the exact number hooks (:func:`_parse`),
    so a number that overflowed is an infinite float: :class:`_Overflow` is raised for it."""
    _check_sizes(data, source)
    view = _schema_view(data)
    for path, text in _check_text(view):
        raise _fail(source, path, f"{ascii(text)[:40]} is not valid Unicode text (a lone surrogate)")
    area = _area(data)
    for path, value in _find_non_finite(view):
        if parsed and not isinstance(value, _NonFinite):
            raise _Overflow
        words = _range_words(path, area) or "a finite number"
        raise _fail(source, path, f"expected {words}, got {_show(value)}")

    if _fast_valid(view):
        return
    import jsonschema.exceptions

    error = jsonschema.exceptions.best_match(_validator().iter_errors(view))
    if error is not None:
        raise _fail(source, tuple(error.absolute_path), _schema_message(error, area))


def _read_parameters(data: dict[str, Any], source: str
                     ) -> tuple[np.ndarray, ScenarioParams, UAVParams, ChannelParams]:
    """The depot (inside the area) and the three parameter sections, defaults filled in."""
    depot = data["depot"]
    for axis in "xy":
        given = data.get("params", {}).get(f"depot_{axis}")
        if given is not None and given != depot[axis]:
            raise _fail(source, ("params", f"depot_{axis}"),
                        f"{_show(given)} disagrees with depot.{axis} = {_show(depot[axis])};"
                        " omit it (the depot is given by depot)")
    area = _params_section(data, "params", source, {"depot_x": 0.0, "depot_y": 0.0})
    x = _check_range(source, ("depot", "x"), depot["x"], 0.0, area.width_m, _AREA_NOTE["x"])
    y = _check_range(source, ("depot", "y"), depot["y"], 0.0, area.height_m, _AREA_NOTE["y"])
    params = _params_section(data, "params", source, {"depot_x": x, "depot_y": y})
    return (np.array([x, y]), params, _params_section(data, "uav", source, {}),
            _params_section(data, "channel", source, {}))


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
            raise _fail(source, ("hotspots", i, "id"),
                        f"duplicate id {json.dumps(h['id'])} (first at hotspots[{first_at[h['id']]}])")
        first_at[h["id"]] = i
        for j, (axis, size) in enumerate(sizes):
            centres[i, j] = _check_range(source, ("hotspots", i, axis), h[axis], 0.0, size, _AREA_NOTE[axis])
        if "users" in h and "n_users" in h:
            raise _fail(source, ("hotspots", i), "give users or n_users, not both")
        if "users" in h:
            if users is not None:
                stop = start + len(h["users"])
                explicit[i] = (np.ascontiguousarray(users[start:stop, :2]),
                               np.ascontiguousarray(users[start:stop, 2]))
                start = stop
                continue
            for k, u in enumerate(h["users"]):
                _check_range(source, ("hotspots", i, "users", k, "demand_mbit"), u["demand_mbit"], 0.0,
                             MAX_DEMAND_MBIT)
            xy = np.array([[_check_range(source, ("hotspots", i, "users", k, axis), u[axis], -radius,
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
                    fixed_counts: dict[int, int], seed: int, params: ScenarioParams) -> Users:
    """Explicit users plus users drawn for the other hotspots, grouped by hotspot (stable)."""
    drawn_idx = np.array([i for i in range(len(centres)) if i not in explicit], dtype=np.int64)
    parts = [(xy, np.full(len(xy), i, dtype=np.int64), demand) for i, (xy, demand) in explicit.items()]
    if len(drawn_idx):
        rng = np.random.default_rng(seed)
        free = np.array([int(i) not in fixed_counts for i in drawn_idx])
        counts = np.array([fixed_counts.get(int(i), 0) for i in drawn_idx], dtype=np.int64)
        counts[free] = np.maximum(1, rng.poisson(params.users_mean, int(free.sum())))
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
    _check_document(data, source, parsed=parsed)
    depot, params, uav, channel = _read_parameters(data, source)
    hotspots = data["hotspots"]
    centres, explicit, fixed_counts = _read_hotspots(hotspots, params, source)
    n_free = len(hotspots) - len(explicit) - len(fixed_counts)
    expected = (sum(len(xy) for xy, _ in explicit.values()) + sum(fixed_counts.values())
                + n_free * max(1.0, params.users_mean))
    if expected > MAX_USERS:
        raise _fail(source, ("hotspots",), f"about {expected:.0f} users (explicit, n_users and drawn with"
                    f" params.users_mean); at most {MAX_USERS} are allowed")
    seed = int(data.get("seed", DEFAULT_SEED))
    users = _assemble_users(centres, explicit, fixed_counts, seed, params)
    drew = len(explicit) < len(hotspots)
    fleet_from_dict(data.get("fleet"), depot, params.width_m, params.height_m, source)  # checked here
    try:
        scenario = Scenario(depot=depot, ids=tuple(h["id"] for h in hotspots), centres=centres, users=users,
                            params=params, uav=uav, channel=channel,
                            seed=seed if ("seed" in data or drew) else None)
        scenario.check_service()
    except (ParameterError, ScenarioError) as exc:
        raise ScenarioError(f"{source}: {exc}") from None
    return scenario


# ----------------------------------------------------------------------------------------- writing


def scenario_to_dict(scenario: Scenario, *, events: list[Any] | None = None,
                     fleet: Fleet | None = None) -> dict[str, Any]:
    """The document :func:`save_scenario` writes: every parameter and every user explicit.

    ``params`` is written without ``depot_x``/``depot_y``: the depot is ``depot``. Users are listed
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
        hotspots.append({
            "id": hid, "x": x, "y": y,
            "users": [{"x": xy[k][0], "y": xy[k][1], "demand_mbit": demand[k]} for k in range(lo, hi)],
        })
    params = scenario.params.to_dict()
    del params["depot_x"], params["depot_y"]
    doc: dict[str, Any] = {"version": FORMAT_VERSION}
    if scenario.seed is not None:
        doc["seed"] = int(scenario.seed)
    doc["depot"] = {"x": float(scenario.depot[0]), "y": float(scenario.depot[1])}
    doc["params"] = params
    doc["uav"] = scenario.uav.to_dict()
    doc["channel"] = scenario.channel.to_dict()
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
        elif key == "events" and value:
            lines.append('  "events": [')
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
    body: list[str] = []
    if scenario.n:
        body.append('  "hotspots": [')
        for i, (hid, (x, y)) in enumerate(zip(scenario.ids, scenario.centres.tolist(), strict=True)):
            end = "," if i + 1 < scenario.n else ""
            lo, hi = bounds[i], bounds[i + 1]
            start = f'    {{"id": {json.dumps(hid)}, "x": {x!r}, "y": {y!r}, "users": '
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
