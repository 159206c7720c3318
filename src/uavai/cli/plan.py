"""``uavai plan SCENARIO --model MODEL --method ain|ain-paper|ql``: plan with a learned world model."""

from __future__ import annotations

import click

from uavai.cli import cli
from uavai.cli._fleet import UAVS_HELP, is_fleet
from uavai.cli._kernels import INTERPRET_MAX_PLANNED, interpret_if_small, one_shot
from uavai.cli._output import SEED
from uavai.cli._physics import physics_options, with_physics


@cli.command("plan")
@physics_options
@click.argument("scenario_file", metavar="SCENARIO")
@click.option("--model", "model_file", metavar="FILE", default=None,
              help="Model file written by `uavai train` (not needed for --method optimizer).")
@click.option("--method", default="ain", show_default=True,
              help="Planner: a name of `uavai planners` or package.module:factory.")
@click.option("--seed", type=SEED, default=0, show_default=True,
              help="Seed of the planner's randomness (probable words, kicks).")
@click.option("--uavs", type=click.IntRange(1, 64), default=None, help=UAVS_HELP)
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object (docs/model.md §7 keys).")
@click.option("--quiet", "-q", is_flag=True,
              help="Summarise the route (first and last hotspots, counts) instead of every id.")
@click.option("--plugin-timeout", "plugin_timeout", type=float, default=None, metavar="S",
              help="A plug-in planner's call (plan, replan, ...) that takes longer than S seconds is an "
                   "error (docs/plugins.md).")
def plan_command(scenario_file: str, model_file: str | None, method: str, seed: int, uavs: int | None,
                 as_json: bool, quiet: bool, plugin_timeout: float | None) -> None:
    """Plan the mission of SCENARIO with the world model in MODEL and print the route and its metrics.

    With K UAVs (--uavs or the file's fleet section) METHOD's fleet planner plans K routes
    (docs/fleet.md)."""
    import time

    from uavai.network.scenario_io import load_fleet_scenario

    scenario, fleet, _ = load_fleet_scenario(scenario_file, uavs)
    scenario = with_physics(scenario)
    if one_shot(click.get_current_context()) and not is_fleet(scenario, fleet):
        interpret_if_small(scenario.n, False, limit=INTERPRET_MAX_PLANNED)
    from uavai.cli._output import print_result, route_result
    from uavai.jit import interpreting
    from uavai.learning.model_io import load_model
    from uavai.planners import check_planner_size, check_plugin_timeout, make_planner
    from uavai.routing import Problem

    check_planner_size(method, scenario.n)
    check_plugin_timeout(plugin_timeout)
    bundle = load_model(model_file) if model_file is not None else None
    if is_fleet(scenario, fleet):
        from uavai.cli._fleet import fleet_result, print_fleet_result
        from uavai.planners.fleet import make_fleet_planner
        from uavai.routing import FleetProblem

        planner = make_fleet_planner(method, bundle, seed=seed, plugin_timeout_s=plugin_timeout)
        if scenario.n:
            planner.plan_fleet(scenario.subset(range(min(scenario.n, 12))), fleet.depots)   # warm-up
        start = time.perf_counter()
        routes = planner.plan_fleet(scenario, fleet.depots)
        elapsed = time.perf_counter() - start
        fp = FleetProblem.from_scenario(scenario, fleet)
        print_fleet_result(fleet_result(scenario, fp, list(routes), elapsed,
                                        method=method), as_json)
        return
    planner = make_planner(method, bundle, seed=seed, plugin_timeout_s=plugin_timeout)
    if scenario.n and not interpreting():
        # one warm-up plan on a few hotspots, so that plan_time_ms excludes one-off JIT loading
        planner.plan(scenario.subset(range(min(scenario.n, 12))))
    start = time.perf_counter()
    route = planner.plan(scenario)
    elapsed = time.perf_counter() - start
    extra: dict = {"method": method}
    if bundle is not None:
        from uavai.cli._output import model_novelty

        known = bundle.world.known(scenario.ids, scenario.centres)
        extra["novel"] = [h for h, k in zip(scenario.ids, known, strict=True) if not k]
        extra["novel_share"] = model_novelty(bundle, scenario)
    print_result(route_result(scenario, Problem.from_scenario(scenario), route, elapsed, **extra), as_json,
                 quiet=quiet)
