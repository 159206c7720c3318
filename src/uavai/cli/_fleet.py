"""Fleet results for ``solve`` and ``plan`` with K UAVs (docs/fleet.md): per UAV and for the fleet."""

from __future__ import annotations

import textwrap
from typing import TYPE_CHECKING, Any

import click

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

    from uavai.network.fleet import Fleet
    from uavai.network.scenario import Scenario
    from uavai.routing.fleet import FleetProblem

UAVS_HELP = ("Number of UAVs (1..64), all at the depot; default: the file's fleet section, else 1 "
             "(docs/fleet.md).")


def is_fleet(scenario: Scenario, fleet: Fleet) -> bool:
    """True unless the fleet is the single UAV at the scenario's depot (today's one-UAV output)."""
    import numpy as np

    return fleet.k > 1 or not np.array_equal(fleet.depots[0], scenario.depot)


def fleet_result(scenario: Scenario, fp: FleetProblem, routes: list[np.ndarray], plan_time_s: float,
                 **extra: Any) -> dict[str, Any]:
    """Per UAV: depot, route (ids), distance, completion time, sum-rate, eq. 2 objective; for the fleet:
    ``completion_time_s`` = ``makespan_s`` (the last UAV's return), total distance and sum-rate, the sum
    of the objectives, skipped ids, planning time; then ``extra``."""
    from uavai.cli._output import _plain
    from uavai.routing.fleet import fleet_metrics

    m = fleet_metrics(fp, routes)
    visited = {int(i) for r in routes for i in r}
    uavs = []
    for j, (r, u) in enumerate(zip(routes, m.uavs, strict=True)):
        uavs.append({"uav": j, "depot": {"x": float(fp.depots[j, 0]), "y": float(fp.depots[j, 1])},
                     "route": [scenario.ids[i] for i in r.tolist()], "distance_m": float(u.distance_m),
                     "completion_time_s": float(u.completion_time_s),
                     "sum_rate_mbps": float(u.sum_rate_mbps), "objective": float(u.objective)})
    result: dict[str, Any] = {
        "uavs": uavs,
        "skipped": [h for i, h in enumerate(scenario.ids) if i not in visited],
        "makespan_s": float(m.makespan_s),
        "completion_time_s": float(m.makespan_s),
        "distance_m": float(m.distance_m),
        "sum_rate_mbps": float(m.sum_rate_mbps),
        "objective": float(m.objective),
        "plan_time_ms": float(plan_time_s) * 1e3,
        "n_hotspots": int(scenario.n),
        "n_uavs": int(fp.k),
    }
    result.update({k: _plain(v) for k, v in extra.items()})
    return result


def format_fleet_result(result: dict[str, Any]) -> str:
    who = result.get("method") or result.get("solver")
    served = sum(len(u["route"]) for u in result["uavs"])
    lines = [f"{result['n_hotspots']} hotspots, {result['n_uavs']} UAVs: {served} served, "
             f"{len(result['skipped'])} skipped" + (f" ({who})" if who else "")]
    for u in result["uavs"]:
        path = " -> ".join(["depot", *u["route"], "depot"])
        lines.append(textwrap.fill(path, width=100, initial_indent=f"UAV {u['uav']}: ",
                                   subsequent_indent="  ", break_on_hyphens=False))
        lines.append(f"  {u['distance_m']:,.1f} m, back at {u['completion_time_s']:,.1f} s, "
                     f"sum-rate {u['sum_rate_mbps']:,.2f} Mbit/s")
    if result["skipped"]:
        lines.append(textwrap.fill(", ".join(result["skipped"]), width=100, initial_indent="skipped: ",
                                   subsequent_indent="  ", break_on_hyphens=False))
    lines.append(f"makespan {result['makespan_s']:,.1f} s, total distance {result['distance_m']:,.1f} m,"
                 f" sum-rate {result['sum_rate_mbps']:,.2f} Mbit/s")
    lines.append(f"planned in {result['plan_time_ms']:.1f} ms")
    return "\n".join(lines)


def print_fleet_result(result: dict[str, Any], as_json: bool) -> None:
    import json

    click.echo(json.dumps(result, allow_nan=False) if as_json else format_fleet_result(result))
