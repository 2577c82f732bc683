"""``imuchar simulate OUT``: a still IMU log with known IEEE 952 noise, and its truth file."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import click

from imuchar.cli.options import DURATION, parse_duration
from imuchar.errors import InputError, OutputError
from imuchar.units import DATASHEET, DEG, HOUR, SI_LABEL, SQRT_HOUR, STANDARD_GRAVITY, TERM_TITLES

F = TypeVar("F", bound=Callable[..., Any])

if TYPE_CHECKING:
    from imuchar.simulate import Departures, Move, NoiseModel, TemperatureProfile

    _NumbersParamType = click.ParamType[tuple[float, ...]]  # generic from click 8.2
else:
    _NumbersParamType = click.ParamType

TRUTH_SCHEMA = "imuchar.truth/1"

# The defaults: a plausible consumer MEMS IMU, the same values as imuchar.simulate's
# CONSUMER_GYRO and CONSUMER_ACCEL (kept here so that --help does not import numpy; a test
# checks that they agree).
DEFAULTS: dict[str, dict[str, float]] = {
    "gyro": {
        "Q": 0.0,
        "N": 0.3 * DEG / SQRT_HOUR,
        "B": 10.0 * DEG / HOUR,
        "K": 50.0 * DEG / HOUR / SQRT_HOUR,
        "R": 0.0,
    },
    "accel": {
        "Q": 0.0,
        "N": 0.05 / SQRT_HOUR,
        "B": 50e-6 * STANDARD_GRAVITY,
        "K": 4e-6 * STANDARD_GRAVITY,
        "R": 0.0,
    },
}
DEFAULT_BIAS: dict[str, tuple[float, float, float]] = {
    "gyro": (0.004, -0.006, 0.002),
    "accel": (0.05, -0.08, 0.03),
}

_FORMAT_BY_SUFFIX = {
    ".csv": "csv", ".parquet": "parquet", ".pq": "parquet", ".mcap": "mcap", ".bag": "bag",
}  # fmt: skip
_MESSAGE_FORMAT = {"mcap": "mcap", "bag": "ros1", "ros2": "ros2"}


def _shown(sensor: str, term: str, value: float) -> str:
    if value == 0.0:
        return "0"
    unit = DATASHEET[sensor][term]
    return f"{value:.4g} = {unit(value):.3g} {unit.label}"


def _sensor_options(sensor: str) -> Callable[[F], F]:
    """``--<sensor>-q`` ... ``--<sensor>-r`` and ``--<sensor>-bias X Y Z``, SI floats."""

    def decorate(func: F) -> F:
        options = []
        for term, value in DEFAULTS[sensor].items():
            title = TERM_TITLES[sensor][term]
            if term == "B":
                title += " (the IEEE coefficient; Allan floor 0.664 B)"
            options.append(
                click.option(
                    f"--{sensor}-{term.lower()}",
                    f"{sensor}_{term}",
                    type=float,
                    default=value,
                    show_default=_shown(sensor, term, value),
                    help=f"{sensor} {term}, {title}, {SI_LABEL[sensor][term]}.",
                )
            )
        unit = "rad/s" if sensor == "gyro" else "m/s^2"
        options.append(
            click.option(
                f"--{sensor}-bias",
                f"{sensor}_bias",
                type=float,
                nargs=3,
                default=DEFAULT_BIAS[sensor],
                show_default=True,
                metavar="X Y Z",
                help=f"{sensor} constant bias, {unit}"
                + (" (gravity is separate)." if sensor == "accel" else "."),
            )
        )
        for option in reversed(options):
            func = option(func)
        return func

    return decorate


class ColonNumbers(_NumbersParamType):
    """A click type for ``A:B[:C]``: numbers (or durations) separated by colons.

    ``kinds`` says what each part is, ``"number"`` (a float) or ``"duration"`` (seconds, as
    :func:`parse_duration` reads them); the first ``required`` parts must be given.
    """

    def __init__(self, metavar: str, kinds: tuple[str, ...], required: int) -> None:
        self.name = metavar
        self.metavar = metavar
        self.kinds = kinds
        self.required = required

    def get_metavar(self, param: click.Parameter, ctx: click.Context | None = None) -> str:
        return self.metavar

    def convert(
        self, value: Any, param: click.Parameter | None, ctx: click.Context | None
    ) -> tuple[float, ...]:
        if isinstance(value, tuple):
            return value
        parts = str(value).split(":")
        if not self.required <= len(parts) <= len(self.kinds):
            self.fail(f"{value!r} is not {self.metavar}", param, ctx)
        result = []
        for part, kind in zip(parts, self.kinds, strict=False):
            try:
                result.append(parse_duration(part) if kind == "duration" else float(part))
            except (InputError, ValueError):
                what = "a duration (60, 90s, 5m)" if kind == "duration" else "a number"
                self.fail(f"{part!r} in {value!r} is not {what}; give {self.metavar}", param, ctx)
        return tuple(result)


class DurationList(_NumbersParamType):
    """A click type for ``T1,T2,...``: durations (seconds) separated by commas."""

    name = "T1,T2,..."

    def convert(
        self, value: Any, param: click.Parameter | None, ctx: click.Context | None
    ) -> tuple[float, ...]:
        if isinstance(value, tuple):
            return value
        try:
            return tuple(parse_duration(part) for part in str(value).split(","))
        except InputError as exc:
            self.fail(str(exc), param, ctx)


def _departure_options(sensor: str) -> Callable[[F], F]:
    """``--<sensor>-tone``, ``-lsb``, ``-gm``, ``-warmup``, ``-tempco``: one sensor's departures."""
    unit = "rad/s" if sensor == "gyro" else "m/s^2"

    def decorate(func: F) -> F:
        options = [
            click.option(
                f"--{sensor}-tone",
                f"{sensor}_tone",
                type=ColonNumbers("HZ:AMPLITUDE[:PHASE]", ("number",) * 3, 2),
                multiple=True,
                help=f"{sensor} tone: frequency Hz, peak amplitude {unit} on every axis, phase "
                "rad (default 0).  Repeatable.",
            ),
            click.option(
                f"--{sensor}-lsb",
                f"{sensor}_lsb",
                type=float,
                default=0.0,
                show_default=True,
                help=f"{sensor} output step, {unit}: samples rounded to its multiples.",
            ),
            click.option(
                f"--{sensor}-gm",
                f"{sensor}_gm",
                type=ColonNumbers("SIGMA:TAU", ("number", "duration"), 2),
                multiple=True,
                help=f"{sensor} Gauss-Markov bias: sd {unit} and correlation time (60, 90s, "
                "5m).  Repeatable.",
            ),
            click.option(
                f"--{sensor}-warmup",
                f"{sensor}_warmup",
                type=ColonNumbers("AMPLITUDE:TAU", ("number", "duration"), 2),
                help=f"{sensor} warm-up: bias offset {unit} on every axis at the start, "
                "decaying as exp(-t/TAU) (60, 90s, 5m).",
            ),
            click.option(
                f"--{sensor}-tempco",
                f"{sensor}_tempco",
                type=ColonNumbers("LINEAR[:QUADRATIC]", ("number", "number"), 1),
                help=f"{sensor} bias per degC ({unit}/degC) and per degC^2 from "
                "--tempco-reference, on every axis; needs --temperature.",
            ),
        ]
        for option in reversed(options):
            func = option(func)
        return func

    return decorate


