"""imuchar.spec.conversions against hand computations from the definitions, pint, and
simulated white noise through scipy.signal.welch.

The expected values are written out from the definitions (1 deg = pi/180 rad, 1 h = 3600 s,
so 1/sqrt(s) = 60/sqrt(h); g = 9.80665 m/s^2; two-sided S = N^2, one-sided S = 2 N^2;
sigma_d = N sqrt(rate), sigma_bd = K / sqrt(rate); BRW = BS / sqrt(t)), not taken from the
module's tables.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pint
import pytest
from scipy.signal import welch

from imuchar.errors import InputError
from imuchar.simulate import NoiseModel, simulate
from imuchar.spec.conversions import (
    CONVENTIONS,
    TERM_UNITS,
    WHITE_UNITS,
    b_from_floor,
    bias_random_walk,
    density_from_n,
    discrete_random_walk,
    discrete_sigma,
    floor_from_b,
    k_from_discrete_random_walk,
    n_from_density,
    n_from_discrete_sigma,
    n_from_psd,
    psd_from_n,
    read_white_noise,
    white_noise_n,
    white_noise_value,
)
from imuchar.spec.figures import sensor_figures, white_noise_figures
from imuchar.spec.model import SensorSpec

RAD = math.pi / 180.0  # 1 deg in rad
G = 9.80665
ROOT2 = math.sqrt(2.0)

# (sensor, from form, unit, convention, value, to form, unit, convention, rate, expected)
VECTORS = [
    # The lecture's rule: ARW (deg/sqrt(h)) = sqrt(PSD ((deg/h)^2/Hz)) / 60, two-sided.
    ("gyro", "psd", "(deg/h)^2/Hz", "two-sided", 0.0144, "walk", "deg/sqrt(h)", None, None,
     math.sqrt(0.0144) / 60),
    # The same figure read as one-sided holds twice the power per Hz: N = sqrt(S / 2).
    ("gyro", "psd", "(deg/h)^2/Hz", "one-sided", 0.0144, "walk", "deg/sqrt(h)", None, None,
     math.sqrt(0.0144 / 2) / 60),
    # ARW (deg/sqrt(h)) = FFT (deg/h/sqrt(Hz)) / 60.
    ("gyro", "density", "deg/h/sqrt(Hz)", "two-sided", 0.12, "walk", "deg/sqrt(h)", None, None,
     0.12 / 60),
    ("gyro", "walk", "deg/sqrt(h)", None, 0.2, "walk", "rad/sqrt(s)", None, None,
     0.2 * RAD / 60),
    # Kalibr's continuous gyroscope_noise_density is N in rad/s/sqrt(Hz).
    ("gyro", "walk", "deg/sqrt(h)", None, 0.2, "density", "rad/s/sqrt(Hz)", "two-sided", None,
     0.2 * RAD / 60),
    ("gyro", "walk", "deg/sqrt(h)", None, 0.2, "density", "deg/s/sqrt(Hz)", "two-sided", None,
     0.2 / 60),
    ("gyro", "walk", "deg/sqrt(h)", None, 0.2, "density", "deg/h/sqrt(Hz)", "two-sided", None,
     0.2 * 60),
    ("gyro", "walk", "deg/sqrt(h)", None, 0.2, "density", "deg/h/sqrt(Hz)", "one-sided", None,
     0.2 * 60 * ROOT2),
    ("gyro", "walk", "deg/sqrt(h)", None, 0.2, "psd", "(deg/h)^2/Hz", "two-sided", None,
     (0.2 * 60) ** 2),
    ("gyro", "walk", "deg/sqrt(h)", None, 0.2, "psd", "(deg/h)^2/Hz", "one-sided", None,
     2 * (0.2 * 60) ** 2),
    ("gyro", "walk", "deg/sqrt(s)", None, 0.075, "walk", "deg/sqrt(h)", None, None,
     0.075 * 60),  # Xsens MTx in the lecture: 0.075 deg/sqrt(s) = 4.5 deg/sqrt(h)
    # Discrete: sigma_d = N sqrt(rate).
    ("gyro", "walk", "deg/sqrt(h)", None, 0.2, "discrete", "deg/s", None, 200.0,
     0.2 / 60 * math.sqrt(200)),
    ("gyro", "density", "rad/s/sqrt(Hz)", "two-sided", 1.6968e-4, "discrete", "rad/s", None,
     200.0, 1.6968e-4 * math.sqrt(200)),
    ("gyro", "discrete", "rad/s", None, 0.01, "walk", "deg/sqrt(h)", None, 100.0,
     0.01 / math.sqrt(100) / RAD * 60),
    ("gyro", "density", "deg/s/sqrt(Hz)", "one-sided", 0.005, "walk", "deg/sqrt(h)", None, None,
     0.005 / ROOT2 * 60),
    ("gyro", "psd", "(rad/s)^2/Hz", "one-sided", 2e-8, "density", "rad/s/sqrt(Hz)", "two-sided",
     None, 1e-4),
    ("gyro", "density", "rad/s/sqrt(Hz)", "one-sided", ROOT2 * 1e-4, "psd", "(rad/s)^2/Hz",
     "two-sided", None, 1e-8),
    # Accelerometer: VRW (m/s/sqrt(h)) = 60 x density (m/s^2/sqrt(Hz)).
    ("accel", "density", "ug/sqrt(Hz)", "two-sided", 25.0, "walk", "m/s/sqrt(h)", None, None,
     25e-6 * G * 60),
    ("accel", "density", "ug/sqrt(Hz)", "one-sided", 25.0, "walk", "m/s/sqrt(h)", None, None,
     25e-6 * G / ROOT2 * 60),
    ("accel", "density", "mg/sqrt(Hz)", "two-sided", 0.1, "walk", "m/s/sqrt(h)", None, None,
     0.1e-3 * G * 60),
    ("accel", "psd", "(m/s^2)^2/Hz", "two-sided", 1e-6, "walk", "m/s/sqrt(h)", None, None,
     1e-3 * 60),
    ("accel", "psd", "(m/s^2)^2/Hz", "one-sided", 2e-6, "walk", "m/s/sqrt(h)", None, None,
     1e-3 * 60),
    ("accel", "psd", "ug^2/Hz", "two-sided", 2500.0, "density", "m/s^2/sqrt(Hz)", "two-sided",
     None, 50e-6 * G),
    ("accel", "walk", "m/s/sqrt(h)", None, 0.03, "density", "m/s^2/sqrt(Hz)", "two-sided", None,
     0.03 / 60),
    ("accel", "walk", "m/s/sqrt(h)", None, 0.03, "density", "ug/sqrt(Hz)", "two-sided", None,
     0.03 / 60 / G * 1e6),
    ("accel", "walk", "m/s/sqrt(h)", None, 0.03, "density", "ug/sqrt(Hz)", "one-sided", None,
     0.03 / 60 / G * 1e6 * ROOT2),
    ("accel", "walk", "m/s/sqrt(h)", None, 0.03, "discrete", "mg", None, 200.0,
     0.03 / 60 * math.sqrt(200) / G * 1e3),
    ("accel", "density", "m/s^2/sqrt(Hz)", "two-sided", 2.0e-3, "discrete", "m/s^2", None, 200.0,
     2.0e-3 * math.sqrt(200)),
    ("accel", "discrete", "m/s^2", None, 0.02, "walk", "m/s/sqrt(s)", None, 100.0,
     0.02 / 10),
]  # fmt: skip


@pytest.mark.parametrize("vector", VECTORS, ids=lambda v: f"{v[0]}:{v[2]}->{v[6]}")
def test_hand_vectors_both_directions(vector: tuple) -> None:  # type: ignore[type-arg]
    sensor, f_form, f_unit, f_conv, value, t_form, t_unit, t_conv, rate, expected = vector
    n = white_noise_n(value, sensor, f_form, f_unit, f_conv, rate)
    assert white_noise_value(n, sensor, t_form, t_unit, t_conv, rate) == pytest.approx(
        expected, rel=1e-12
    )
    back = white_noise_n(expected, sensor, t_form, t_unit, t_conv, rate)
    assert white_noise_value(back, sensor, f_form, f_unit, f_conv, rate) == pytest.approx(
        value, rel=1e-12
    )


def test_the_vector_table_covers_what_the_issue_asks() -> None:
    assert len(VECTORS) >= 20
    assert {v[0] for v in VECTORS} == {"gyro", "accel"}
    conventions = {v[3] for v in VECTORS} | {v[7] for v in VECTORS}
    assert {"one-sided", "two-sided"} <= conventions
    assert any(v[1] == "discrete" for v in VECTORS) and any(v[5] == "discrete" for v in VECTORS)


def _all_units(sensor: str) -> list[tuple[str, str, str | None]]:
    out: list[tuple[str, str, str | None]] = []
    for form, units in WHITE_UNITS[sensor].items():  # type: ignore[index]
        sides = CONVENTIONS if form in ("density", "psd") else (None,)
        out += [(form, u.label, side) for u in units for side in sides]
    return out


@pytest.mark.parametrize("sensor", ["gyro", "accel"])
def test_round_trip_every_pair_of_units(sensor: str) -> None:
    units = _all_units(sensor)
    rate = 250.0
    n0 = 3.7e-4
    values = {u: white_noise_value(n0, sensor, *u, rate) for u in units}  # type: ignore[arg-type]
    for a, b in itertools.permutations(units, 2):
        n = white_noise_n(values[a], sensor, *a, rate)  # type: ignore[arg-type]
        in_b = white_noise_value(n, sensor, *b, rate)  # type: ignore[arg-type]
        assert in_b == pytest.approx(values[b], rel=1e-12)
        n_back = white_noise_n(in_b, sensor, *b, rate)  # type: ignore[arg-type]
        assert white_noise_value(n_back, sensor, *a, rate) == pytest.approx(  # type: ignore[arg-type]
            values[a], rel=1e-12
        )


# --- factors against pint ----------------------------------------------------------------

UREG = pint.UnitRegistry()
UREG.define("ug_0 = 1e-6 * g_0")
UREG.define("mg_0 = 1e-3 * g_0")

PINT_SI = {
    ("gyro", "walk"): "rad / s**0.5", ("gyro", "density"): "rad / s / Hz**0.5",
    ("gyro", "psd"): "rad**2 / s**2 / Hz", ("gyro", "discrete"): "rad / s",
    ("accel", "walk"): "m / s**1.5", ("accel", "density"): "m / s**2 / Hz**0.5",
    ("accel", "psd"): "m**2 / s**4 / Hz", ("accel", "discrete"): "m / s**2",
}  # fmt: skip
PINT_TERM_SI = {
    ("gyro", "Q"): "rad", ("gyro", "B"): "rad/s", ("gyro", "K"): "rad / s**2 / Hz**0.5",
    ("gyro", "K_discrete"): "rad/s", ("gyro", "R"): "rad/s**2", ("gyro", "bias"): "rad/s",
    ("accel", "Q"): "m/s", ("accel", "B"): "m/s**2", ("accel", "K"): "m / s**3 / Hz**0.5",
    ("accel", "K_discrete"): "m/s**2", ("accel", "R"): "m/s**3", ("accel", "bias"): "m/s**2",
}  # fmt: skip


PINT_LABEL = {
    "deg/sqrt(h)": "degree / hour**0.5", "deg/sqrt(s)": "degree / s**0.5",
    "rad/sqrt(s)": "rad / s**0.5", "deg/h/sqrt(Hz)": "degree / hour / Hz**0.5",
    "deg/s/sqrt(Hz)": "degree / s / Hz**0.5", "rad/s/sqrt(Hz)": "rad / s / Hz**0.5",
    "(deg/h)^2/Hz": "degree**2 / hour**2 / Hz", "(deg/s)^2/Hz": "degree**2 / s**2 / Hz",
    "(rad/s)^2/Hz": "rad**2 / s**2 / Hz", "deg/s": "degree / s", "rad/s": "rad / s",
    "m/s/sqrt(h)": "m / s / hour**0.5", "m/s/sqrt(s)": "m / s**1.5",
    "ug/sqrt(Hz)": "ug_0 / Hz**0.5", "mg/sqrt(Hz)": "mg_0 / Hz**0.5",
    "m/s^2/sqrt(Hz)": "m / s**2 / Hz**0.5", "ug^2/Hz": "ug_0**2 / Hz",
    "(m/s^2)^2/Hz": "m**2 / s**4 / Hz", "mg": "mg_0", "m/s^2": "m / s**2",
    "deg": "degree", "arcsec": "arcsecond", "rad": "rad", "deg/h": "degree / hour",
    "deg/h/sqrt(h)": "degree / hour**1.5", "deg/s/sqrt(s)": "degree / s**1.5",
    "rad/s^2/sqrt(Hz)": "rad / s**2 / Hz**0.5", "deg/h^2": "degree / hour**2",
    "deg/s^2": "degree / s**2", "rad/s^2": "rad / s**2", "m/s": "m / s", "mm/s": "mm / s",
    "ug": "ug_0", "m/s/h": "m / s / hour", "m/s/h/sqrt(h)": "m / s / hour**1.5",
    "ug/sqrt(s)": "ug_0 / s**0.5", "m/s^3/sqrt(Hz)": "m / s**3 / Hz**0.5",
    "m/s/h^2": "m / s / hour**2", "ug/s": "ug_0 / s", "m/s^3": "m / s**3",
}  # fmt: skip


def _pint_unit(label: str) -> str:
    return PINT_LABEL[label]


@pytest.mark.parametrize(
    ("sensor", "form", "label"),
    [(s, f, u.label) for s in WHITE_UNITS for f, us in WHITE_UNITS[s].items() for u in us],  # type: ignore[index]
)
def test_white_unit_factors_match_pint(sensor: str, form: str, label: str) -> None:
    unit = next(u for u in WHITE_UNITS[sensor][form] if u.label == label)  # type: ignore[index]
    one_si = UREG.Quantity(1.0, PINT_SI[(sensor, form)])
    assert one_si.to(_pint_unit(label)).magnitude == pytest.approx(unit.per_si, rel=1e-12)


@pytest.mark.parametrize(
    ("sensor", "term", "label"),
    [(s, t, u.label) for s in TERM_UNITS for t, us in TERM_UNITS[s].items() for u in us],  # type: ignore[index]
)
def test_term_unit_factors_match_pint(sensor: str, term: str, label: str) -> None:
    unit = next(u for u in TERM_UNITS[sensor][term] if u.label == label)  # type: ignore[index]
    one_si = UREG.Quantity(1.0, PINT_TERM_SI[(sensor, term)])
    assert one_si.to(_pint_unit(label)).magnitude == pytest.approx(unit.per_si, rel=1e-12)


# --- the factor of two, from simulated white noise ---------------------------------------


def test_welch_one_sided_is_2n2_and_two_sided_is_n2() -> None:
    n, rate = 2e-3, 100.0
    log = simulate(rate, 1200.0, gyro=NoiseModel(random_walk=n), accel=None, seed=11)
    assert log.gyro is not None
    y = log.gyro.data[:, 0]
    _, one = welch(y, fs=rate, nperseg=1024)
    _, two = welch(y, fs=rate, nperseg=1024, return_onesided=False)
    # 117 segments x 512 bins: the mean of the bins has a standard error well under 1 %.
    one_level = float(np.mean(one[1:-1]))
    two_level = float(np.mean(two))
    assert one_level == pytest.approx(psd_from_n(n, "one-sided"), rel=0.02)
    assert two_level == pytest.approx(psd_from_n(n, "two-sided"), rel=0.02)
    assert n_from_psd(one_level, "one-sided") == pytest.approx(n, rel=0.01)
    assert n_from_psd(two_level, "two-sided") == pytest.approx(n, rel=0.01)
    # And the Allan variance of the same samples at tau = 1 s is N^2 (the definition of N).
    m = int(rate)
    means = y[: (y.size // m) * m].reshape(-1, m).mean(axis=1)
    avar = 0.5 * float(np.mean(np.diff(means) ** 2))
    assert math.sqrt(avar) == pytest.approx(n, rel=0.05)


def test_discrete_sigma_is_the_sample_sd_of_white_noise() -> None:
    n, rate = 1e-3, 400.0
    log = simulate(rate, 250.0, gyro=NoiseModel(random_walk=n), accel=None, seed=12)
    assert log.gyro is not None
    sd = float(np.std(log.gyro.data[:, 0]))
    assert sd == pytest.approx(discrete_sigma(n, rate), rel=0.01)  # sd of sd: 0.1 %
    assert n_from_discrete_sigma(sd, rate) == pytest.approx(n, rel=0.01)


def test_discrete_random_walk_is_the_sd_of_one_step() -> None:
    k, rate = 1e-4, 200.0
    log = simulate(rate, 500.0, gyro=NoiseModel(rate_random_walk=k), accel=None, seed=13)
    assert log.gyro is not None
    step_sd = float(np.std(np.diff(log.gyro.data[:, 0])))
    assert step_sd == pytest.approx(discrete_random_walk(k, rate), rel=0.01)
    assert k_from_discrete_random_walk(step_sd, rate) == pytest.approx(k, rel=0.01)


# --- the other terms ----------------------------------------------------------------------


def test_bias_random_walk_and_floor() -> None:
    # Lecture: BRW = BS / sqrt(t).  3 deg/h over 100 s (1/36 h) is 18 deg/h/sqrt(h).
    bs = 3 * RAD / 3600
    brw = bias_random_walk(bs, 100.0)
    assert brw == pytest.approx(bs / 10.0, rel=1e-15)
    assert brw * 3600 * 60 / RAD == pytest.approx(18.0, rel=1e-12)
    # IEEE 952 annex C: the floor of flicker noise is B sqrt(2 ln 2 / pi) = 0.6643 B.
    assert floor_from_b(1.0) == pytest.approx(0.664282, rel=1e-6)
    assert b_from_floor(floor_from_b(3.3)) == pytest.approx(3.3, rel=1e-15)
    with pytest.raises(InputError, match="must be > 0"):
        bias_random_walk(bs, 0.0)


def test_sensor_figures_by_hand() -> None:
    spec = SensorSpec(
        "gyro", Q=1e-6, N=0.2 * RAD / 60, B=b_from_floor(3 * RAD / 3600),
        K=0.5 * RAD / 3600 / 60, R=2 * RAD / 3600**2, bias=0.1 * RAD, upper_bounds=frozenset("K"),
    )  # fmt: skip
    figures = sensor_figures(spec, rate_hz=200.0, over_s=100.0)

    def value(term: str, unit: str, convention: str = "") -> float:
        (match,) = [
            f for f in figures if f.term == term and f.unit == unit and f.convention == convention
        ]
        return match.value

    assert value("Q", "arcsec") == pytest.approx(1e-6 / RAD * 3600, rel=1e-12)
    assert value("floor", "deg/h") == pytest.approx(3.0, rel=1e-12)
    assert value("B", "deg/h", "floor / 0.664") == pytest.approx(3.0 / 0.664282, rel=1e-5)
    assert value("BRW", "deg/h/sqrt(h)", "over 100 s") == pytest.approx(18.0, rel=1e-12)
    assert value("K", "deg/h/sqrt(h)", "continuous") == pytest.approx(0.5, rel=1e-12)
    assert value("K", "rad/s", "discrete at 200 Hz") == pytest.approx(
        0.5 * RAD / 3600 / 60 / math.sqrt(200), rel=1e-12
    )
    assert value("R", "deg/h^2") == pytest.approx(2.0, rel=1e-12)
    assert value("bias", "deg/s") == pytest.approx(0.1, rel=1e-12)
    assert value("N", "deg/h/sqrt(Hz)", "one-sided") == pytest.approx(12 * ROOT2, rel=1e-12)
    assert all(f.bound == (f.term == "K") for f in figures)
    kalibr = [f for f in figures if f.note.startswith("Kalibr gyroscope_noise_density")]
    assert [(f.unit, f.convention) for f in kalibr] == [
        ("rad/s/sqrt(Hz)", "two-sided"), ("rad/s", "discrete at 200 Hz"),
    ]  # fmt: skip


def test_figures_without_rate_have_no_discrete_forms() -> None:
    figures = white_noise_figures("accel", 1e-3)
    assert {f.form for f in figures} == {"walk", "density", "psd"}
    assert sensor_figures(SensorSpec("accel")) == ()


def test_sided_helpers_are_inverse() -> None:
    for side in CONVENTIONS:
        assert n_from_density(density_from_n(2.5, side), side) == pytest.approx(2.5)
        assert n_from_psd(psd_from_n(2.5, side), side) == pytest.approx(2.5)
    with pytest.raises(InputError, match="convention"):
        psd_from_n(1.0, "both")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="negative"):
        n_from_psd(-1.0)
    with pytest.raises(InputError, match="rate"):
        discrete_sigma(1.0, 0.0)


def test_unit_and_form_mistakes() -> None:
    with pytest.raises(InputError, match="not a gyro walk unit"):
        white_noise_n(1.0, "gyro", "walk", "m/s/sqrt(h)")
    with pytest.raises(InputError, match="needs the sampling rate"):
        white_noise_n(1.0, "gyro", "discrete", "rad/s")
    with pytest.raises(InputError, match="no spectrum convention"):
        white_noise_n(1.0, "gyro", "walk", "deg/sqrt(h)", "one-sided")


# --- reading a white-noise figure ---------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "convention", "sensor", "form", "n"),
    [
        ("0.0144 (deg/h)^2/Hz", None, "gyro", "psd", math.sqrt(0.0144) * RAD / 3600),
        ("0.0144 (deg/h)^2/Hz", "one-sided", "gyro", "psd", math.sqrt(0.0072) * RAD / 3600),
        ("0.12 deg/h/sqrt(Hz)", None, "gyro", "density", 0.12 * RAD / 3600),
        ("0.004 deg/s/sqrt(Hz)", "one-sided", "gyro", "density", 0.004 * RAD / ROOT2),
        ("0.2 deg/sqrt(h)", None, "gyro", "walk", 0.2 * RAD / 60),
        ("25 ug/sqrt(Hz)", None, "accel", "density", 25e-6 * G),
        ("0.1 mg/sqrt(Hz)", "two-sided", "accel", "density", 0.1e-3 * G),
        ("1e-6 m/s^2/sqrt(Hz)", None, "accel", "density", 1e-6),
        ("2e-8 (m/s^2)^2/Hz", "one-sided", "accel", "psd", 1e-4),
        ("0.03 m/s/sqrt(h)", None, "accel", "walk", 0.03 / 60),
    ],
)
def test_read_white_noise(
    text: str, convention: str | None, sensor: str, form: str, n: float
) -> None:
    got = read_white_noise(text, convention)  # type: ignore[arg-type]
    assert (got.sensor, got.form) == (sensor, form)
    assert got.convention == (None if form == "walk" else convention or "two-sided")
    assert got.n == pytest.approx(n, rel=1e-12)


@pytest.mark.parametrize(
    ("text", "convention", "words"),
    [
        ("0.2 deg/h", None, "0.2 deg/h is a rate; a white-noise figure needs a PSD"),
        ("3 m", None, "3 m is a length"),
        ("0.2", None, "0.2 is a plain number"),
        ("0.2 deg/sqrt(h)", "one-sided", "is a random walk, which has no sides"),
        ("-1 (deg/h)^2/Hz", None, "cannot be negative"),
        ("lots", None, "'lots' has no number"),
    ],
)
def test_read_white_noise_refuses(text: str, convention: str | None, words: str) -> None:
    with pytest.raises(InputError, match=words.replace("(", r"\(").replace(")", r"\)")):
        read_white_noise(text, convention)  # type: ignore[arg-type]
