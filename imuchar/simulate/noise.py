"""The IEEE Std 952 noise model of one sensor and the draws of its five terms.

:class:`NoiseModel` holds the terms; :func:`draw` draws a sensor's samples from it (bias and
noise, no gravity), each term from its own stream of the seed tree.  The theory (the discrete
form of each term and why its scale is what it is) lives in the design document.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Final, Literal

import numpy as np
import numpy.typing as npt
import scipy.fft

from imuchar.errors import InputError
from imuchar.records import Sensor
from imuchar.units import DEG, HOUR, SQRT_HOUR, STANDARD_GRAVITY

FloatArray = npt.NDArray[np.float64]
Term = Literal["Q", "N", "B", "K", "R"]

TERMS: Final[tuple[Term, ...]] = ("Q", "N", "B", "K", "R")
"""The keys of the five IEEE Std 952 terms, in the order of the Allan variance model."""

FLICKER_FLOOR: Final = math.sqrt(2.0 * math.log(2.0) / math.pi)
"""The Allan deviation floor of bias instability, per unit of B (IEEE Std 952 annex C)."""

# The random terms and their position in the seed tree: (sensor, term) -> spawn key.  A fixed
# key per stream means that switching one term off leaves the draws of all the others as they
# were, and that the gyro draws do not depend on whether an accelerometer is simulated.
SENSOR_KEY: Final[dict[Sensor, int]] = {"gyro": 0, "accel": 1}
TERM_KEY: Final[dict[Term, int]] = {"Q": 0, "N": 1, "B": 2, "K": 3}


def real(value: object, name: str) -> float:
    """``value`` as a finite float, else :class:`InputError` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(f"{name} must be a real number; got {value!r}")
    result = float(value)
    if not math.isfinite(result):
        raise InputError(f"{name} must be finite; got {result!r}")
    return result


@dataclass(frozen=True)
class NoiseModel:
    """The IEEE Std 952 noise terms of one three-axis sensor, the same on every axis, in SI.

    The Allan variance of a rate that follows the model is (IEEE Std 952-1997, annex C)::

        sigma^2(tau) = 3 Q^2 / tau^2 + N^2 / tau + (2 ln 2 / pi) B^2 + K^2 tau / 3
                       + R^2 tau^2 / 2

    Attributes
    ----------
    quantization : float
        Q, quantization noise: rad (gyro) or m/s (accelerometer).  Default 0.
    random_walk : float
        N, angle or velocity random walk: rad/sqrt(s) = rad/s/sqrt(Hz) (gyro) or
        m/s/sqrt(s) = m/s^2/sqrt(Hz) (accelerometer).  Default 0.
    bias_instability : float
        B, the IEEE coefficient of flicker (1/f) noise: rad/s or m/s^2.  The Allan deviation
        floor is ``B * sqrt(2 ln 2 / pi)``, about 0.664 B (:data:`FLICKER_FLOOR`).  Default 0.
    rate_random_walk : float
        K, rate random walk: rad/s^2/sqrt(Hz) = rad/s/sqrt(s) (gyro) or m/s^3/sqrt(Hz)
        (accelerometer).  Default 0.
    rate_ramp : float
        R, rate ramp: rad/s^2 or m/s^3.  Default 0.
    bias : tuple of 3 float
        Constant bias on x, y, z: rad/s or m/s^2 (gravity is not part of it).  Default zero.

    Raises
    ------
    InputError
        If a term is negative, a value is not a finite real number, or ``bias`` does not have
        three elements.

    Examples
    --------
    >>> gyro = NoiseModel(random_walk=8.7e-5, bias_instability=4.8e-5)
    >>> gyro.terms()["N"]
    8.7e-05
    """

    quantization: float = 0.0
    random_walk: float = 0.0
    bias_instability: float = 0.0
    rate_random_walk: float = 0.0
    rate_ramp: float = 0.0
    bias: tuple[float, float, float] = field(default=(0.0, 0.0, 0.0))

    def __post_init__(self) -> None:
        for name in (
            "quantization",
            "random_walk",
            "bias_instability",
            "rate_random_walk",
            "rate_ramp",
        ):
            value = real(getattr(self, name), name)
            if value < 0.0:
                raise InputError(
                    f"{name} must be non-negative (it is the size of a noise term); got {value!r}"
                )
            object.__setattr__(self, name, value)
        bias: Any = self.bias
        if isinstance(bias, (str, bytes)) or not isinstance(bias, (Sequence, np.ndarray)):
            raise InputError(f"bias must be three numbers (x, y, z); got {bias!r}")
        values = list(bias.tolist() if isinstance(bias, np.ndarray) else bias)
        if len(values) != 3:
            raise InputError(f"bias must be three numbers (x, y, z); got {len(values)}: {bias!r}")
        x, y, z = (real(v, f"bias[{i}]") for i, v in enumerate(values))
        object.__setattr__(self, "bias", (x, y, z))

    def terms(self) -> dict[str, float]:
        """The five noise terms keyed ``"Q"``, ``"N"``, ``"B"``, ``"K"``, ``"R"``, in SI.

        Returns
        -------
        dict of str to float
            A new dict, in the order of :data:`TERMS`.
        """
        return {
            "Q": self.quantization,
            "N": self.random_walk,
            "B": self.bias_instability,
            "K": self.rate_random_walk,
            "R": self.rate_ramp,
        }


