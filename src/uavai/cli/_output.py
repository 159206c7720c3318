"""Route results for the commands that print one (``solve``, ``plan``, ``mission``): docs/model.md §7 keys.

:func:`route_result` turns a route into a plain dict of JSON types; :func:`print_result` prints it as
exactly one JSON object on stdout (``--json``) or as a short readable summary.
"""

from __future__ import annotations

import json
import textwrap
from typing import TYPE_CHECKING, Any

import click

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

    from uavai.network.scenario import Scenario
    from uavai.routing import Problem

#: The type of every ``--seed`` option: [0, 2^63 - 1] (``uavai.params.MAX_SEED``; kept here so that the
#: CLI imports no numpy at start-up; tested equal).
SEED = click.IntRange(0, 2**63 - 1)

#: Keys every route result has (docs/model.md §7), in the order they are printed.
RESULT_KEYS = ("route", "skipped", "distance_m", "completion_time_s", "sum_rate_mbps", "objective",
               "plan_time_ms", "kernels", "n_hotspots", "energy_j")


def _plain(value: Any) -> Any:
    """``value`` with numpy scalars and arrays turned into JSON types."""
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def route_result(scenario: Scenario, problem: Problem, route: np.ndarray | list[int],
                 plan_time_s: float, **extra: Any) -> dict[str, Any]:
    """The result of a planned route: ids in visit order (depot excluded), the skipped ids (in
    scenario order), distance (m), completion time (s), total sum-rate (Mbit/s), eq. 2 objective,
    planning time (ms), the number of hotspots, then ``extra`` (e.g. ``solver=`` or ``method=``).

    The route is checked by :func:`uavai.routing.problem.validate_route` (through ``route_metrics``).
    """
    from uavai.routing import route_metrics, validate_route

    r = validate_route(route, problem.n, problem.required)
    metrics = route_metrics(problem, r)
    visited = set(r.tolist())
    result: dict[str, Any] = {
        "route": [scenario.ids[i] for i in r.tolist()],
        "skipped": [h for i, h in enumerate(scenario.ids) if i not in visited],
        "distance_m": float(metrics.distance_m),
        "completion_time_s": float(metrics.completion_time_s),
        "sum_rate_mbps": float(metrics.sum_rate_mbps),
        "objective": float(metrics.objective),
        "plan_time_ms": float(plan_time_s) * 1e3,
        "kernels": kernel_mode(),
        "n_hotspots": int(scenario.n),
        "energy_j": None if metrics.energy_j is None else float(metrics.energy_j),
    }
    result.update({k: _plain(v) for k, v in extra.items()})
    return result


#: Ids shown at each end of a route summarised by ``--quiet``.
QUIET_ENDS = 3


def _ids(ids: list[str], quiet: bool) -> list[str]:
    """``ids``, or with ``quiet`` its first and last :data:`QUIET_ENDS` around ``... (K more) ...``."""
    if not quiet or len(ids) <= 2 * QUIET_ENDS + 1:
        return list(ids)
    return [*ids[:QUIET_ENDS], f"... ({len(ids) - 2 * QUIET_ENDS} more) ...", *ids[-QUIET_ENDS:]]


def format_result(result: dict[str, Any], quiet: bool = False) -> str:
    """A short human summary of a route result; ``quiet`` summarises long id lists (routes of thousands
    of hotspots) by their ends and counts."""
    who = result.get("method") or result.get("solver")
    head = f"{result['n_hotspots']} hotspots: {len(result['route'])} served, {len(result['skipped'])} skipped"
    lines = [head + (f" ({who})" if who else "")]
    path = " -> ".join(["depot", *_ids(result["route"], quiet), "depot"])
    lines.append(textwrap.fill(path, width=100, initial_indent="route: ", subsequent_indent="  ",
                               break_on_hyphens=False, break_long_words=False))
    if result["skipped"]:
        lines.append(textwrap.fill(", ".join(_ids(result["skipped"], quiet)), width=100,
                                   initial_indent="skipped: ", subsequent_indent="  ", break_on_hyphens=False,
                                   break_long_words=False))
    lines.append(f"distance {result['distance_m']:,.1f} m,"
                 f" completion time {result['completion_time_s']:,.1f} s,"
                 f" sum-rate {result['sum_rate_mbps']:,.2f} Mbit/s, objective {result['objective']:.4f}")
    lines.append(planned_in(result))
    return "\n".join(lines)


def kernel_mode() -> str:
    """``"interpreted"`` when this command runs the numba kernels in the interpreter (a small one-off
    command, docs/optimizer.md "Fixed costs of a call"), else ``"compiled"``."""
    from uavai.jit import interpreting

    return "interpreted" if interpreting() else "compiled"


def planned_in(result: dict[str, Any]) -> str:
    """The planning-time line; it says when the kernels ran interpreted (times not comparable with
    compiled ones; ``UAVAI_KERNELS=compile`` times the compiled kernels)."""
    note = " (kernels interpreted; UAVAI_KERNELS=compile to time compiled ones)" \
        if result.get("kernels") == "interpreted" else ""
    return f"planned in {result['plan_time_ms']:.1f} ms{note}"


def model_novelty(bundle: Any, scenario: Scenario, ids: list[str] | None = None,
                  centres: Any = None) -> float:
    """The share of novel hotspots (``scenario``'s, or ``ids`` at ``centres``) for the model in
    ``bundle``; prints ONE ``warning: ...`` line on stderr when the scenario is mostly novel or on
    another area than the training map (:mod:`uavai.learning.novelty`)."""
    from uavai.learning.novelty import novelty

    found = novelty(bundle, scenario.ids if ids is None else ids,
                    scenario.centres if centres is None else centres,
                    (scenario.params.width_m, scenario.params.height_m))
    message = found.warning()
    if message:
        click.echo(f"warning: {message}", err=True)
    return found.novel_share


def say_wrote(path: Any, what: str) -> None:
    """One line on stderr for a file a command wrote beside its output (stdout stays the result)."""
    click.echo(f"wrote {path}: {what}", err=True)


def check_finite(value: Any, what: str = "result", path: str = "") -> None:
    """Raise :class:`~uavai.errors.UavaiError` naming the first NaN or infinite number in ``value``
    (a JSON-like tree), so that no command prints or writes one."""
    import math

    from uavai.errors import UavaiError

    if isinstance(value, float) and not math.isfinite(value):
        raise UavaiError(f"{what}: {path or 'value'} is {value}, not a finite number; the inputs are"
                         " beyond what the model computes with (docs/limits.md)")
    if isinstance(value, dict):
        for k, v in value.items():
            check_finite(v, what, f"{path}.{k}" if path else str(k))
    elif isinstance(value, list | tuple):
        for i, v in enumerate(value):
            check_finite(v, what, f"{path}[{i}]")


def print_result(result: dict[str, Any], as_json: bool, quiet: bool = False) -> None:
    """Print ``result``: one JSON object on one line of stdout (always complete), or the human summary
    (``quiet``: long id lists summarised).

    A non-finite number in ``result`` is an error (nothing is printed)."""
    check_finite(result)
    if as_json:
        click.echo(json.dumps(result, allow_nan=False))
    else:
        click.echo(format_result(result, quiet))


def slot_trajectory(result: Any) -> Any:
    """``result.trajectory()``; a slot too short for the mission's length (known only once it has
    flown) is one error naming ``--slot``."""
    from uavai.errors import UavaiError
    from uavai.mission.simulator import SlotTooShortError

    try:
        return result.trajectory()
    except SlotTooShortError as exc:
        raise UavaiError(f"--slot {exc.problem}") from None
