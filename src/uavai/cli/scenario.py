"""``uavai scenario``: draw a scenario from the training or test map and write it to a file."""

from __future__ import annotations

import click

from uavai.cli import cli


@cli.command("scenario")
@click.option("--hotspots", "n_hotspots", type=int, required=True,
              help="Number of active hotspots (1..50 on the train map, 1..100 on the test map).")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of the hotspot choice and of the users.")
@click.option("--map", "which", type=click.Choice(["train", "test"]), default="test", show_default=True,
              help="Map to draw the hotspots from.")
@click.option("--out", "out", required=True, metavar="FILE", help="Scenario file to write (JSON).")
@click.option("--appear", "n_appear", type=click.IntRange(min=0), default=0, show_default=True,
              help="Hotspots that appear during the mission (inactive test-map ones, then fresh ones).")
@click.option("--disappear", "n_disappear", type=click.IntRange(min=0), default=0, show_default=True,
              help="Active hotspots that disappear during the mission.")
@click.option("--users-change", "n_users", type=click.IntRange(min=0), default=0, show_default=True,
              help="Other active hotspots whose users are drawn anew during the mission.")
def scenario_command(n_hotspots: int, seed: int, which: str, out: str, n_appear: int,
                     n_disappear: int, n_users: int) -> None:
    """Draw N hotspots of a map with their users and write them as a scenario file."""
    from uavai.network.scenario import random_scenario
    from uavai.network.scenario_io import save_scenario

    scenario = random_scenario(n_hotspots, seed, which=which)
    events = None
    if n_appear or n_disappear or n_users:
        from uavai.network.events import generate_events_for

        events = generate_events_for(scenario, seed, n_appear=n_appear, n_disappear=n_disappear,
                                     n_users=n_users).to_list()
    save_scenario(out, scenario, events=events)
    click.echo(f"wrote {out}: {scenario.n} hotspots of the {which} map (seed {seed}),"
               f" {len(scenario.users.hotspot)} users,"
               f" total sum-rate {scenario.sum_rate_mbps.sum():,.1f} Mbit/s"
               + (f", {len(events)} events" if events else ""))