MICRO_G: Final = 1e-6 * STANDARD_GRAVITY

CONSUMER_GYRO: Final = NoiseModel(
    random_walk=0.3 * DEG / SQRT_HOUR,  # 0.3 deg/sqrt(h)
    bias_instability=10.0 * DEG / HOUR,  # 10 deg/h
    rate_random_walk=50.0 * DEG / HOUR / SQRT_HOUR,  # 50 deg/h/sqrt(h)
    bias=(0.004, -0.006, 0.002),  # rad/s, about 0.2-0.3 deg/s
)
"""A plausible consumer MEMS gyroscope: the defaults of ``imuchar simulate``.

N = 0.3 deg/sqrt(h), B = 10 deg/h (Allan floor 6.6 deg/h), K = 50 deg/h/sqrt(h), no Q or R.  The
Allan deviation falls as tau^-1/2 until the N line meets the floor at 7.3 s, stays within 1.45
times the floor up to 190 s, where the K line crosses the floor, and rises as tau^+1/2 after.
"""

CONSUMER_ACCEL: Final = NoiseModel(
    random_walk=0.05 / SQRT_HOUR,  # 0.05 m/s/sqrt(h) = 85 ug/sqrt(Hz)
    bias_instability=50.0 * MICRO_G,  # 50 ug
    rate_random_walk=4.0 * MICRO_G,  # 4 ug/sqrt(s)
    bias=(0.05, -0.08, 0.03),  # m/s^2, about 5-8 mg
)
"""A plausible consumer MEMS accelerometer: the defaults of ``imuchar simulate``.

N = 0.05 m/s/sqrt(h), B = 50 ug (Allan floor 33 ug), K = 4 ug/sqrt(s), no Q or R.  The N line
meets the floor at 6.6 s and the K line crosses it at 207 s.
"""


def sample_count(rate_hz: float, duration_s: float) -> int:
    """The samples of ``duration_s`` s at ``rate_hz`` Hz, ``round(rate_hz * duration_s)``, >= 2."""
    rate = real(rate_hz, "rate_hz")
    duration = real(duration_s, "duration_s")
    if rate <= 0.0:
        raise InputError(f"rate_hz must be positive; got {rate!r}")
    if duration <= 0.0:
        raise InputError(f"duration_s must be positive; got {duration!r}")
    n = round(rate * duration)
    if n < 2:
        raise InputError(
            f"{duration!r} s at {rate!r} Hz gives {n} sample(s); a log needs at least 2: "
            "lengthen the duration or raise the rate"
        )
    return n


def root_seed(seed: int | np.random.Generator) -> int:
    """The root of the seed tree: ``seed`` (an integer >= 0), or one draw of a Generator."""
    if isinstance(seed, np.random.Generator):
        return int(seed.integers(0, 2**63))
    if isinstance(seed, bool):
        raise InputError(f"seed must be a non-negative integer or a numpy Generator; got {seed!r}")
    try:
        value = operator.index(seed)
    except TypeError as exc:
        raise InputError(
            f"seed must be a non-negative integer or a numpy Generator; got {seed!r}"
        ) from exc
    if value < 0:
        raise InputError(f"seed must be a non-negative integer; got {value}")
    return value


def stream(root: int, sensor: Sensor, term: Term | int) -> np.random.Generator:
    """The random generator of one (sensor, term): a fixed child of the root seed.

    ``term`` is an IEEE term's key, or an integer key of another random process (the
    departures use keys from 16 up, which no IEEE term has).
    """
    key = term if isinstance(term, int) else TERM_KEY[term]
    sequence = np.random.SeedSequence(root, spawn_key=(SENSOR_KEY[sensor], key))
    return np.random.Generator(np.random.PCG64(sequence))


@dataclass(frozen=True)
class FlickerFilter:
    """Kasdin & Walter's 1/f filter cut at ``n_samples`` taps, as a zero-padded half spectrum."""

    n_samples: int
    n_fft: int
    spectrum: npt.NDArray[np.complex128]


