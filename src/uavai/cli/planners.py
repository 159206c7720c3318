"""``uavai planners``: every planner ``--method`` takes by name, what it needs and where it comes from."""

from __future__ import annotations

import json

import click

from uavai.cli import cli


@cli.command("planners")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
def planners_command(as_json: bool) -> None:
    """List the built-in planners and those of installed packages (entry-point group uavai.planners).

    Any other planner is taken as --method package.module:factory (docs/plugins.md).
    """
    from uavai.planners import KINDS, PlannerInfo, list_planners

    items = list_planners()
    if as_json:
        out = [i.to_dict() if isinstance(i, PlannerInfo) else {"name": i[0], "source": i[1], "error": i[2]}
               for i in items]
        click.echo(json.dumps({"planners": out}, allow_nan=False))
        return
    rows = [("name", "model", "kind", "from", "description")]
    for i in items:
        if isinstance(i, PlannerInfo):
            rows.append((i.name, "needed" if i.needs_model else "-", KINDS[i.kind], i.source, i.description))
        else:
            rows.append((i[0], "?", "?", i[1], f"cannot be loaded: {i[2]}"))
    widths = [max(len(r[k]) for r in rows) for k in range(4)]
    for r in rows:
        click.echo("  ".join(c.ljust(w) for c, w in zip(r[:4], widths, strict=True)) + "  " + r[4])
    click.echo("\nother planners: --method package.module:factory or path/to/file.py:factory "
               "(docs/plugins.md)")
