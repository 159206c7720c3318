"""What every fuzz case must satisfy, and the hostile inputs it is built from (docs/limits.md).

A case is a command line (and the files it reads). :func:`run_case` runs it in this process through
``uavai.cli.main`` with a time limit and :func:`problems` names what went wrong, by class:

- ``traceback``: an exception escaped ``main`` (or a line ``Traceback`` on stderr);
- ``hang``: the command ran past the time limit;
- ``warning``: a Python warning was issued, or a stderr line that is neither ``error: ...`` nor one of
  uavai's own documented ``warning: ...`` notes;
- ``exit``: an exit status other than 0 and 2, or exit 2 without exactly one ``error:`` line;
- ``non-finite``: NaN or Infinity in the output;
- ``silent-wrong``: exit 0 with a route that visits a hotspot twice or an unknown one, or whose
  reported distance is not the route's length.

The same functions drive ``benchmarks/adversarial.py`` (the long run, not part of CI).
"""

from __future__ import annotations

import contextlib
import io
import itertools
import json
import math
import os
import re
import signal
import tempfile
import warnings
from dataclasses import dataclass, field
from typing import Any

#: Numbers an attacker or a careless user types (JSON text: NaN and 1e400 can be written).
HOSTILE_NUMBERS = ["0", "-0.0", "-1", "1e-320", "1e-308", "5e-324", "1e308", "-1e308", "1e300", "1e400",
                   "NaN",
                   "Infinity", "-Infinity", "1" + "0" * 400, "123456789012345678901234567890", "2", "0.5",
                   "1e15", "1e-9", "3e8"]
HOSTILE_VALUES = ['"x"', '""', "null", "true", "[]", "{}", '"\\udc00"', '"depot"', '[1, 2]', '{"x": 1}',
                  '[{"x": 1e300, "y": 0}]', '[{"x": 10, "y": 10}, {"x": 1990, "y": 1990}]', "3", "65"]
#: Scenario fields a mutation may set (section, key), besides hotspot and user fields.
PARAM_FIELDS = [("uav", "speed_mps"), ("uav", "altitude_m"),
                ("channel", "carrier_hz"), ("channel", "light_mps"), ("channel", "power_w"),
                ("channel", "rb_hz"), ("channel", "noise_dbm"), ("channel", "path_loss_exp"),
                ("channel", "mu_los_db"), ("channel", "mu_nlos_db"), ("channel", "b1"), ("channel", "b2"),
                ("params", "width_m"), ("params", "height_m"), ("params", "user_radius_m"),
                ("params", "users_mean"), ("params", "requests_mean"), ("params", "request_mbit"),
                ("params", "n_train_hotspots"), ("params", "n_new_hotspots"), ("params", "map_seed"),
                ("depot", "x"), ("depot", "y"), ("", "seed"), ("", "version"),
                ("fleet", "uavs"), ("fleet", "depots")]
TIME_LIMIT_S = 60
_NON_FINITE = re.compile(r"(?<![A-Za-z_])(nan|NaN|inf|Inf|Infinity)(?![A-Za-z_])")


@dataclass
class Outcome:
    code: int | None
    out: str
    err: str
    crashed: str | None = None
    hung: bool = False
    warned: list[str] = field(default_factory=list)
    argv: list[str] | None = None


def _without(text: str, argv: list[str]) -> str:
    """``text`` with the command's own arguments (echoed file names, say "nan") taken out."""
    for arg in sorted(argv, key=len, reverse=True):
        if len(arg) > 1 and not arg.startswith("--"):
            text = text.replace(arg, " ")
    return text


class _Hang(BaseException):
    pass


def _alarm(signum, frame):  # pragma: no cover - only on a hang
    raise _Hang()


def run_case(argv: list[str], time_limit_s: int = TIME_LIMIT_S, cwd: str | os.PathLike | None = None
             ) -> Outcome:
    """Run ``uavai argv`` in this process, in folder ``cwd`` (default: a fresh temporary one, so that a
    relative output name such as ``nan`` lands there); stdout, stderr and every Python warning
    captured."""
    from uavai.cli import main

    if cwd is None:
        with tempfile.TemporaryDirectory(prefix="uavai-fuzz-") as tmp:
            return run_case(argv, time_limit_s, tmp)

    out, err = io.StringIO(), io.StringIO()
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(time_limit_s)
    crashed, hung, code = None, False, None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with contextlib.chdir(cwd), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                code = main(argv)
        except _Hang:
            hung = True
        except BaseException as exc:
            crashed = f"{type(exc).__name__}: {exc}"[:300]
        finally:
            signal.alarm(0)
            signal.signal(signal.SIGALRM, old)
    return Outcome(code, out.getvalue(), err.getvalue(), crashed, hung,
                   [f"{w.category.__name__}: {w.message}" for w in caught], list(argv))


