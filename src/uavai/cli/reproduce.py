"""``uavai reproduce``: the paper's evaluation (§4, Figs. 4-6) into one folder."""

from __future__ import annotations

import shlex
import sys

import click

from uavai.cli import cli
from uavai.cli._output import SEED
from uavai.errors import ParameterError


def _int_list(text: str | None, name: str) -> tuple[int, ...] | None:
    if text is None:
        return None
    try:
        values = tuple(int(x) for x in text.replace(" ", "").split(",") if x)
    except ValueError:
        raise ParameterError(f"{name}: expected comma-separated integers, got {text!r}") from None
    if not values:
        raise ParameterError(f"{name}: expected at least one integer, got {text!r}")
    return values


def _name_list(text: str | None, name: str) -> tuple[str, ...] | None:
    if text is None:
        return None
    values = tuple(x for x in text.replace(" ", "").split(",") if x)
    if not values:
        raise ParameterError(f"{name}: expected at least one method, got {text!r}")
    from uavai.planners import PlannerError, planner_info

    for v in values:
        try:
            planner_info(v)
        except PlannerError as exc:
            raise ParameterError(f"{name}: {exc}") from None
    return values


#: Configuration fields (as their errors name them) -> the option that sets them.
_OPTIONS = {"ExperimentConfig.hotspots": "--hotspots", "ExperimentConfig.instances": "--instances",
            "ExperimentConfig.seed": "--seed", "ExperimentConfig.methods": "--methods",
            "examples": "--examples"}


@cli.command("reproduce")
@click.option("--quick", is_flag=True,
              help="Small configuration (500 examples, N in 10,20,50, 5 instances): under a minute.")
@click.option("--out", "out_dir", default="reproduction", show_default=True,
              type=click.Path(file_okay=False), help="Folder for results.csv, the figures and report.md.")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Worker processes [default: every core].")
@click.option("--examples", type=click.IntRange(min=1), default=None,
              help="Training demonstrations M [default: 5000; 500 with --quick].")
@click.option("--seed", type=SEED, default=None,
              help="Root seed of the demonstrations, the model and the test instances [default: 0].")
@click.option("--hotspots", default=None, metavar="N,N,...",
              help="Numbers of hotspots to test [default: 10,20,...,100; 10,20,50 with --quick].")
@click.option("--instances", type=click.IntRange(min=1), default=None,
              help="Test instances per N [default: 50; 5 with --quick].")
@click.option("--methods", default=None, metavar="M,M,...",
              help="Methods to compare: names (uavai planners) or package.module:factory "
                   "[default: optimizer,ain,ain-paper,ql].")
@click.option("--cache", "cache_dir", default=None, type=click.Path(file_okay=False),
              help="Model cache folder [default: $UAVAI_CACHE_DIR or ~/.cache/uavai].")
@click.option("--config", "run_json", default=None, metavar="RUN.json",
              help="Run again the configuration recorded in a reproduction's run.json.")
@click.option("--no-progress", is_flag=True, help="No progress bars.")
def reproduce_command(quick: bool, out_dir: str, workers: int | None, examples: int | None,
                      seed: int | None, hotspots: str | None, instances: int | None, methods: str | None,
                      cache_dir: str | None, run_json: str | None, no_progress: bool) -> None:
    """Train (or load the cached model), run every method on the test instances, write the results,
    the figures and the report. A stopped run resumes when rerun with the same options."""
    from uavai.experiments.reproduce import ReproduceConfig, config_from_run

    if run_json is not None:
        given = [name for name, value in (("--quick", quick or None), ("--examples", examples),
                                          ("--seed", seed), ("--hotspots", hotspots),
                                          ("--instances", instances), ("--methods", methods))
                 if value is not None]
        if given:
            raise ParameterError(f"{given[0]}: not used with --config (the run.json holds the whole "
                                 "configuration)")
        config = config_from_run(run_json)
        command = "uavai " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[1:] else \
            "uavai reproduce"
        _run(out_dir, config, workers, cache_dir, no_progress, command)
        return

    overrides = {"examples": examples, "seed": seed, "hotspots": _int_list(hotspots, "--hotspots"),
                 "instances": instances,
                 "methods": _name_list(methods, "--methods")}
    try:
        config = ReproduceConfig.quick(**overrides) if quick else ReproduceConfig.full(**overrides)
    except ParameterError as exc:   # name the option the user typed, not the configuration's field
        message = str(exc)
        for field, option in _OPTIONS.items():
            if message.startswith(field):
                message = option + message[len(field):]
                break
        raise ParameterError(message) from None
    command = "uavai " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[1:] else "uavai reproduce"
    _run(out_dir, config, workers, cache_dir, no_progress, command)


def _run(out_dir: str, config, workers: int | None, cache_dir: str | None, no_progress: bool,
         command: str) -> None:
    from uavai.experiments.reproduce import OUTPUT_FILES, reproduce
    from uavai.fileio import check_outputs

    check_outputs(folders={"--out": (out_dir, OUTPUT_FILES)})   # a FIFO there would hang, '' is no folder
    try:
        report = reproduce(out_dir, config, workers=workers, cache_dir=cache_dir, progress=not no_progress,
                           command=command, log=lambda s: click.echo(s, err=True))
    except KeyboardInterrupt:
        click.echo(f"\nstopped: the rows done are in {out_dir}/results.csv; rerun the same command to resume",
                   err=True)
        raise
    click.echo(f"wrote {report}", err=True)
