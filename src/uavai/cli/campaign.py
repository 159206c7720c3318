"""``uavai campaign``: many missions on one map, the world model learning from each flight."""

from __future__ import annotations

import click

from uavai.cli import cli

CAMPAIGN_METHODS = ("ain", "ain-paper", "ql", "optimizer")
OUTPUTS = ("flights.csv", "curve.csv", "curve.png", "model.npz")


def _checkpoints(text: str, missions: int) -> tuple[int, ...]:
    from uavai.errors import ParameterError

    try:
        marks = tuple(int(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise ParameterError(f"--checkpoints: expected comma-separated mission counts, got {text!r}"
                             ) from None
    if any(m < 0 or m > missions for m in marks):
        raise ParameterError(f"--checkpoints: expected counts in [0, {missions}] (--missions), got {text!r}")
    return marks


@cli.command("campaign")
@click.option("--model", "model_path", metavar="FILE", required=True,
              help="World model to start from (uavai train); the world of its demonstrations is flown.")
@click.option("--missions", type=click.IntRange(0, 100_000), default=50, show_default=True,
              help="Missions to fly, the model learning after each.")
@click.option("--hotspots", type=click.IntRange(min=1), default=20, show_default=True,
              help="Hotspots of each mission, drawn anew from the map.")
@click.option("--map", "which", type=click.Choice(["train", "test"]), default="train", show_default=True,
              help="The training map (every letter known) or the test map (half of it novel).")
@click.option("--deadline-factor", "factor", type=click.FloatRange(0.0, 1.0, min_open=True),
              default=0.6, show_default=True,
              help="Deadline T = f x the optimizer's completion time on the true mission.")
@click.option("--method", type=click.Choice(CAMPAIGN_METHODS), default="ain", show_default=True,
              help="Planner that flies (optimizer: on the model's expectations, re-solved at each hotspot).")
@click.option("--no-learn", is_flag=True, help="Fly without learning (the control of the curve).")
@click.option("--checkpoints", default="0,10,25,50", show_default=True, metavar="K,K,...",
              help="Missions flown at which the model is scored on the evaluation instances.")
@click.option("--eval-instances", type=click.IntRange(0, 10_000), default=10, show_default=True,
              help="Fixed evaluation missions per checkpoint (never flown for learning).")
@click.option("--seed", type=click.IntRange(0, 2 ** 63 - 1), default=0, show_default=True,
              help="Seed of the missions and of the evaluation instances.")
@click.option("--out", "out", metavar="DIR", required=True,
              help="Folder for flights.csv, curve.csv, curve.png and model.npz (the learned model).")
def campaign_command(model_path: str, missions: int, hotspots: int, which: str, factor: float, method: str,
                     no_learn: bool, checkpoints: str, eval_instances: int, seed: int, out: str) -> None:
    """Fly MISSIONS missions with hidden demand and a deadline, learning from each (docs/world_model.md).

    Every mission draws HOTSPOTS hotspots of the map and their users anew; the model adds what the UAV
    observed after each flight. At each checkpoint the current model flies a fixed set of evaluation
    missions: the learning curve (curve.csv, curve.png)."""
    import time
    from pathlib import Path

    from uavai.errors import ModelFileError, ParameterError
    from uavai.experiments.campaign import (
        CURVE_COLUMNS,
        FLIGHT_COLUMNS,
        CampaignConfig,
        run_campaign,
        save_curve_figure,
    )
    from uavai.experiments.rows import write_rows
    from uavai.fileio import check_outputs
    from uavai.learning.model_io import load_model, save_model
    from uavai.params import ScenarioParams

    check_outputs(folders={"--out": (out, OUTPUTS)}, inputs={"--model": model_path})
    marks = _checkpoints(checkpoints, missions)
    bundle = load_model(model_path)
    raw = (bundle.world.meta.get("demonstrations") or {}).get("scenario")
    if not isinstance(raw, dict):
        raise ModelFileError(f"{model_path}: records no world of its demonstrations; retrain it with "
                             "uavai train")
    if method == "ql" and "qtable" not in bundle.extra:
        raise ModelFileError(f"{model_path}: has no Q-table (trained with --no-ql); use another --method")
    try:
        config = CampaignConfig(missions=missions, hotspots=hotspots, which=which, factor=factor,
                                method=method, learn=not no_learn, seed=seed, checkpoints=marks,
                                eval_instances=eval_instances, scenario=ScenarioParams.from_dict(raw))
    except ParameterError as exc:       # name the option the user typed
        text = str(exc).replace("CampaignConfig.", "--", 1).replace("--which", "--map")
        raise ParameterError(text) from None
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()

    def tell(row: dict) -> None:
        if row["mission"] % 10 == 0 or row["mission"] == missions:
            click.echo(f"mission {row['mission']}/{missions}: {row['ratio_pct']:.1f} % of the oracle's data",
                       err=True)

    flights, curve, final = run_campaign(config, bundle, on_flight=tell)
    write_rows(folder / "flights.csv", FLIGHT_COLUMNS, flights)
    write_rows(folder / "curve.csv", CURVE_COLUMNS, curve)
    save_curve_figure(curve, flights, folder / "curve.png")
    save_model(folder / "model.npz", final.world, final.extra,
               meta={k: v for k, v in final.meta.items() if k not in ("world", "sections")})
    for r in curve:
        click.echo(f"after {r['missions']:>4} missions: {r['eval_ratio_pct']:.1f} % of the oracle's data on "
                   f"{r['eval_instances']} evaluation missions, deadline met "
                   f"{r['eval_met']}/{r['eval_instances']}, {r['letters_seen']} letters known")
    click.echo(f"wrote {folder}/flights.csv, curve.csv, curve.png and model.npz ({len(flights)} missions, "
               f"{time.perf_counter() - start:.1f} s)", err=True)