def _strict_json(text: str) -> Any:
    def refuse(name: str) -> Any:
        raise ValueError(f"non-finite {name}")
    return json.loads(text, parse_constant=refuse)


def _route_length(doc: dict, route: list[str], extra: dict[str, tuple[float, float]]) -> float | None:
    pos = {h["id"]: (float(h["x"]), float(h["y"])) for h in doc.get("hotspots", [])}
    pos.update(extra)
    try:
        depot = (float(doc["depot"]["x"]), float(doc["depot"]["y"]))
        pts = [depot, *(pos[h] for h in route), depot]
    except (KeyError, TypeError, ValueError):
        return None
    return sum(math.dist(a, b) for a, b in itertools.pairwise(pts))


def problems(o: Outcome, doc: dict | None = None, as_json: bool = False, mission: bool = False) -> list[str]:
    """The classes of what went wrong in outcome ``o`` (empty: the case is fine)."""
    found = []
    if o.hung:
        return ["hang"]
    if o.crashed or "Traceback" in o.err:
        found.append("traceback")
    lines = [ln for ln in o.err.splitlines() if ln.strip()]
    own_notes = [ln for ln in lines if ln.startswith(("warning: ", "wrote "))]   # its notes, files written
    errors = [ln for ln in lines if ln.startswith("error: ")]
    stray = [ln for ln in lines if ln not in own_notes and ln not in errors]
    if o.warned or stray:
        found.append("warning")
    if o.code not in (0, 2) and not o.crashed:
        found.append("exit")
    if o.code == 2 and len(errors) != 1:
        found.append("exit")
    if o.code == 0 and errors:
        found.append("exit")
    if _NON_FINITE.search(o.out if o.argv is None else _without(o.out, o.argv)):
        found.append("non-finite")
    if o.code == 0 and as_json:
        try:
            data = _strict_json(o.out)
        except ValueError:
            return sorted(set([*found, "non-finite"]))
        found.extend(_route_problems(data, doc, mission))
    return sorted(set(found))


def _route_problems(data: Any, doc: dict | None, mission: bool) -> list[str]:
    if not isinstance(data, dict):
        return ["silent-wrong"]
    if mission:
        if doc is None or doc.get("events"):
            return []                   # with events a hotspot may be served once per life
        route = [v.get("hotspot") for v in data.get("visits", []) if isinstance(v, dict)]
        data = {**data, "route": route, "skipped": [h.get("id") for h in doc.get("hotspots", [])
                                                    if isinstance(h, dict) and h.get("id") not in route],
                "n_hotspots": len(doc.get("hotspots", []))}
    if isinstance(data.get("uavs"), list):            # a fleet: each UAV's route from its own depot
        return _fleet_problems(data, doc)
    route = data.get("route")
    if not isinstance(route, list) or len(set(route)) != len(route):
        return ["silent-wrong"]
    if doc is not None:
        ids = {h.get("id") for h in doc.get("hotspots", []) if isinstance(h, dict)}
        if not set(route) <= ids or set(data.get("skipped", [])) | set(route) != ids:
            return ["silent-wrong"]
        length = _route_length(doc, route, {})
        reported = data.get("distance_m")
        if length is None or not isinstance(reported, int | float) or not math.isclose(
                reported, length, rel_tol=1e-9, abs_tol=1e-6):
            return ["silent-wrong"]
        if data.get("n_hotspots") != len(ids):
            return ["silent-wrong"]
    return []


