"""``uavai train --out MODEL``: demonstrations + world model, saved as a versioned model file."""

from __future__ import annotations

import click

from uavai.cli import cli


@cli.command("train")
@click.option("--examples", "m", type=click.IntRange(min=1), default=5000, show_default=True,
              help="Number M of training examples (demonstrations).")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of the examples (hotspots drawn, users drawn).")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Processes solving the examples (default: every core); the model does not depend on it.")
@click.option("--cache", "cache_dir", type=click.Path(file_okay=False), default=None,
              help="Folder caching the solved demonstrations, keyed by every parameter.")
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@click.option("--no-ql", is_flag=True,
              help="Do not train the modified Q-learning baseline (the model cannot plan with `ql`).")
@click.option("--out", "out", type=click.Path(dir_okay=False), required=True, help="Model file to write.")
def train_command(m: int, seed: int, workers: int | None, cache_dir: str | None, no_progress: bool,
                  no_ql: bool, out: str) -> None:
    """Solve M training examples with the optimizer and learn the world model from them."""
    import time

    from uavai.learning.training import train_model

    start = time.perf_counter()
    trained = train_model(out, m, seed, workers=workers, cache_dir=cache_dir, progress=not no_progress,
                          ql=not no_ql, meta={"trained_by": "uavai train"})
    world, qtable = trained.world, trained.qtable
    letters = int((world.letter_n[1:] > 0).sum())     # hotspots in a word (the others are novel)
    click.echo(f"world model: {letters} letters, {len(world.words)} distinct words, "
               f"{len(world.generalized_letters)} generalized letters from {trained.demonstrations} "
               f"demonstrations (seed {seed}) in {time.perf_counter() - start:.1f} s -> {out}")
    if qtable is not None:
        tail = qtable.curve[-max(1, len(qtable.curve) // 10):, 2].mean() if len(qtable.curve) else 0.0
        click.echo(f"Q-table (modified QL): {len(qtable.curve)} episodes, last 10 % matching the optimizer "
                   f"on {100 * tail:.0f} % of transitions")