def _output_path(path: str, what: str) -> Path:
    """Fail before simulating, not after, if ``path`` cannot be written."""
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise OutputError(f"cannot write {what} {path}: folder {folder} does not exist; create it")
    if target.is_dir():
        raise OutputError(f"cannot write {what} {path}: it is a folder; give a file name")
    return target


#: Peak bytes per sample of a simulation (measured: 112 for both sensors, with or without
#: departures; 88 per internal sample with --oversample), with room for the
#: writer's buffers.
_BYTES_PER_SAMPLE = 160


def _check_size(out: str, rate_hz: float, duration_s: float, oversample: int = 1) -> None:
    """Refuse a log too large for the memory (other values are the library's to check)."""
    import math

    if not (math.isfinite(rate_hz) and rate_hz > 0 and duration_s > 0):
        return
    from imuchar.io.memory import available_bytes

    n = rate_hz * duration_s * max(oversample, 1)
    need = n * _BYTES_PER_SAMPLE
    available = available_bytes()
    if available is not None and need > 0.85 * available:
        raise InputError(
            f"cannot simulate {out}: {n:,.0f} samples ({rate_hz * max(oversample, 1):g} Hz for "
            f"{duration_s:g} s) need "
            f"about {need / 1e9:,.3g} GB, and this machine has {available / 1e9:.3g} GB "
            "available; lower --rate or shorten --duration"
        )


