"""``uavai plot SCENARIO [--plan PLAN.json | --method M [--model F]] --out FILE.png|svg``: a picture."""

from __future__ import annotations

import click

from uavai.cli import cli
from uavai.cli._output import SEED


@cli.command("plot")
@click.argument("scenario_file", metavar="SCENARIO")
@click.option("--plan", "plan_files", multiple=True, metavar="PLAN.json",
              help="JSON printed by `uavai plan/solve/mission --json`; repeat it to draw several routes.")
@click.option("--method", default=None, help="Plan here with this planner (a name of `uavai planners`).")
@click.option("--model", "model_file", type=click.Path(dir_okay=False), default=None,
              help="Model file for --method (not needed for optimizer).")
@click.option("--seed", type=SEED, default=0, show_default=True, help="Seed of --method.")
@click.option("--title", default=None, help="Title of the picture (default: hotspots and area).")
@click.option("--los", "show_los", is_flag=True,
              help="A city: draw every user, in LoS or NLoS of the UAV over its hotspot (docs/city.md).")
@click.option("--out", "out", required=True, metavar="FILE", help="Picture to write: .png or .svg.")
def plot_command(scenario_file: str, plan_files: tuple[str, ...], method: str | None, model_file: str | None,
                 seed: int, title: str | None, show_los: bool, out: str) -> None:
    """Draw SCENARIO (axes in metres, depot, hotspots sized by sum-rate) and the route(s) of a plan."""
    import json
    from pathlib import Path

    from uavai.errors import ParameterError
    from uavai.viewer.plot import FORMATS, Trajectory, plot_plan, trajectories_from_json

    if Path(out).suffix.lower().lstrip(".") not in FORMATS:
        raise ParameterError(f"--out: expected a .png or .svg file, got {out!r}")
    if title is not None:
        try:
            title.encode("utf-8")
        except UnicodeEncodeError:       # a lone surrogate (undecodable argv bytes): no font draws it
            raise ParameterError(f"--title: {ascii(title)[:40]} is not valid Unicode text") from None
    from uavai.fileio import check_outputs

    # a folder, a device or one of the inputs is refused before anything is computed
    check_outputs({"--out": out}, inputs={"SCENARIO": scenario_file, "--model": model_file,
                                          **{f"--plan {p}": p for p in plan_files}})
    if plan_files and method is not None:
        raise ParameterError("--plan and --method: give one of them (a plan to draw, or a method to plan"
                             " with)")
    if model_file is not None and method is None:
        raise ParameterError("--model: only with --method")
    from uavai.cli.mission import load_mission_file
    from uavai.viewer.plot import with_appearing

    scenario, schedule = load_mission_file(scenario_file)
    drawn = with_appearing(scenario, schedule)     # a mission's served list may name appearing hotspots
    trajectories: list[Trajectory] = []
    for name in plan_files:
        try:
            doc = json.loads(Path(name).read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ParameterError(f"--plan {name}: no such file") from None
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            raise ParameterError(f"--plan {name}: not a JSON result ({type(exc).__name__})") from None
        for t in trajectories_from_json(doc, f"--plan {name}"):   # one per UAV for a fleet's plan
            missing = [h for h in t.route if h not in set(drawn.ids)]
            if missing:
                raise ParameterError(f"--plan {name}: hotspot {missing[0]!r} is not in {scenario_file}")
            trajectories.append(t)
    if method is not None:
        from uavai.cli._output import route_result
        from uavai.planners import make_planner
        from uavai.routing import Problem

        bundle = None
        if model_file is not None:
            from uavai.cli._output import model_novelty
            from uavai.learning.model_io import load_model

            bundle = load_model(model_file)
            model_novelty(bundle, scenario)
        route = make_planner(method, bundle, seed=seed).plan(scenario)
        result = route_result(scenario, Problem.from_scenario(scenario), route, 0.0)
        trajectories.append(Trajectory(method, tuple(result["route"]), result["distance_m"],
                                       result["completion_time_s"]))
    plot_plan(out, drawn, trajectories, title=title, show_los=show_los)
    click.echo(f"wrote {out}: {scenario.n} hotspots"
               + "".join(f"; {t.legend()}" for t in trajectories), err=True)
