"""``imuchar``: the command group.  Each command lives in its own module and imports the
library inside its function, so that ``imuchar --help`` does not load numpy's friends."""

from __future__ import annotations

import os
import sys
from typing import Any

import click

from imuchar import __version__
from imuchar.errors import ImucharError, OptionError, caused_by_interrupt


class _Group(click.Group):
    """Turns an :class:`ImucharError` into one line on stderr, options spelled as the flags
    of the command that ran; exit status 2 for an :class:`OptionError` (a usage error), else 1.
    Click's own usage errors are one line too, with exit status 2."""

    def main(  # type: ignore[override]
        self,
        args: list[str] | None = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,
        **extra: Any,
    ) -> Any:
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, False, **extra)
        try:
            code = super().main(args, prog_name, complete_var, False, **extra)
        except click.UsageError as exc:
            where = exc.ctx.command_path if exc.ctx is not None else "imuchar"
            click.echo(f"imuchar: error: {exc.format_message()} (see {where} --help)", err=True)
            sys.exit(2)
        except click.ClickException as exc:
            click.echo(f"imuchar: error: {exc.format_message()}", err=True)
            sys.exit(exc.exit_code)
        except click.Abort:
            click.echo("imuchar: interrupted", err=True)
            sys.exit(130)
        sys.exit(code if isinstance(code, int) else 0)

    def invoke(self, ctx: click.Context) -> object:
        try:
            return super().invoke(ctx)
        except ImucharError as exc:
            from imuchar.cli.names import flag_names

            command = self.commands.get(ctx.invoked_subcommand or "")
            click.echo(f"imuchar: error: {exc.render(flag_names(command))}", err=True)
            sys.exit(2 if isinstance(exc, OptionError) else 1)
        except KeyboardInterrupt as exc:  # a ReadInterrupted says how far the read got
            click.echo(f"imuchar: {str(exc) or 'interrupted'}", err=True)
            sys.exit(130)
        except ImportError as exc:
            # Ctrl-C while an extension module initialises (matplotlib's, for --plot) comes
            # out as "ImportError: initialization failed" chained to the KeyboardInterrupt.
            if not caused_by_interrupt(exc):
                raise
            click.echo("imuchar: interrupted", err=True)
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
    try:
        cli(prog_name="imuchar")
    except SystemExit as exc:
        if exc.code != 130:
            raise
        # Interrupted: the outputs are settled (each is written or removed as the interrupt
        # passed through it).  Leave without finalising the interpreter: an extension module
        # cut short in its initialisation can abort there (SIGABRT, seen once in the kill test).
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(130)