@click.command()
@click.argument("out", type=click.Path(dir_okay=False, path_type=str))
@click.option(
    "--rate", "rate_hz", type=float, default=100.0, show_default=True, help="Sample rate, Hz."
)
@click.option(
    "--duration",
    "duration_s",
    type=DURATION,
    default="20m",
    show_default=True,
    help="Record length: 3600 (s), 90s, 20m, 2h, 1h30m.",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of all the noise.")
@_sensor_options("gyro")
@_sensor_options("accel")
@click.option("--no-gravity", is_flag=True, help="Leave out the +9.80665 m/s^2 on accel z.")
@click.option(
    "--lowpass",
    "lowpass_hz",
    type=float,
    help="Both sensors' internal low-pass (Butterworth), -3 dB frequency, Hz.",
)
@click.option(
    "--lowpass-order", type=int, default=2, show_default=True, help="Order of --lowpass, 1-8."
)
@click.option(
    "--oversample",
    type=int,
    default=1,
    show_default=True,
    help="With --lowpass: simulate at this many times --rate, filter, decimate.",
)
@_departure_options("gyro")
@_departure_options("accel")
@click.option(
    "--temperature",
    "temperature_degc",
    type=ColonNumbers("FROM[:TO]", ("number", "number"), 1),
    help="Device temperature, degC: constant, or a linear ramp from FROM to TO over the record.",
)
@click.option(
    "--temperature-sine",
    type=ColonNumbers("AMPLITUDE:PERIOD", ("number", "duration"), 2),
    help="A sinusoid added to --temperature: amplitude degC, period (600, 10m, 1h).",
)
@click.option(
    "--tempco-reference",
    "tempco_reference_degc",
    type=float,
    default=25.0,
    show_default=True,
    help="Temperature at which the --gyro-tempco and --accel-tempco biases are zero, degC.",
)
@click.option(
    "--move-at",
    type=DurationList(),
    help="Turn the IMU at these times (90s,5m,...): between still periods, by --move-angle "
    "about body x, then y, then z, and again.",
)
@click.option(
    "--move-duration",
    "move_duration_s",
    type=DURATION,
    default="2s",
    show_default=True,
    help="Length of each --move-at turn.",
)
@click.option(
    "--move-angle",
    "move_angle_deg",
    type=float,
    default=90.0,
    show_default=True,
    help="Angle of each --move-at turn, deg.",
)
@click.option(
    "--format",
    "fmt",
    type=click.Choice(["csv", "parquet", "mcap", "bag", "ros2"]),
    help="Format of OUT (default: from its suffix, .csv, .parquet, .pq, .mcap, .bag); "
    "ros2 writes a ROS 2 bag folder.",
)
@click.option(
    "--topic",
    default="/imu/data",
    show_default=True,
    help="Message formats: the sensor_msgs/Imu topic.",
)
@click.option(
    "--split-topics",
    nargs=2,
    metavar="GYRO ACCEL",
    help="Message formats: write geometry_msgs/Vector3Stamped on two topics instead.",
)
@click.option(
    "--encoding",
    type=click.Choice(["cdr", "ros1"]),
    default="cdr",
    show_default=True,
    help="MCAP: message encoding.",
)
@click.option(
    "--compression",
    type=click.Choice(["none", "lz4", "zstd", "bz2"]),
    default=None,
    help="MCAP (none, lz4, zstd) or ROS 1 bag (none, lz4, bz2) chunk compression.",
)
@click.option(
    "--storage",
    type=click.Choice(["sqlite3", "mcap"]),
    default="sqlite3",
    show_default=True,
    help="ROS 2 bag storage.",
)
@click.option(
    "--truth",
    "truth_path",
    type=click.Path(dir_okay=False, path_type=str),
    help="Where to write the true terms as JSON (default: OUT.truth.json).",
)
def simulate(
    out: str,
    rate_hz: float,
    duration_s: float,
    seed: int,
    no_gravity: bool,
    lowpass_hz: float | None,
    lowpass_order: int,
    oversample: int,
    temperature_degc: tuple[float, ...] | None,
    temperature_sine: tuple[float, ...] | None,
    tempco_reference_degc: float,
    move_at: tuple[float, ...] | None,
    move_duration_s: float,
    move_angle_deg: float,
    fmt: str | None,
    topic: str,
    split_topics: tuple[str, str] | None,
    encoding: str,
    compression: str | None,
    storage: str,
    truth_path: str | None,
    **terms: Any,
) -> None:
    """Write OUT, a still, level IMU log with known IEEE 952 noise, and its truth file.

    Columns t, gyro_x..z (rad/s), accel_x..z (m/s^2).  The defaults describe a consumer MEMS
    IMU whose Allan deviation shows the -1/2 slope, the floor and the +1/2 rise within 20
    minutes.  Every term is in SI, the same on all axes.  The departures of real sensors
    (--lowpass, --*-tone, --*-lsb, --*-gm, --*-warmup, --temperature with --*-tempco,
    --move-at) are off by default, and the truth file records those asked for.
    """
    target = _output_path(out, "log")
    table_format, write_options = _write_settings(
        out, target, fmt, topic, split_topics, encoding, compression, storage
    )
    truth_target = _output_path(truth_path or out + ".truth.json", "truth file")
    if truth_target.resolve() == target.resolve():
        raise InputError(f"--truth {truth_path} is OUT itself; give the truth file its own name")
    _check_combinations(oversample, lowpass_hz, temperature_degc, temperature_sine, terms)
    _check_size(out, rate_hz, duration_s, oversample)
    departures = {
        sensor: _departures(
            sensor, terms, lowpass_hz, lowpass_order, oversample, tempco_reference_degc
        )
        for sensor in ("gyro", "accel")
    }
    temperature = _temperature(temperature_degc, temperature_sine, duration_s)
    moves = _moves(move_at, move_duration_s, move_angle_deg)
    plan = _Plan(
        rate_hz, duration_s, seed, not no_gravity, _models(terms), departures, temperature, moves
    )
    n_samples = plan.write(target, table_format, write_options, truth_target)
    click.echo(
        f"wrote {out} ({n_samples} samples at {rate_hz:g} Hz, {n_samples / rate_hz:g} s) "
        f"and {truth_target}"
    )


def _write_settings(
    out: str,
    target: Path,
    fmt: str | None,
    topic: str,
    split_topics: tuple[str, str] | None,
    encoding: str,
    compression: str | None,
    storage: str,
) -> tuple[str, dict[str, Any]]:
    """The writer's format for OUT (``--format``, else its suffix) and its keyword arguments;
    :class:`InputError` for an unknown format or an option that does not apply to it."""
    chosen = fmt or _FORMAT_BY_SUFFIX.get(target.suffix.lower())
    if chosen is None:
        raise InputError(
            f"cannot write {out}: unknown format {target.suffix or '(no suffix)'}; name it "
            ".csv, .parquet, .pq, .mcap or .bag, or pass --format csv (or parquet, mcap, bag, "
            "ros2 for a bag folder)"
        )
    write_options: dict[str, Any] = {}
    if chosen in _MESSAGE_FORMAT:
        write_options["topic"] = topic
        if split_topics:
            write_options["gyro_topic"], write_options["accel_topic"] = split_topics
        if chosen == "mcap":
            write_options["encoding"] = encoding
        if chosen == "ros2":
            write_options["storage"] = storage
        if compression is not None:
            allowed = {"mcap": ("none", "lz4", "zstd"), "bag": ("none", "lz4", "bz2")}
            if compression not in allowed.get(chosen, ()):
                raise InputError(
                    f"--compression {compression} does not apply to --format {chosen}; MCAP "
                    "takes none, lz4 or zstd, a ROS 1 bag none, lz4 or bz2"
                )
            write_options["compression"] = compression
    elif split_topics or compression:
        raise InputError("--split-topics and --compression apply to mcap, bag and ros2 output")
    return _MESSAGE_FORMAT.get(chosen, chosen), write_options


def _check_combinations(
    oversample: int,
    lowpass_hz: float | None,
    temperature_degc: tuple[float, ...] | None,
    temperature_sine: tuple[float, ...] | None,
    options: dict[str, Any],
) -> None:
    """Refuse a departure option given without the one it needs (--oversample without
    --lowpass, a --*-tempco or --temperature-sine without --temperature)."""
    if oversample != 1 and lowpass_hz is None:
        raise InputError(f"--oversample {oversample} needs --lowpass HZ, the filter to decimate by")
    if temperature_degc is None:
        for sensor in ("gyro", "accel"):
            if options[f"{sensor}_tempco"] is not None:
                raise InputError(
                    f"--{sensor}-tempco needs --temperature FROM[:TO], the temperature it follows"
                )
        if temperature_sine is not None:
            raise InputError("--temperature-sine needs --temperature FROM[:TO], its mean")


def _models(options: dict[str, Any]) -> dict[str, NoiseModel]:
    """Each sensor's :class:`NoiseModel` from its ``--<sensor>-q`` ... ``-r`` and ``-bias``
    options (SI)."""
    from imuchar.simulate import NoiseModel

    return {
        sensor: NoiseModel(
            quantization=options[f"{sensor}_Q"],
            random_walk=options[f"{sensor}_N"],
            bias_instability=options[f"{sensor}_B"],
            rate_random_walk=options[f"{sensor}_K"],
            rate_ramp=options[f"{sensor}_R"],
            bias=options[f"{sensor}_bias"],
        )
        for sensor in ("gyro", "accel")
    }


@dataclass(frozen=True)
class _Plan:
    """What to simulate, the options turned into the library's arguments: rate, Hz; duration,
    s; the seed; gravity on or off; each sensor's model and departures; the device's
    temperature and moves."""

    rate_hz: float
    duration_s: float
    seed: int
    gravity: bool
    models: dict[str, NoiseModel]
    departures: dict[str, Departures]
    temperature: TemperatureProfile | None
    moves: tuple[Move, ...]

    def write(
        self, target: Path, table_format: str, write_options: dict[str, Any], truth_target: Path
    ) -> int:
        """Simulate, write the log to ``target`` and the truth to ``truth_target`` (JSON,
        :data:`TRUTH_SCHEMA`); the number of samples written."""
        import json

        from imuchar.io import write_log
        from imuchar.io.atomic import atomic_output
        from imuchar.simulate import simulate as simulate_log
        from imuchar.simulate import truth

        log = simulate_log(
            self.rate_hz,
            self.duration_s,
            gyro=self.models["gyro"],
            accel=self.models["accel"],
            gravity=self.gravity,
            seed=self.seed,
            gyro_departures=self.departures["gyro"],
            accel_departures=self.departures["accel"],
            temperature=self.temperature,
            moves=self.moves,
        )
        write_log(log, target, format=table_format, **write_options)  # type: ignore[arg-type]

        n_samples = log.sensors[0].timing.n_samples
        record = {
            "schema": TRUTH_SCHEMA,
            "rate_hz": self.rate_hz,
            "duration_s": n_samples / self.rate_hz,
            "seed": self.seed,
            "gravity_m_s2": STANDARD_GRAVITY if self.gravity else 0.0,
            **truth(
                self.models["gyro"],
                self.models["accel"],
                gyro_departures=self.departures["gyro"],
                accel_departures=self.departures["accel"],
                temperature=self.temperature,
                moves=self.moves,
            ),
        }
        with atomic_output(truth_target) as tmp:
            tmp.write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
        return n_samples


def _departures(
    sensor: str,
    options: dict[str, Any],
    lowpass_hz: float | None,
    order: int,
    oversample: int,
    reference_degc: float,
) -> Departures:
    """One sensor's departures from its options (all off when none is given)."""
    from imuchar.simulate import Departures, GaussMarkov, LowPass, ThermalBias, Tone, Warmup

    warmup = options[f"{sensor}_warmup"]
    tempco = options[f"{sensor}_tempco"]
    return Departures(
        lowpass=None if lowpass_hz is None else LowPass(lowpass_hz, order, oversample),
        tones=tuple(Tone(*tone) for tone in options[f"{sensor}_tone"]),
        lsb=options[f"{sensor}_lsb"],
        gauss_markov=tuple(GaussMarkov(*gm) for gm in options[f"{sensor}_gm"]),
        warmup=None if warmup is None else Warmup(*warmup),
        thermal=None
        if tempco is None
        else ThermalBias(tempco[0], tempco[1] if len(tempco) > 1 else 0.0, reference_degc),
    )


def _temperature(
    degc: tuple[float, ...] | None, sine: tuple[float, ...] | None, duration_s: float
) -> TemperatureProfile | None:
    """``--temperature FROM[:TO]`` (a ramp over the record) and ``--temperature-sine``."""
    from imuchar.simulate import TemperatureProfile

    if degc is None:
        return None
    knots = ((0.0, degc[0]),) if len(degc) == 1 else ((0.0, degc[0]), (duration_s, degc[1]))
    if sine is None:
        return TemperatureProfile(knots)
    return TemperatureProfile(knots, sine_amplitude_degc=sine[0], sine_period_s=sine[1])


def _moves(
    times_s: tuple[float, ...] | None, duration_s: float, angle_deg: float
) -> tuple[Move, ...]:
    """``--move-at``: turns of ``angle_deg`` about body x, y, z in turn."""
    import math

    from imuchar.simulate import Move

    if not times_s:
        return ()
    angle = math.radians(angle_deg)
    axes = ((angle, 0.0, 0.0), (0.0, angle, 0.0), (0.0, 0.0, angle))
    return tuple(
        Move(start, duration_s, axes[index % 3]) for index, start in enumerate(sorted(times_s))
    )
