"""``uavai sweep CONFIG.toml``: a grid (or list) of parameter points, every method on each, one table."""

from __future__ import annotations

import shlex
import sys

import click

from uavai.cli import cli
from uavai.errors import UavaiError


@cli.command("sweep")
@click.argument("config_path", metavar="CONFIG.toml", type=click.Path(dir_okay=True))
@click.option("--out", "out_dir", default="sweep", show_default=True, type=click.Path(file_okay=False),
              help="Folder for results.parquet/.csv, the figures and report.md.")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Local worker processes [default: every core]; 1 runs in this process.")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Run on a running Dask cluster, e.g. tcp://10.0.0.5:8786.")
@click.option("--connect-timeout", "connect_timeout", type=float, default=None, metavar="S",
              help="With --scheduler: the longest wait for the scheduler and its workers to answer "
                   "[default: 6 s].")
@click.option("--dask-local", type=click.IntRange(min=1), default=None, metavar="N",
              help="Start a local Dask cluster of N worker processes (127.0.0.1 only) and run on it.")
@click.option("--cache", "cache_dir", default=None, type=click.Path(file_okay=False),
              help="Model cache folder [default: $UAVAI_CACHE_DIR or ~/.cache/uavai].")
@click.option("--no-progress", is_flag=True, help="No progress bars.")
@click.option("--yes", is_flag=True, help="Run a sweep of more than 10,000 tasks (without it: its estimate).")
def sweep_command(config_path: str, out_dir: str, workers: int | None, scheduler: str | None,
                  connect_timeout: float | None, dask_local: int | None, cache_dir: str | None,
                  no_progress: bool, yes: bool) -> None:
    """Run every point of the sweep in CONFIG.toml (docs/sweep.md) with every method, write one table
    (Parquet and CSV), one figure per swept parameter and a report. A stopped sweep resumes when rerun
    with the same configuration and --out."""
    try:
        _sweep(config_path, out_dir, workers, scheduler, connect_timeout, dask_local, cache_dir, no_progress,
               yes)
    except KeyboardInterrupt:     # Ctrl-C at any moment: one message, exit 130 (128 + SIGINT)
        click.echo(f"\nstopped: the rows done are in {out_dir}/results.csv; rerun the same command to resume",
                   err=True)
        raise click.exceptions.Exit(130) from None


def _sweep(config_path: str, out_dir: str, workers: int | None, scheduler: str | None,
           connect_timeout: float | None, dask_local: int | None, cache_dir: str | None,
           no_progress: bool, yes: bool) -> None:
    from uavai.experiments.sweep import OUTPUT_FILES, sweep
    from uavai.experiments.sweep_config import CONFIRM_TASKS, estimate, load_sweep_config
    from uavai.fileio import check_outputs

    # '' is no folder; a FIFO or device named results.csv there would hang or be replaced; the
    # configuration must not be one of the files written
    check_outputs(folders={"--out": (out_dir, OUTPUT_FILES)}, inputs={"CONFIG.toml": config_path})
    if connect_timeout is not None and scheduler is None:
        raise UavaiError("--connect-timeout: only with --scheduler")
    if scheduler is not None:
        from uavai.experiments.executors import CONNECT_TIMEOUT_S, check_scheduler

        # a wrong address or a peer that is not a Dask scheduler fails now, before the configuration
        # is read and the sweep's modules are imported (the connection is made again to run)
        check_scheduler(scheduler, CONNECT_TIMEOUT_S if connect_timeout is None else connect_timeout)
    config = load_sweep_config(config_path, yes=yes)
    if max(config.n_tasks, config.n_points) > CONFIRM_TASKS:
        click.echo(f"sweep: {estimate(config)}", err=True)
    command = "uavai " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[1:] else "uavai sweep"
    report = sweep(config, out_dir, workers=workers, scheduler=scheduler, dask_local=dask_local,
                   cache_dir=cache_dir, progress=not no_progress, command=command,
                   log=lambda s: click.echo(s, err=True), connect_timeout_s=connect_timeout)
    click.echo(f"wrote {report}", err=True)
