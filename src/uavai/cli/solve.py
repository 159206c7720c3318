"""``uavai solve SCENARIO``: solve the TSPWP of a scenario file (docs/model.md §7)."""

from __future__ import annotations

import click

from uavai.cli import cli


@cli.command("solve")
@click.argument("scenario_file", metavar="SCENARIO")
@click.option("--solver", default="default", show_default=True,
              help="Registered TSPWP solver (exact, two-opt, default, ...).")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of the solver's randomness.")
@click.option("--budget", "budget_s", type=float, default=None,
              help="Hard bound on the completion time in seconds (default: none).")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object (docs/model.md §7 keys).")
def solve_command(scenario_file: str, solver: str, seed: int, budget_s: float | None, as_json: bool) -> None:
    """Solve the scenario in SCENARIO with an optimizer and print the route and its metrics."""
    from uavai.cli._output import print_result, route_result
    from uavai.network.scenario_io import load_scenario
    from uavai.params import TSPWPParams
    from uavai.routing.solvers import solve
    from uavai.routing.tspwp import Problem

    scenario = load_scenario(scenario_file)
    problem = Problem.from_scenario(scenario, TSPWPParams(budget_s=budget_s))
    solution = solve(problem, solver, seed=seed)
    print_result(route_result(scenario, problem, solution.route, solution.time_s, solver=solver), as_json)
