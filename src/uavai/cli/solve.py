"""``uavai solve SCENARIO``: solve the TSPWP of a scenario file (docs/model.md §7); ``uavai solvers``."""

from __future__ import annotations

import click

from uavai.cli import cli
from uavai.cli._fleet import UAVS_HELP, is_fleet
from uavai.cli._kernels import INTERPRET_MAX_FLEET, INTERPRET_MAX_HOTSPOTS, interpret_if_small, one_shot
from uavai.cli._output import SEED
from uavai.cli._physics import physics_options, with_physics


@cli.command("solve")
@physics_options
@click.argument("scenario_file", metavar="SCENARIO")
@click.option("--solver", default="default", show_default=True,
              help="Registered TSPWP solver (exact, two-opt, default, ...; see `uavai solvers`).")
@click.option("--seed", type=SEED, default=0, show_default=True,
              help="Seed of the solver's randomness.")
@click.option("--budget", "budget_s", type=float, default=None,
              help="Hard bound on the completion time in seconds (default: none).")
@click.option("--uavs", type=click.IntRange(1, 64), default=None, help=UAVS_HELP)
@click.option("--time-limit", "time_limit_s", type=float, default=None, metavar="S",
              help="Stop the solver after S seconds (solvers with a time limit: `uavai solvers`).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object (docs/model.md §7 keys).")
@click.option("--quiet", "-q", is_flag=True,
              help="Summarise the route (first and last hotspots, counts) instead of every id.")
def solve_command(scenario_file: str, solver: str, seed: int, budget_s: float | None, uavs: int | None,
                  time_limit_s: float | None, as_json: bool, quiet: bool) -> None:
    """Solve the scenario in SCENARIO with an optimizer and print the route and its metrics.

    With K UAVs (--uavs or the file's fleet section) the fleet optimizer minimises the makespan and
    the budget bounds every UAV's completion time (docs/fleet.md)."""
    import math

    from uavai.errors import ParameterError
    from uavai.network.scenario_io import load_fleet_scenario
    from uavai.params import MAX_TIME_S, TSPWPParams

    if time_limit_s is not None and not (math.isfinite(time_limit_s) and 0 < time_limit_s <= MAX_TIME_S):
        raise ParameterError(f"--time-limit: expected a finite number of seconds > 0, got {time_limit_s}")
    scenario, fleet, _ = load_fleet_scenario(scenario_file, uavs)
    scenario = with_physics(scenario)
    if one_shot(click.get_current_context()):
        interpret_if_small(scenario.n, budget_s is not None or scenario.uav.battery_wh is not None,
                           limit=INTERPRET_MAX_FLEET if is_fleet(scenario, fleet) else INTERPRET_MAX_HOTSPOTS)
    from uavai.cli._output import print_result, route_result
    from uavai.routing import Problem, solve
    from uavai.routing.solvers.registry import solvers

    options = {}
    if time_limit_s is not None:
        spec = solvers().get(solver)
        if spec is not None and not spec.time_limit:
            with_limit = ", ".join(n for n, s in solvers().items() if s.time_limit)
            raise ParameterError(f"--time-limit: solver {solver!r} takes no time limit"
                                 f" (these do: {with_limit})")
        options["time_limit_s"] = float(time_limit_s)
    if is_fleet(scenario, fleet):
        from uavai.cli._fleet import fleet_result, print_fleet_result
        from uavai.routing import FleetProblem, solve_fleet

        fp = FleetProblem.from_scenario(scenario, fleet, TSPWPParams(budget_s=budget_s))
        sol = solve_fleet(fp, solver, seed=seed, **options)
        print_fleet_result(fleet_result(scenario, fp, list(sol.routes), sol.time_s, solver=solver), as_json)
        return
    problem = Problem.from_scenario(scenario, TSPWPParams(budget_s=budget_s))
    solution = solve(problem, solver, seed=seed, **options)
    print_result(route_result(scenario, problem, solution.route, solution.time_s, solver=solver), as_json,
                 quiet=quiet)


@cli.command("solvers")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object per line.")
def solvers_command(as_json: bool) -> None:
    """List the TSPWP solvers: installed or not (and the package they need), time limit, description."""
    import json

    from uavai.routing.solvers.registry import solvers

    rows = []
    for name, spec in solvers().items():
        rows.append({"name": name, "installed": bool(spec.available()), "requires": spec.requires,
                     "time_limit": spec.time_limit, "max_hotspots": spec.max_n,
                     "description": spec.description})
    if as_json:
        for row in rows:
            click.echo(json.dumps(row))
        return
    def installed(r: dict) -> str:
        if not r["installed"]:
            return f"no (pip install {r['requires']})"
        return f"yes ({r['requires']})" if r["requires"] else "yes"

    width = max(len("solver"), *(len(r["name"]) for r in rows))
    col = max(len("installed"), *(len(installed(r)) for r in rows))     # missing packages' rows too
    click.echo(f"{'solver':<{width}}  {'installed':<{col}}  time limit  description")
    for r in rows:
        click.echo(f"{r['name']:<{width}}  {installed(r):<{col}}  {'yes' if r['time_limit'] else 'no':<10}  "
                   f"{r['description']}" + (f" (N <= {r['max_hotspots']})" if r["max_hotspots"] and
                                            f"N <= {r['max_hotspots']}" not in r["description"] else ""))