def flicker_filter(n: int) -> FlickerFilter:
    """Kasdin & Walter's (1992) 1/f filter (alpha = 1): h_0 = 1, h_k = h_{k-1} (k - 1/2) / k."""
    h = np.empty(n, dtype=np.float64)
    h[0] = 1.0
    k = np.arange(1, n, dtype=np.float64)
    np.subtract(k, 0.5, out=h[1:])
    h[1:] /= k
    del k
    np.cumprod(h, out=h)
    n_fft = scipy.fft.next_fast_len(2 * n - 1, real=True)
    return FlickerFilter(n, n_fft, scipy.fft.rfft(h, n_fft))


def add_flicker(
    out: FloatArray, scale: float, flicker: FlickerFilter, rng: np.random.Generator
) -> None:
    """Add ``scale`` times flicker noise of unit coefficient to ``out`` (shape (n,)).

    The filter h (n taps) is applied to unit white noise w of length n_fft >= 2n - 1 by FFT,
    and only the last n outputs are kept.  Each of them is sum_{j<n} h_j w_{k-j} with no index
    wrapping round, so the convolution is linear, and each has the full n-tap history (no
    start-up transient).  The DFT of white Gaussian noise is again white Gaussian noise
    (Hermitian, variance n_fft per bin), so it is drawn directly, which saves a transform.

    Per unit white variance the filter's two-sided PSD is dt |1 - exp(-2 pi i f dt)|^-1 =
    dt / (2 sin(pi f dt)) (Kasdin 1995, Proc. IEEE 83(5), part II, with alpha = 1), which is
    1 / (2 pi f) for f well below the Nyquist frequency: so ``scale = B`` gives B^2 / (2 pi f),
    the bias instability of IEEE Std 952 annex C.
    """
    n, n_fft = flicker.n_samples, flicker.n_fft
    bins = n_fft // 2 + 1
    spectrum = np.empty(bins, dtype=np.complex128)
    parts = spectrum.view(np.float64).reshape(bins, 2)
    rng.standard_normal(out=parts)
    parts *= math.sqrt(n_fft / 2.0)
    # DC (and Nyquist, when n_fft is even) are real, with the full variance n_fft.
    spectrum[0] = parts[0, 0] * math.sqrt(2.0)
    if n_fft % 2 == 0:
        spectrum[-1] = parts[-1, 0] * math.sqrt(2.0)
    spectrum *= flicker.spectrum
    series = scipy.fft.irfft(spectrum, n_fft, overwrite_x=True)
    del spectrum, parts
    kept = series[n_fft - n :]
    kept *= scale
    out += kept


def draw(
    model: NoiseModel,
    sensor: Sensor,
    n: int,
    rate_hz: float,
    root: int,
    flicker: FlickerFilter | None,
) -> FloatArray:
    """Samples of one sensor, shape (3, n), rad/s or m/s^2 (bias and noise, no gravity)."""
    dt = 1.0 / rate_hz
    out = np.empty((3, n), dtype=np.float64)
    out[:] = np.asarray(model.bias, dtype=np.float64)[:, np.newaxis]
    scratch = np.empty(n + 1, dtype=np.float64)
    if model.random_walk > 0.0:
        # White rate noise of two-sided PSD N^2: sd N sqrt(fs).  Allan N^2 / tau.
        rng = stream(root, sensor, "N")
        step = model.random_walk * math.sqrt(rate_hz)
        for axis in range(3):
            rng.standard_normal(out=scratch[:n])
            scratch[:n] *= step
            out[axis] += scratch[:n]
    if model.quantization > 0.0:
        # White angle noise of sd Q, differenced and divided by the period.  Allan 3 Q^2/tau^2.
        rng = stream(root, sensor, "Q")
        for axis in range(3):
            rng.standard_normal(out=scratch)
            step_rate = np.subtract(scratch[1:], scratch[:-1])
            step_rate *= model.quantization * rate_hz
            out[axis] += step_rate
            del step_rate
    if model.bias_instability > 0.0:
        if flicker is None:  # pragma: no cover - simulate() passes one whenever B > 0
            raise AssertionError("flicker filter missing")
        rng = stream(root, sensor, "B")
        for axis in range(3):
            add_flicker(out[axis], model.bias_instability, flicker, rng)
    if model.rate_random_walk > 0.0:
        # Cumulative sum of white steps of sd K sqrt(dt): PSD K^2/(2 pi f)^2.  Allan K^2 tau/3.
        rng = stream(root, sensor, "K")
        step = model.rate_random_walk * math.sqrt(dt)
        for axis in range(3):
            walk = scratch[:n]
            rng.standard_normal(out=walk)
            np.cumsum(walk, out=walk)
            walk *= step
            out[axis] += walk
    if model.rate_ramp > 0.0:
        # R times the time since the first sample.  Allan R^2 tau^2 / 2.
        ramp = scratch[:n]
        np.multiply(np.arange(n, dtype=np.float64), model.rate_ramp * dt, out=ramp)
        out += ramp
    return out
