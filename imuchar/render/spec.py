"""Text renderings of specs, white-noise figures and presets (``imuchar spec``)."""

from __future__ import annotations

from collections.abc import Iterable

from imuchar.notices import Option, OptionNames, python_names
from imuchar.records import SENSORS
from imuchar.spec.conversions import DEFAULT_CONVENTION, WhiteNoiseInput
from imuchar.spec.figures import Figure, sensor_figures, white_noise_figures
from imuchar.spec.model import ImuSpec
from imuchar.spec.presets import PRESETS

CONVENTIONS_NOTE = (
    "conventions: N is the IEEE 952 coefficient, sigma_Allan(tau) = N/sqrt(tau). A two-sided "
    "noise density or PSD is N or N^2 (IEEE 952, Kalibr's continuous noise density, the "
    "datasheet rule ARW = sqrt(PSD)/60); a one-sided one, as scipy.signal.welch returns by "
    "default, is sqrt(2) N or 2 N^2. The bias instability is the Allan floor (a datasheet's "
    "'bias stability'); the IEEE B coefficient is floor / 0.664."
)

_FORM_TITLE = {"walk": "", "density": "noise density", "psd": "PSD", "discrete": ""}


def _wrap(text: str, width: int = 96, indent: str = "") -> list[str]:
    words = text.split()
    lines: list[str] = []
    line = indent
    for word in words:
        if len(line) + len(word) + 1 > width and line.strip():
            lines.append(line.rstrip())
            line = indent + "  "
        line += word + " "
    if line.strip():
        lines.append(line.rstrip())
    return lines


def _number(value: float) -> str:
    return f"{value:.4g}"


def format_figures(figures: Iterable[Figure]) -> list[str]:
    """One line per figure: quantity (once per group), value, unit, convention and note."""
    lines: list[str] = []
    previous = ""
    for f in figures:
        quantity = f.quantity if f.quantity != previous else ""
        previous = f.quantity
        value = ("< " if f.bound else "") + _number(f.value)
        tail = "  ".join(x for x in (f.convention, f.note) if x)
        lines.append(f"  {quantity:<32} {value:>12} {f.unit:<16} {tail}".rstrip())
    return lines


def format_spec(
    spec: ImuSpec, over_s: float | None = None, names: OptionNames = python_names
) -> str:
    """Every known term of both sensors in every unit, with the conventions said.

    Parameters
    ----------
    spec : ImuSpec
    over_s : float or None
        Averaging time of the bias random walk ``BS / sqrt(t)``, s.
    names : OptionNames
        How the hints spell the options they name.
    """
    if spec.rate_hz is not None:
        rate = f"rate {spec.rate_hz:g} Hz"
    else:
        rate = f"no rate ({names(Option('rate_hz', 'HZ', True))} gives the per-sample sigmas)"
    out = [f"{spec.source}: {rate}"]
    out += _wrap(CONVENTIONS_NOTE)
    for note in spec.notes:
        out += _wrap(f"note: {note}")
    for sensor in SENSORS:
        figures = sensor_figures(spec.sensor(sensor), spec.rate_hz, over_s)
        out.append("")
        if not figures:
            out.append(f"{sensor}: no figures")
            continue
        out.append(sensor)
        out += format_figures(figures)
        if over_s is None and spec.sensor(sensor).B is not None:
            over = names(Option("over_s", "100s", True))
            out.append(f"  ({over} gives the bias random walk BS/sqrt(t))")
    return "\n".join(out) + "\n"


def format_white_noise(
    inp: WhiteNoiseInput, rate_hz: float | None = None, names: OptionNames = python_names
) -> str:
    """N of one white-noise figure in every unit, with how the figure was read (``names``
    spells the options the hints name)."""
    if inp.form == "walk":
        how = "a random walk (no spectrum convention)"
    else:
        what = "PSD" if inp.form == "psd" else "noise density"
        law = (
            ("S = N^2" if inp.form == "psd" else "density = N")
            if inp.convention == "two-sided"
            else ("S = 2 N^2" if inp.form == "psd" else "density = sqrt(2) N")
        )
        default = " (the default)" if inp.convention == DEFAULT_CONVENTION else ""
        other = names(Option("convention", "one-sided" if inp.convention == "two-sided"
                             else "two-sided"))  # fmt: skip
        how = f"a {inp.convention} {what}{default}: {law}; {other} reads it the other way"
    out = _wrap(f"{inp.sensor} white noise from {inp.text.strip()}, read as {how}")
    out += _wrap(CONVENTIONS_NOTE)
    out.append("")
    out += format_figures(white_noise_figures(inp.sensor, inp.n, rate_hz))
    if rate_hz is None:
        rate = names(Option("rate_hz", "HZ", True))
        out.append(f"  ({rate} gives the per-sample sigma N sqrt(rate))")
    return "\n".join(out) + "\n"


def format_presets() -> str:
    """The presets: name, source notes."""
    out: list[str] = []
    for name, spec in PRESETS.items():
        out.append(name)
        for note in spec.notes:
            out += _wrap(note, indent="  ")
    return "\n".join(out) + "\n"
