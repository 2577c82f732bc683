"""``imuchar allan LOG``: Allan deviation and IEEE 952 terms of every axis."""

from __future__ import annotations

from typing import Any

import click

from imuchar.allan.names import ESTIMATORS
from imuchar.cli.reader_options import reader_kwargs, reader_options
from imuchar.errors import InputError

PLOT_FORMATS = ("png", "svg", "pdf")


def parse_taus(text: str) -> Any:
    """``octave``, ``decade``, ``all``, an integer (points per decade) or taus in s."""
    text = text.strip()
    if text in ("octave", "decade", "all"):
        return text
    if text.isdigit():
        return int(text)
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InputError(
            f"--taus {text!r} is not a grid; use octave, decade, all, a number of points per "
            "decade, or comma-separated taus in seconds such as 0.1,1,10"
        ) from None
    if not values or any(v <= 0 for v in values):
        raise InputError(f"--taus {text!r}: taus must be positive seconds, such as 0.1,1,10")
    return values


def _check_output(path: str | None, suffixes: tuple[str, ...] | None = None) -> None:
    """Fail before the work, not after it, if an output cannot be written."""
    from pathlib import Path

    if path is None:
        return
    target = Path(path)
    if suffixes is not None and target.suffix.lower().lstrip(".") not in suffixes:
        raise InputError(
            f"cannot write plot {path}: unknown format {target.suffix or '(none)'}; "
            f"use a name ending in {', '.join('.' + s for s in suffixes)}"
        )
    folder = target.parent
    if not folder.is_dir():
        raise InputError(f"cannot write {path}: folder {folder} does not exist; create it first")
    if target.is_dir():
        raise InputError(f"cannot write {path}: it is a folder; give a file name")


@click.command()
@click.argument("log", type=click.Path(dir_okay=True, path_type=str))
@reader_options
@click.option(
    "--estimator",
    type=click.Choice(ESTIMATORS),
    default="overlapping",
    show_default=True,
    help="NIST SP 1065 estimator of the curve.",
)
@click.option(
    "--taus",
    "taus_text",
    default="octave",
    show_default=True,
    help="Tau grid: octave, decade, all, N points per decade, or taus in s (0.1,1,10).",
)
@click.option(
    "--fit",
    "method",
    type=click.Choice(["lsq", "slopes"]),
    default="lsq",
    show_default=True,
    help="Noise terms by weighted least squares of the IEEE 952 model, or by its slopes.",
)
@click.option(
    "--confidence",
    type=click.FloatRange(0.0, 1.0, min_open=True, max_open=True),
    default=0.683,
    show_default=True,
    help="Two-sided level of the confidence intervals.",
)
@click.option(
    "--gaps",
    type=click.Choice(["segments", "longest", "join"]),
    default="segments",
    show_default=True,
    help="Gaps in the time stamps: pool the contiguous segments, use the longest alone, or "
    "join the samples as if contiguous.",
)
@click.option(
    "--outliers",
    type=click.Choice(["keep", "remove"]),
    default="keep",
    show_default=True,
    help="Single-sample spikes are reported; remove replaces each by the mean of its "
    "neighbours before the analysis.",
)
@click.option(
    "--json", "json_path", metavar="PATH", help="Write the curves and terms as JSON (SI)."
)
@click.option("--csv", "csv_path", metavar="PATH", help="Write the curves as CSV.")
@click.option("--plot", "plot_path", metavar="PATH", help="Write the plot (.png, .svg or .pdf).")
@click.option("--kalibr", "kalibr_path", metavar="PATH", help="Write a Kalibr imu.yaml.")
@click.option("--rostopic", default="/imu0", show_default=True, help="rostopic in imu.yaml.")
def allan(
    log: str,
    estimator: str,
    taus_text: str,
    method: str,
    confidence: float,
    gaps: str,
    outliers: str,
    json_path: str | None,
    csv_path: str | None,
    plot_path: str | None,
    kalibr_path: str | None,
    rostopic: str,
    **reader: Any,
) -> None:
    """Allan deviation, confidence intervals and IEEE 952 noise terms of every axis of LOG.

    Prints a table per channel (datasheet units beside SI); warnings go to stderr.
    """
    from imuchar.io import read_log

    taus = parse_taus(taus_text)
    for path in (json_path, csv_path, kalibr_path):
        _check_output(path)
    _check_output(plot_path, PLOT_FORMATS)
    data = read_log(log, **reader_kwargs(reader))

    from imuchar.analysis import analyse_log
    from imuchar.atomic import atomic_output
    from imuchar.report import (
        curves_csv,
        format_table,
        kalibr_bounds,
        kalibr_yaml,
        to_json_text,
    )

    if kalibr_path:
        missing = [s for s in ("gyro", "accel") if getattr(data, s) is None]
        if missing:
            raise InputError(
                f"cannot write {kalibr_path}: {log} has no {missing[0]} samples, and Kalibr's "
                "imu.yaml needs both sensors; leave out --kalibr"
            )
    analysis = analyse_log(
        data,
        estimator=estimator,  # type: ignore[arg-type]
        taus=taus,
        method=method,  # type: ignore[arg-type]
        confidence=confidence,
        gaps=gaps,  # type: ignore[arg-type]
        outliers=outliers,  # type: ignore[arg-type]
    )
    texts: dict[str, str] = {}
    if kalibr_path:
        texts[kalibr_path] = kalibr_yaml(analysis, rostopic)
        for key in kalibr_bounds(analysis):
            click.echo(
                f"imuchar: warning: {kalibr_path}: {key} is an upper bound (no axis resolves "
                "it); record for longer to measure it",
                err=True,
            )
    if json_path:
        texts[json_path] = to_json_text(analysis)
    if csv_path:
        texts[csv_path] = curves_csv(analysis)
    for warning in analysis.warnings:
        click.echo(f"imuchar: warning: {warning}", err=True)
    click.echo(format_table(analysis), nl=False)
    for path, text in texts.items():
        with atomic_output(path) as tmp:
            tmp.write_text(text, encoding="utf-8")
    if plot_path:
        from imuchar.plot.allan import allan_figure, save_figure

        fig = allan_figure(analysis)
        with atomic_output(plot_path) as tmp:
            save_figure(fig, str(tmp), plot_path.rsplit(".", 1)[-1].lower())
