"""The ``uavai`` command line. One module per command; errors become one line on stderr."""

from __future__ import annotations

import importlib
import sys

import click

from uavai import __version__
from uavai.errors import UavaiError

#: Modules that each add one command to :data:`cli` (``uavai.cli.<name>``).
COMMAND_MODULES = [
    "scenario",
    "solve",
    "mission",
    "reproduce",
    "train",
    "plan",
    "planners",
]


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="uavai")
def cli() -> None:
    """Self-supervised UAV path planning in UAV-aided wireless networks (active inference)."""


for _name in COMMAND_MODULES:
    importlib.import_module(f"uavai.cli.{_name}")


def main(argv: list[str] | None = None) -> int:
    """Entry point: run the CLI; any :class:`UavaiError` is printed as ``error: ...``, exit 2."""
    try:
        cli.main(args=argv, prog_name="uavai", standalone_mode=False)
    except UavaiError as exc:
        click.echo(f"error: {exc}", err=True)
        return 2
    except click.exceptions.Abort:
        click.echo("aborted", err=True)
        return 130
    except click.exceptions.NoArgsIsHelpError as exc:   # bare ``uavai``: the help, as click shows it
        exc.show()
        return exc.exit_code
    except click.UsageError as exc:   # a wrong option or argument: one line, like every other error
        hint = f" (see 'uavai {exc.ctx.info_name} --help')" if exc.ctx and exc.ctx.parent else ""
        click.echo(f"error: {exc.format_message()}{hint}".replace("\n", " "), err=True)
        return 2
    except click.ClickException as exc:
        exc.show()
        return exc.exit_code
    except click.exceptions.Exit as exc:
        return exc.exit_code
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
