"""``imuchar psd LOG``: Welch noise spectra, their white-noise plateaus, N beside the Allan fit."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TypeVar

import click

from imuchar.cli.names import flag_names, warn
from imuchar.cli.options import PLOT_FORMATS, check_output, check_outputs, cpus, write_outputs
from imuchar.cli.reader_options import read_options, reader_options

if TYPE_CHECKING:
    from imuchar.spectra import LogSpectra

F = TypeVar("F", bound=Callable[..., Any])


def spectrum_options(func: F) -> F:
    """``--segment`` and ``--flatness``: how the spectrum and its plateau are made."""
    options = [
        click.option(
            "--segment",
            "segment_length",
            type=click.IntRange(16),
            help="Samples per Welch segment (default: the power of two nearest n/16, 256-65536).",
        ),
        click.option(
            "--flatness",
            type=click.FloatRange(1.0, min_open=True),
            default=1.1,
            show_default=True,
            help="How far (a factor, beyond the noise) the plateau's bands may stray from "
            "its median.",
        ),
    ]
    for option in reversed(options):
        func = option(func)
    return func


def spectra_of(
    log: str, reader: dict[str, Any], segment_length: int | None, flatness: float, allan: bool
) -> LogSpectra:
    """Read LOG with the reader options and make its spectra (and Allan analysis)."""
    from imuchar.app.read import read_log
    from imuchar.spectra import log_spectra

    data = read_log(log, read_options(reader), processes=cpus(), progress=True)
    return log_spectra(data, segment_length=segment_length, flatness=flatness, allan=allan)


def echo_spectra(spectra: LogSpectra) -> None:
    """Print the plateau table, and the warnings on stderr."""
    from imuchar.render.psd import format_spectra

    for warning in spectra.warnings:
        warn(warning)
    click.echo(format_spectra(spectra), nl=False)


@click.command()
@click.argument("log", type=click.Path(dir_okay=True, path_type=str))
@reader_options
@spectrum_options
@click.option("--no-allan", is_flag=True, help="Leave out the Allan fit's N (faster).")
@click.option("--plot", "plot_path", metavar="PATH", help="Write the plot (.png, .svg or .pdf).")
@click.option(
    "--json",
    "json_path",
    metavar="PATH",
    help="Write the spectra and plateaus as JSON (SI); - for stdout.",
)
@click.option(
    "--csv", "csv_path", metavar="PATH", help="Write the spectra as CSV (SI); - for stdout."
)
def psd(
    log: str,
    segment_length: int | None,
    flatness: float,
    no_allan: bool,
    plot_path: str | None,
    json_path: str | None,
    csv_path: str | None,
    **reader: Any,
) -> None:
    """Welch noise spectrum of every axis of LOG, its white-noise plateau and the N it gives.

    The spectra are one-sided (scipy.signal.welch): white noise N shows as 2 N^2, so
    N = sqrt(plateau / 2).  The Allan fit's N of the same log is printed beside it.
    """
    check_outputs([log], {"--json": json_path, "--csv": csv_path, "--plot": plot_path})
    for path in (json_path, csv_path):
        check_output(path)
    check_output(plot_path, PLOT_FORMATS)
    spectra = spectra_of(log, reader, segment_length, flatness, not no_allan)
    echo_spectra(spectra)
    texts: dict[str, str] = {}
    if json_path or csv_path:
        from imuchar.render.psd import spectra_csv, spectra_json_text

        if json_path:
            texts[json_path] = spectra_json_text(spectra, flag_names())
        if csv_path:
            texts[csv_path] = spectra_csv(spectra)

    def figure() -> Any:
        from imuchar.plot.psd import psd_figure

        return psd_figure(spectra)

    write_outputs(texts, plot_path, figure)
