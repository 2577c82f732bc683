"""``imuchar spec``: datasheet figures in every unit, PSD to ARW, a noise spectrum from data."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from imuchar.cli.names import flag_names, text
from imuchar.cli.options import (
    DURATION,
    QuantityType,
    check_output,
    check_outputs,
    write_outputs,
)
from imuchar.cli.psd import echo_spectra, spectra_of, spectrum_options
from imuchar.cli.reader_options import reader_options
from imuchar.errors import InputError

if TYPE_CHECKING:  # the spec modules are imported where they are used
    from imuchar.spec.conversions import WhiteNoiseInput
    from imuchar.spec.model import ImuSpec

# (option, sensor, datasheet term, help): the figures of a datasheet, each a number and a unit.
FIGURES: tuple[tuple[str, str, str, str], ...] = (
    ("--arw", "gyro", "N", "Angle random walk N: '0.2 deg/sqrt(h)' (a noise density such as "
     "'0.004 deg/s/sqrt(Hz)' is read two-sided, = N)."),
    ("--bias-instability", "gyro", "floor", "Gyro bias instability, the Allan floor (a "
     "datasheet's bias stability): '3 deg/h'."),
    ("--rrw", "gyro", "K", "Rate random walk K: '0.5 deg/h/sqrt(h)'."),
    ("--gyro-quantization", "gyro", "Q", "Gyro quantization Q: '1 arcsec'."),
    ("--rate-ramp", "gyro", "R", "Rate ramp R: '1 deg/h^2'."),
    ("--gyro-bias", "gyro", "bias", "Gyro constant bias: '0.1 deg/s'."),
    ("--vrw", "accel", "N", "Velocity random walk N: '0.03 m/s/sqrt(h)' or '60 ug/sqrt(Hz)' "
     "(two-sided)."),
    ("--accel-bias-instability", "accel", "floor", "Accelerometer bias instability, the Allan "
     "floor: '20 ug'."),
    ("--accel-rrw", "accel", "K", "Accelerometer random walk K: '0.01 m/s/h/sqrt(h)'."),
    ("--accel-quantization", "accel", "Q", "Accelerometer quantization Q: '1e-4 m/s'."),
    ("--accel-ramp", "accel", "R", "Accelerometer ramp R: '1e-3 m/s/h^2'."),
    ("--accel-bias", "accel", "bias", "Accelerometer constant bias: '5 mg'."),
)  # fmt: skip


def _exists(path: str) -> bool:
    """Whether ``path`` names something (a name too long for the file system names nothing)."""
    try:
        return Path(path).exists()
    except (OSError, ValueError):
        return False


def _dest(option: str) -> str:
    return "fig_" + option.lstrip("-").replace("-", "_")


def _figure_options(func: Any) -> Any:
    for option, sensor, term, said in reversed(FIGURES):
        kind = QuantityType("B" if term == "floor" else term, sensor)
        func = click.option(option, _dest(option), metavar="QUANTITY", type=kind, help=said)(func)
    return func


@click.command()
@click.argument("spec_file", required=False, type=click.Path(dir_okay=False, path_type=str))
@click.option("--preset", metavar="NAME", help="A device of the lecture notes (--list-presets).")
@click.option("--list-presets", is_flag=True, help="List the presets and their sources.")
@click.option(
    "--from-psd",
    "from_psd",
    metavar="QUANTITY|LOG",
    help="A white-noise figure ('0.0144 (deg/h)^2/Hz', '25 ug/sqrt(Hz)') to show in every "
    "unit, or a log whose Welch spectrum plateau gives N beside the Allan fit's.",
)
@click.option(
    "--one-sided/--two-sided",
    "one_sided",
    default=None,
    help="How --from-psd's PSD or density spreads the power: two-sided (the default; S = N^2, "
    "IEEE 952, Kalibr, datasheets) or one-sided (S = 2 N^2, scipy.signal.welch's default).",
)
@_figure_options
@click.option(
    "--over",
    "over_s",
    type=DURATION,
    metavar="DURATION",
    help="Averaging time of a bias stability, for the bias random walk BS/sqrt(t): 100s, 2m.",
)
@click.option(
    "--json", "json_path", metavar="PATH", help="Write the spec (imuchar.spec/1, SI); - for stdout."
)
@click.option("--kalibr", "kalibr_path", metavar="PATH", help="Write a Kalibr imu.yaml.")
@click.option("--rostopic", default="/imu0", show_default=True, help="rostopic in imu.yaml.")
@reader_options
@spectrum_options
def spec(
    spec_file: str | None,
    preset: str | None,
    list_presets: bool,
    from_psd: str | None,
    one_sided: bool | None,
    over_s: float | None,
    json_path: str | None,
    kalibr_path: str | None,
    rostopic: str,
    segment_length: int | None,
    flatness: float,
    **options: Any,
) -> None:
    """Noise figures in every unit: from a datasheet, a preset, a spec or allan JSON file
    (SPEC_FILE), one PSD or noise density (--from-psd), or the spectrum of a log.

    N is the IEEE 952 coefficient (sigma_Allan(tau) = N/sqrt(tau)); PSDs and densities are
    printed two-sided (S = N^2) and one-sided (S = 2 N^2), each marked.  --rate HZ adds the
    per-sample (discrete) sigmas; for --from-psd LOG it is the reader's rate.
    """
    figures = {o: options.pop(_dest(o)) for o, _, _, _ in FIGURES}
    reader = options
    if list_presets:
        from imuchar.render.spec import format_presets

        click.echo(format_presets(), nl=False)
        return
    check_outputs([spec_file], {"--json": json_path, "--kalibr": kalibr_path}, "spec file")
    for path in (json_path, kalibr_path):
        check_output(path)
    given = [o for o, v in figures.items() if v is not None]
    if from_psd is not None and _exists(from_psd):
        extra = given + [
            name for name, value in (
                ("SPEC_FILE", spec_file), ("--preset", preset), ("--json", json_path),
                ("--kalibr", kalibr_path), ("--over", over_s),
                ("--one-sided/--two-sided", one_sided),
            ) if value is not None
        ]  # fmt: skip
        if extra:
            raise click.UsageError(
                f"--from-psd {from_psd} is a log, and {extra[0]} does not apply to it; "
                "imuchar allan LOG --json gives a spec of a log"
            )
        echo_spectra(spectra_of(from_psd, reader, segment_length, flatness, allan=True))
        return
    used = [k for k, v in reader.items() if v is not None and k != "rate_hz"]
    if used:
        flag = "--" + used[0].replace("_", "-").replace("time-source", "time")
        raise click.UsageError(f"{flag} applies to a log, given as --from-psd LOG")
    rate_hz: float | None = reader["rate_hz"]
    _spec(
        spec_file, preset, from_psd, one_sided, figures, rate_hz, over_s, json_path,
        kalibr_path, rostopic,
    )  # fmt: skip


# The reader's --rate is the spec's rate too: say both.
for _param in spec.params:
    if _param.name == "rate_hz" and isinstance(_param, click.Option):
        _param.help = (
            "Sampling rate, Hz: for the per-sample (discrete) sigmas and Kalibr's "
            "update_rate; for --from-psd LOG, the rate of a log without time stamps."
        )


def _spec(
    spec_file: str | None,
    preset: str | None,
    from_psd: str | None,
    one_sided: bool | None,
    figures: dict[str, str | None],
    rate_hz: float | None,
    over_s: float | None,
    json_path: str | None,
    kalibr_path: str | None,
    rostopic: str,
) -> None:
    """What ``imuchar spec`` shows without a log: the white-noise figure of ``--from-psd`` in
    every form, then the spec (SPEC_FILE or ``--preset``, with the datasheet ``figures`` over
    it) in every unit, and the files asked for; a usage error for options that do not go
    together."""
    from imuchar.render.spec import format_spec, format_white_noise
    from imuchar.spec.datasheet import merge_spec, parse_datasheet
    from imuchar.spec.files import load_spec
    from imuchar.spec.presets import get_preset

    if spec_file is not None and preset is not None:
        raise click.UsageError(f"give SPEC_FILE ({spec_file}) or --preset {preset}, not both")
    if one_sided is not None and from_psd is None:
        raise click.UsageError(
            "--one-sided and --two-sided say how to read --from-psd; give --from-psd too"
        )
    base = load_spec(spec_file) if spec_file else get_preset(preset) if preset else None
    texts = {(s, t): v for o, s, t, _ in FIGURES if (v := figures[o]) is not None}
    names = {(s, t): _dest(o).removeprefix("fig_") for o, s, t, _ in FIGURES}
    values = parse_datasheet(texts, names)  # type: ignore[arg-type]
    white = None
    if from_psd is not None:
        white = _read_from_psd(from_psd, one_sided)
        if (white.sensor, "N") in values:
            option = "--" + names[(white.sensor, "N")].replace("_", "-")
            raise click.UsageError(
                f"--from-psd {from_psd} and {option} both give the {white.sensor} N; give one"
            )
        values[(white.sensor, "N")] = white.n
    if base is None and not values:
        raise click.UsageError(
            "nothing to show: give a spec or allan JSON file, --preset NAME, datasheet figures "
            "(--arw '0.2 deg/sqrt(h)' ...), or --from-psd '0.0144 (deg/h)^2/Hz' (imuchar spec "
            "--help)"
        )
    if white is not None:
        click.echo(format_white_noise(white, rate_hz, flag_names()), nl=False)
    whole = base is not None or len(values) > 1 or json_path or kalibr_path or over_s
    if white is not None and not whole:
        return
    result = merge_spec(base, values, rate_hz=rate_hz)
    if over_s is not None and all(result.sensor(s).B is None for s in ("gyro", "accel")):
        click.echo(
            "imuchar: warning: --over: no bias instability to turn into a bias random walk",
            err=True,
        )
    texts_out = _spec_texts(result, json_path, kalibr_path, rostopic)
    if white is not None:
        click.echo("")
    click.echo(format_spec(result, over_s, flag_names()), nl=False)
    write_outputs(texts_out)


def _read_from_psd(from_psd: str, one_sided: bool | None) -> WhiteNoiseInput:
    """``--from-psd`` read as a white-noise figure (``--one-sided``/``--two-sided`` saying how,
    else two-sided); a text that is not one is a usage error naming the option."""
    from imuchar.spec.conversions import read_white_noise
    from imuchar.spec.quantities import starts_with_number

    convention = None if one_sided is None else "one-sided" if one_sided else "two-sided"
    try:
        return read_white_noise(from_psd, convention)  # type: ignore[arg-type]
    except InputError as exc:
        if not starts_with_number(from_psd):
            raise click.BadParameter(
                f"{from_psd}: no such log file, and not a figure such as "
                "'0.0144 (deg/h)^2/Hz' or '25 ug/sqrt(Hz)'",
                param_hint="--from-psd",
            ) from exc
        raise click.BadParameter(text(exc.message), param_hint="--from-psd") from exc


def _spec_texts(
    result: ImuSpec, json_path: str | None, kalibr_path: str | None, rostopic: str
) -> dict[str, str]:
    """The text of each file asked for, by path: the Kalibr ``imu.yaml`` (a warning on stderr
    for each of its terms that is only an upper bound) and the spec JSON."""
    from imuchar.render.kalibr import spec_kalibr_yaml
    from imuchar.spec.files import spec_to_json_text

    texts_out: dict[str, str] = {}
    if kalibr_path:
        texts_out[kalibr_path] = spec_kalibr_yaml(result, rostopic)
        for sensor, term in (("gyro", "N"), ("gyro", "K"), ("accel", "N"), ("accel", "K")):
            if term in result.sensor(sensor).upper_bounds:  # type: ignore[arg-type]
                click.echo(
                    f"imuchar: warning: {kalibr_path}: the {sensor} {term} is an upper bound "
                    "(not resolved by imuchar allan)",
                    err=True,
                )
    if json_path:
        texts_out[json_path] = spec_to_json_text(result)
    return texts_out