def _fleet_problems(data: dict, doc: dict | None) -> list[str]:
    uavs = data["uavs"]
    routes = [u.get("route") for u in uavs if isinstance(u, dict)]
    if len(routes) != len(uavs) or not all(isinstance(r, list) for r in routes):
        return ["silent-wrong"]
    flat = [h for r in routes for h in r]
    if len(set(flat)) != len(flat):
        return ["silent-wrong"]
    if doc is None:
        return []
    ids = {h.get("id") for h in doc.get("hotspots", []) if isinstance(h, dict)}
    if not set(flat) <= ids or set(data.get("skipped", [])) | set(flat) != ids:
        return ["silent-wrong"]
    total = 0.0
    for u, r in zip(uavs, routes, strict=True):
        depot = u.get("depot", {})
        length = _route_length({**doc, "depot": depot}, r, {})
        reported = u.get("distance_m", math.nan)
        if length is None or not math.isclose(reported, length, rel_tol=1e-9, abs_tol=1e-6):
            return ["silent-wrong"]
        total += length
    if not math.isclose(data.get("distance_m", math.nan), total, rel_tol=1e-9, abs_tol=1e-6):
        return ["silent-wrong"]
    return []


# ----------------------------------------------------------------------------- scenario documents

def base_document(n: int = 4, seed: int = 3) -> dict:
    """A small valid scenario document with explicit users (and no events)."""
    from uavai.network.scenario import random_scenario
    from uavai.network.scenario_io import scenario_to_dict

    return scenario_to_dict(random_scenario(n, seed=seed))


def apply(doc: dict, mutation: tuple) -> dict:
    """Apply one mutation ``(kind, *args)`` in place (values are JSON text); returns ``doc``."""
    kind = mutation[0]
    if kind == "param":
        _, section, key, value = mutation
        if not section or not isinstance(doc.get(section, {}), dict):
            target = doc
        else:
            target = doc.setdefault(section, {})
        target[key] = _Raw(value)
    elif kind == "hotspot":
        _, i, key, value = mutation
        hs = doc.get("hotspots")
        if isinstance(hs, list) and hs:
            h = hs[i % len(hs)]
            if isinstance(h, dict):
                h[key] = _Raw(value)
    elif kind == "user":
        _, i, k, key, value = mutation
        hs = doc.get("hotspots")
        if isinstance(hs, list) and hs and isinstance(hs[i % len(hs)], dict):
            users = hs[i % len(hs)].get("users")
            if isinstance(users, list) and users and isinstance(users[k % len(users)], dict):
                users[k % len(users)][key] = _Raw(value)
    elif kind == "drop":
        _, path = mutation
        doc.pop(path, None)
    elif kind == "duplicate":
        hs = doc.get("hotspots")
        if isinstance(hs, list) and hs:
            hs.append(json.loads(json.dumps(hs[0], default=_raw_default)))
    elif kind == "event":
        _, event_kind, hid, fields = mutation
        ev = {"time_s": _Raw("1.0"), "kind": event_kind, "id": hid}
        if event_kind != "disappear":
            ev["users"] = [{"x": 10.0, "y": 10.0, "demand_mbit": 100.0}]
        if event_kind == "appear":
            ev["x"], ev["y"] = 500.0, 500.0
        for key, value in fields:
            if key in ("x", "y", "demand_mbit") and "users" in ev:
                ev["users"][0][key] = _Raw(value)
            else:
                ev[key if key != "cx" else "x"] = _Raw(value)
        doc.setdefault("events", []) if isinstance(doc.get("events", []), list) else None
        if isinstance(doc.get("events"), list):
            doc["events"].append(ev)
    elif kind == "hotspots":
        _, k = mutation
        doc["hotspots"] = doc.get("hotspots", [])[:k] if isinstance(doc.get("hotspots"), list) else []
    return doc


class _Raw:
    """A JSON value given as its text (so that NaN, 1e400 and huge integers survive)."""

    def __init__(self, text: str) -> None:
        self.text = text


def _raw_default(value: Any) -> Any:
    if isinstance(value, _Raw):
        return json.loads(value.text, parse_constant=lambda c: c) if value.text not in ("NaN", "Infinity",
                                                                                         "-Infinity") else 0
    raise TypeError


def dumps(doc: Any) -> str:
    """JSON text of ``doc`` with every raw value written as given."""
    if isinstance(doc, _Raw):
        return doc.text
    if isinstance(doc, dict):
        return "{" + ", ".join(f"{json.dumps(k)}: {dumps(v)}" for k, v in doc.items()) + "}"
    if isinstance(doc, list):
        return "[" + ", ".join(dumps(v) for v in doc) + "]"
    return json.dumps(doc)


def plain(doc: Any) -> Any:
    """``doc`` as parsed back from :func:`dumps` (for the route checks), or None if it is not JSON."""
    try:
        return json.loads(dumps(doc))
    except (ValueError, RecursionError):
        return None
