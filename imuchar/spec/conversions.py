"""Every white-noise form and every term in every datasheet unit: the one table of conversions.

The white noise of a sensor is one number, N, the IEEE 952 random-walk coefficient
(``sigma_Allan(tau) = N / sqrt(tau)``; the integrated angle or velocity wanders as
``N sqrt(t)``).  Datasheets quote it in several forms, and this module converts between them:

- a random walk: ARW in deg/sqrt(h), VRW in m/s/sqrt(h) (N itself, in other units);
- an amplitude spectral density, "noise density": deg/h/sqrt(Hz), deg/s/sqrt(Hz),
  rad/s/sqrt(Hz), ug/sqrt(Hz), mg/sqrt(Hz), m/s^2/sqrt(Hz);
- a power spectral density: (deg/h)^2/Hz, (m/s^2)^2/Hz;
- a discrete per-sample sigma at a sampling rate (Kalibr's discrete noise).

Conventions, from the definitions (and checked in ``tests/spec/test_conversions.py`` with
simulated white noise through :func:`scipy.signal.welch`):

- **Two-sided** (the default): the PSD is spread over frequencies -inf..inf, ``S2 = N^2``.
  This is IEEE 952's ``S_Omega`` (``sigma^2(tau) = 4 int_0^inf S sin^4(pi f tau) / (pi f tau)^2
  df`` gives ``N^2 / tau`` for ``S = N^2``), Kalibr's continuous noise density
  (``E[n(t) n(t')] = sigma_c^2 delta(t - t')``, ``sigma_c = N``), and the lecture's
  ``ARW (deg/sqrt(h)) = sqrt(PSD ((deg/h)^2/Hz)) / 60``.
- **One-sided**: the same power folded onto 0..inf, ``S1 = 2 N^2``: what
  ``scipy.signal.welch`` (``return_onesided=True``, its default), MATLAB's ``pwelch`` and
  spectrum analysers show.
- A noise density is the square root of its PSD: ``N`` two-sided, ``sqrt(2) N`` one-sided.
- White noise sampled at ``rate_hz`` has the per-sample sigma ``sigma_d = N sqrt(rate_hz)``
  (the sample variance of a two-sided ``N^2`` spread over -rate/2..rate/2); a rate random walk
  K has the per-sample step ``sigma_bd = K / sqrt(rate_hz)`` (Kalibr's discrete forms).
- Bias random walk from a bias stability over an averaging time t: ``BRW = BS / sqrt(t)``,
  a figure of the dimension of K (lecture notes).

Everything is SI inside: N in rad/sqrt(s) = rad/s/sqrt(Hz), or m/s/sqrt(s) = m/s^2/sqrt(Hz).
The figures of a spec in every unit (what ``imuchar spec`` shows) are in
:mod:`imuchar.spec.figures`.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Literal

from imuchar.errors import InputError, OptionError
from imuchar.notices import Option, say
from imuchar.records import Sensor
from imuchar.spec.model import FLICKER_FLOOR
from imuchar.units import DEG, HOUR, SQRT_HOUR, STANDARD_GRAVITY, DisplayUnit

#: How a spectral density spreads the power: over -inf..inf, or folded onto 0..inf.
Convention = Literal["two-sided", "one-sided"]
CONVENTIONS: tuple[Convention, ...] = ("two-sided", "one-sided")
#: What a PSD or noise density figure is read as when nobody says.
DEFAULT_CONVENTION: Convention = "two-sided"

#: The PSD per N^2 in each convention.
PSD_PER_N2: dict[Convention, float] = {"two-sided": 1.0, "one-sided": 2.0}

#: The forms of a white-noise figure.
Form = Literal["walk", "density", "psd", "discrete"]

_UG = 1e6 / STANDARD_GRAVITY  # 1 m/s^2 in ug
_MG = 1e3 / STANDARD_GRAVITY  # 1 m/s^2 in mg
_ARCSEC = 3600.0 / DEG  # 1 rad in arcsec

#: The units of each white-noise form, per sensor: the datasheet unit first, SI last.
#: ``per_si`` of a form is per its SI unit: rad/sqrt(s), rad/s/sqrt(Hz), (rad/s)^2/Hz, rad/s
#: (gyro); m/s/sqrt(s), m/s^2/sqrt(Hz), (m/s^2)^2/Hz, m/s^2 (accelerometer).
WHITE_UNITS: dict[Sensor, dict[Form, tuple[DisplayUnit, ...]]] = {
    "gyro": {
        "walk": (
            DisplayUnit("deg/sqrt(h)", SQRT_HOUR / DEG),
            DisplayUnit("deg/sqrt(s)", 1.0 / DEG),
            DisplayUnit("rad/sqrt(s)", 1.0),
        ),
        "density": (
            DisplayUnit("deg/h/sqrt(Hz)", HOUR / DEG),
            DisplayUnit("deg/s/sqrt(Hz)", 1.0 / DEG),
            DisplayUnit("rad/s/sqrt(Hz)", 1.0),
        ),
        "psd": (
            DisplayUnit("(deg/h)^2/Hz", (HOUR / DEG) ** 2),
            DisplayUnit("(deg/s)^2/Hz", (1.0 / DEG) ** 2),
            DisplayUnit("(rad/s)^2/Hz", 1.0),
        ),
        "discrete": (DisplayUnit("deg/s", 1.0 / DEG), DisplayUnit("rad/s", 1.0)),
    },
    "accel": {
        "walk": (DisplayUnit("m/s/sqrt(h)", SQRT_HOUR), DisplayUnit("m/s/sqrt(s)", 1.0)),
        "density": (
            DisplayUnit("ug/sqrt(Hz)", _UG),
            DisplayUnit("mg/sqrt(Hz)", _MG),
            DisplayUnit("m/s^2/sqrt(Hz)", 1.0),
        ),
        "psd": (DisplayUnit("ug^2/Hz", _UG**2), DisplayUnit("(m/s^2)^2/Hz", 1.0)),
        "discrete": (DisplayUnit("mg", _MG), DisplayUnit("m/s^2", 1.0)),
    },
}

#: The units of the other terms (B: both the Allan floor and the IEEE coefficient), and of a
#: discrete random-walk step (``"K_discrete"``), per sensor, the datasheet unit first.
_GYRO_RATE = (DisplayUnit("deg/h", HOUR / DEG), DisplayUnit("deg/s", 1.0 / DEG),
              DisplayUnit("rad/s", 1.0))  # fmt: skip

TERM_UNITS: dict[Sensor, dict[str, tuple[DisplayUnit, ...]]] = {
    "gyro": {
        "Q": (DisplayUnit("deg", 1.0 / DEG), DisplayUnit("arcsec", _ARCSEC),
              DisplayUnit("rad", 1.0)),
        "B": _GYRO_RATE,
        "K": (
            DisplayUnit("deg/h/sqrt(h)", HOUR * SQRT_HOUR / DEG),
            DisplayUnit("deg/s/sqrt(s)", 1.0 / DEG),
            DisplayUnit("rad/s^2/sqrt(Hz)", 1.0),
        ),
        "K_discrete": (DisplayUnit("deg/h", HOUR / DEG), DisplayUnit("rad/s", 1.0)),
        "R": (DisplayUnit("deg/h^2", HOUR**2 / DEG), DisplayUnit("deg/s^2", 1.0 / DEG),
              DisplayUnit("rad/s^2", 1.0)),
        "bias": _GYRO_RATE,
    },
    "accel": {
        "Q": (DisplayUnit("m/s", 1.0), DisplayUnit("mm/s", 1e3)),
        "B": (
            DisplayUnit("ug", _UG), DisplayUnit("mg", _MG), DisplayUnit("m/s/h", HOUR),
            DisplayUnit("m/s^2", 1.0),
        ),
        "K": (
            DisplayUnit("m/s/h/sqrt(h)", HOUR * SQRT_HOUR),
            DisplayUnit("ug/sqrt(s)", _UG),
            DisplayUnit("m/s^3/sqrt(Hz)", 1.0),
        ),
        "K_discrete": (DisplayUnit("ug", _UG), DisplayUnit("m/s^2", 1.0)),
        "R": (DisplayUnit("m/s/h^2", HOUR**2), DisplayUnit("ug/s", _UG),
              DisplayUnit("m/s^3", 1.0)),
        "bias": (DisplayUnit("mg", _MG), DisplayUnit("ug", _UG), DisplayUnit("m/s^2", 1.0)),
    },
}  # fmt: skip


def _convention(convention: str) -> Convention:
    if convention not in CONVENTIONS:
        raise InputError(
            f"unknown spectrum convention {convention!r}; use one of {', '.join(CONVENTIONS)}"
        )
    return convention


def _positive_rate(rate_hz: float) -> float:
    if not (math.isfinite(rate_hz) and rate_hz > 0.0):
        raise InputError(f"rate {rate_hz!r} Hz: a sampling rate must be a number > 0")
    return float(rate_hz)


def psd_from_n(n: float, convention: Convention = DEFAULT_CONVENTION) -> float:
    """The white-noise PSD of a random-walk coefficient.

    Parameters
    ----------
    n : float
        N, rad/sqrt(s) or m/s/sqrt(s).
    convention : {"two-sided", "one-sided"}

    Returns
    -------
    float
        ``N^2`` (two-sided) or ``2 N^2`` (one-sided): (rad/s)^2/Hz or (m/s^2)^2/Hz.
    """
    return PSD_PER_N2[_convention(convention)] * n * n


def n_from_psd(psd: float, convention: Convention = DEFAULT_CONVENTION) -> float:
    """N from a white-noise PSD ((rad/s)^2/Hz or (m/s^2)^2/Hz): ``sqrt(S2)`` or ``sqrt(S1/2)``."""
    if psd < 0.0:
        raise InputError(f"PSD {psd!r}: a power spectral density cannot be negative")
    return math.sqrt(psd / PSD_PER_N2[_convention(convention)])


def density_from_n(n: float, convention: Convention = DEFAULT_CONVENTION) -> float:
    """The noise density (amplitude spectral density) of N: ``N`` or ``sqrt(2) N``, SI."""
    return math.sqrt(PSD_PER_N2[_convention(convention)]) * n


def n_from_density(density: float, convention: Convention = DEFAULT_CONVENTION) -> float:
    """N from a noise density (rad/s/sqrt(Hz) or m/s^2/sqrt(Hz)): ``d`` or ``d / sqrt(2)``."""
    return density / math.sqrt(PSD_PER_N2[_convention(convention)])


def discrete_sigma(n: float, rate_hz: float) -> float:
    """The per-sample sigma of white noise N sampled at ``rate_hz``: ``N sqrt(rate_hz)``.

    Returns
    -------
    float
        rad/s or m/s^2 (Kalibr's discrete noise density ``sigma_d = sigma_c / sqrt(dt)``).
    """
    return n * math.sqrt(_positive_rate(rate_hz))


def n_from_discrete_sigma(sigma: float, rate_hz: float) -> float:
    """N from a per-sample sigma (rad/s or m/s^2) at ``rate_hz``: ``sigma / sqrt(rate_hz)``."""
    return sigma / math.sqrt(_positive_rate(rate_hz))


def discrete_random_walk(k: float, rate_hz: float) -> float:
    """The per-sample step of a rate random walk K at ``rate_hz``: ``K / sqrt(rate_hz)``.

    Returns
    -------
    float
        rad/s or m/s^2 (Kalibr's discrete random walk ``sigma_bd = sigma_b sqrt(dt)``).
    """
    return k / math.sqrt(_positive_rate(rate_hz))


def k_from_discrete_random_walk(step: float, rate_hz: float) -> float:
    """K from a per-sample random-walk step at ``rate_hz``: ``step sqrt(rate_hz)``."""
    return step * math.sqrt(_positive_rate(rate_hz))


def bias_random_walk(stability: float, over_s: float) -> float:
    """The bias random walk that moves the bias by ``stability`` in ``over_s``: BS / sqrt(t).

    Parameters
    ----------
    stability : float
        Bias stability, rad/s or m/s^2.
    over_s : float
        The averaging (or specified) time, s; > 0.

    Returns
    -------
    float
        rad/s/sqrt(s) or m/s^2/sqrt(s) (the dimension of K).
    """
    if not (math.isfinite(over_s) and over_s > 0.0):
        raise OptionError("over_s", over_s, "the time of a bias stability must be > 0 s")
    return stability / math.sqrt(over_s)


def b_from_floor(floor: float) -> float:
    """The IEEE B coefficient of a bias-instability Allan floor: ``floor / 0.664``."""
    return floor / FLICKER_FLOOR


def floor_from_b(b: float) -> float:
    """The Allan floor of an IEEE B coefficient: ``0.664 B``."""
    return FLICKER_FLOOR * b


def _white_unit(sensor: Sensor, form: Form, unit: str) -> DisplayUnit:
    units = WHITE_UNITS[sensor][form]
    for u in units:
        if u.label == unit:
            return u
    raise InputError(
        f"{unit!r} is not a {sensor} {form} unit here; use one of "
        f"{', '.join(u.label for u in units)}"
    )


def _needs(form: Form, convention: Convention | None, rate_hz: float | None) -> Convention:
    if form == "discrete" and rate_hz is None:
        raise InputError("a per-sample sigma needs the sampling rate (rate_hz)")
    if form in ("density", "psd"):
        return _convention(convention or DEFAULT_CONVENTION)
    if convention is not None:
        raise InputError(f"a {form} figure has no spectrum convention; give convention=None")
    return DEFAULT_CONVENTION


def white_noise_n(
    value: float,
    sensor: Sensor,
    form: Form,
    unit: str,
    convention: Convention | None = None,
    rate_hz: float | None = None,
) -> float:
    """N (SI) of a white-noise figure given in a unit of :data:`WHITE_UNITS`.

    Parameters
    ----------
    value : float
        The figure, in ``unit``.
    sensor : {"gyro", "accel"}
    form : {"walk", "density", "psd", "discrete"}
    unit : str
        A label of ``WHITE_UNITS[sensor][form]``, e.g. ``"deg/h/sqrt(Hz)"``.
    convention : {"two-sided", "one-sided"} or None
        For a density or a PSD (default two-sided); ``None`` for the other forms.
    rate_hz : float or None
        For a per-sample sigma.

    Returns
    -------
    float
        N, rad/sqrt(s) or m/s/sqrt(s).
    """
    side = _needs(form, convention, rate_hz)
    si = value / _white_unit(sensor, form, unit).per_si
    if form == "density":
        return n_from_density(si, side)
    if form == "psd":
        return n_from_psd(si, side)
    if form == "discrete":
        assert rate_hz is not None
        return n_from_discrete_sigma(si, rate_hz)
    return si


def white_noise_value(
    n: float,
    sensor: Sensor,
    form: Form,
    unit: str,
    convention: Convention | None = None,
    rate_hz: float | None = None,
) -> float:
    """A white-noise figure of N (SI) in a unit of :data:`WHITE_UNITS` (the inverse of
    :func:`white_noise_n`, same parameters)."""
    side = _needs(form, convention, rate_hz)
    if form == "density":
        si = density_from_n(n, side)
    elif form == "psd":
        si = psd_from_n(n, side)
    elif form == "discrete":
        assert rate_hz is not None
        si = discrete_sigma(n, rate_hz)
    else:
        si = n
    return si * _white_unit(sensor, form, unit).per_si


# --- reading one white-noise figure --------------------------------------------------------

_HERTZ = re.compile(r"hz|hertz", re.IGNORECASE)
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


@dataclass(frozen=True)
class WhiteNoiseInput:
    """A white-noise figure read from text, and the N it gives.

    Attributes
    ----------
    text : str
        As given.
    sensor : {"gyro", "accel"}
        From the dimension: an angle makes it a gyro figure, a length an accelerometer's.
    form : {"walk", "density", "psd"}
        A random walk (deg/sqrt(h), m/s/sqrt(h)), a noise density (a unit with Hz), a PSD.
    convention : {"two-sided", "one-sided"} or None
        How the density or PSD was read; ``None`` for a random walk, which has no sides.
    value_si : float
        The figure in its form's SI unit (rad/sqrt(s), rad/s/sqrt(Hz), (rad/s)^2/Hz; or the
        accelerometer's).
    n : float
        N, rad/sqrt(s) or m/s/sqrt(s).
    """

    text: str
    sensor: Sensor
    form: Form
    convention: Convention | None
    value_si: float
    n: float


def read_white_noise(text: str, convention: Convention | None = None) -> WhiteNoiseInput:
    """Read a white-noise figure of either sensor: a PSD, a noise density or a random walk.

    Parameters
    ----------
    text : str
        E.g. ``"0.0144 (deg/h)^2/Hz"``, ``"0.12 deg/h/sqrt(Hz)"``, ``"25 ug/sqrt(Hz)"``,
        ``"1e-9 (m/s^2)^2/Hz"``, ``"0.2 deg/sqrt(h)"``.
    convention : {"two-sided", "one-sided"} or None
        How to read a PSD or a noise density; ``None`` means :data:`DEFAULT_CONVENTION`
        (two-sided, ``S = N^2``).

    Returns
    -------
    WhiteNoiseInput

    Raises
    ------
    InputError
        If the text is not a figure of white noise of either sensor (the message says what
        it is), is negative, or a convention is given for a random walk (which has none).
    """
    from imuchar.spec.quantities import NegativeQuantityError, describe, parse_quantity

    candidates: tuple[tuple[Sensor, Literal["psd", "N"]], ...] = (
        ("gyro", "psd"), ("gyro", "N"), ("accel", "psd"), ("accel", "N"),
    )  # fmt: skip
    for sensor, kind in candidates:
        try:
            value = parse_quantity(text, kind, sensor)
        except NegativeQuantityError:
            raise
        except InputError:
            continue
        form: Form = "psd" if kind == "psd" else "density" if _HERTZ.search(text) else "walk"
        if form == "walk":
            if convention is not None:
                problem = "a random walk has no sides"
                raise OptionError(
                    "convention", convention, problem, message=say(
                        "{text} is a random walk, which has no sides; {option} applies to a "
                        "PSD or a noise density (a unit with Hz)", text=text.strip(),
                        option=Option("convention"))
                )  # fmt: skip
            return WhiteNoiseInput(text, sensor, form, None, value, value)
        chosen = _convention(convention or DEFAULT_CONVENTION)
        n = n_from_psd(value, chosen) if form == "psd" else n_from_density(value, chosen)
        return WhiteNoiseInput(text, sensor, form, chosen, value, n)
    what = describe(text)  # raises the parse error itself when the text is not a quantity
    match = _NUMBER.match(text.strip())
    number = match.group(0) if match else "1"
    raise InputError(
        f"{text.strip()} is {what}; a white-noise figure needs a PSD ({number} (deg/h)^2/Hz, "
        f"{number} (m/s^2)^2/Hz), a noise density ({number} deg/h/sqrt(Hz), {number} "
        f"ug/sqrt(Hz)) or a random walk ({number} deg/sqrt(h), {number} m/s/sqrt(h))"
    )


def plateau_units(sensor: Sensor | None) -> tuple[DisplayUnit, DisplayUnit]:
    """(PSD unit, N unit) to show a sensor's plateau in: datasheet units, SI without a sensor."""
    if sensor is None:
        return DisplayUnit("SI^2/Hz", 1.0), DisplayUnit("SI/sqrt(Hz)", 1.0)
    return WHITE_UNITS[sensor]["psd"][0], WHITE_UNITS[sensor]["walk"][0]
