"""``imuchar``: the command group.  Each command lives in its own module and imports the
library inside its function, so that ``imuchar --help`` does not load numpy's friends."""

from __future__ import annotations

import sys

import click

from imuchar import __version__
from imuchar.errors import ImucharError


class _Group(click.Group):
    """Turns an :class:`ImucharError` into one line on stderr and exit status 1."""

    def invoke(self, ctx: click.Context) -> object:
        try:
            return super().invoke(ctx)
        except ImucharError as exc:
            click.echo(f"imuchar: error: {exc}", err=True)
            sys.exit(1)
        except KeyboardInterrupt as exc:  # a ReadInterrupted says how far the read got
            click.echo(f"imuchar: {str(exc) or 'interrupted'}", err=True)
            sys.exit(130)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="imuchar")
def cli() -> None:
    """Characterise gyroscopes and accelerometers from a still recording."""


def _register() -> None:
    from imuchar.cli import allan, info, simulate

    cli.add_command(allan.allan)
    cli.add_command(info.info)
    cli.add_command(simulate.simulate)

    from imuchar.cli import drift

    cli.add_command(drift.drift)

    from imuchar.cli import psd, spec

    cli.add_command(psd.psd)
    cli.add_command(spec.spec)


_register()


def main() -> None:
    """Entry point of the ``imuchar`` console script."""
    cli(prog_name="imuchar")
