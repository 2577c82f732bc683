"""Noise spectra of a log: Welch PSD of each axis, its white-noise plateau, and the N it gives.

The spectrum is :func:`scipy.signal.welch`'s one-sided density (Hann window, 50 % overlap,
the mean of each segment removed), computed here with numpy's FFT: importing scipy.signal
costs 0.7 s, more than a whole ``imuchar allan`` of an hour, which now reads the spectrum of
every channel (tests/test_psd.py checks the two agree to 1e-12).  White noise N has the
one-sided PSD ``2 N^2`` (the conventions are in :mod:`imuchar.spec.conversions`), so the
plateau gives ``N = sqrt(S1 / 2)``.

The plateau is found without a model: the spectrum is averaged in bands a tenth of a decade
wide, and the plateau is the longest run of bands that all stay within a factor
``flatness`` (1.1 by default), widened by three standard errors of each band's mean, of the
run's median.  Flicker noise and random walks rise out of it at low frequencies; an
anti-alias filter falls out of it near the Nyquist frequency.  The plateau's value is the mean
of the Welch bins in it: a mean of the chi-squared bin estimates is unbiased for a flat
spectrum (their median would be biased low, by about ``2 / (3 nu)`` for ``nu`` degrees of
freedom).  What stays in the band of a rise or a roll-off (up to the ``flatness`` factor at
its edges) biases it: flicker noise whose 1/f spectrum crosses the white level at ``f_c``
adds ``f_c ln(f_high / f_low) / (f_high - f_low)`` to the plateau relative to ``2 N^2``, so N
comes out high by half that (2 % for ``f_c`` = 1 Hz over 2-100 Hz); the Allan fit, which
models flicker, is then the better figure, and the two side by side show it.  Spectral lines
inside the band raise the plateau, as they raise the Allan N.
"""

from __future__ import annotations

import bisect
import itertools
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from imuchar.errors import InputError, RecordTooShortError
from imuchar.records import Sensor, SensorSeries

FloatArray = npt.NDArray[np.float64]

#: Welch window (the scipy.signal.get_window name of :func:`hann`) and overlap.
WINDOW = "hann"
OVERLAP = 0.5
#: Equivalent noise bandwidth of the Hann window, in bins: how many bins one independent
#: estimate spans.
HANN_ENBW_BINS = 1.5
#: Bands per decade of frequency, and the fewest Welch bins a band needs to count.
BANDS_PER_DECADE = 10
MIN_BAND_BINS = 3
#: The shortest plateau, in bands (half a decade).
MIN_PLATEAU_BANDS = 5
#: Default flatness factor of the plateau.
FLATNESS = 1.1
#: The fewest samples a spectrum needs, and the bounds of the default segment length.
MIN_SAMPLES = 256
MIN_SEGMENT = 256
MAX_SEGMENT = 65536


@dataclass(frozen=True)
class Plateau:
    """The white-noise plateau of one axis.

    Attributes
    ----------
    found : bool
        Whether a flat stretch of at least half a decade exists.
    f_low_hz, f_high_hz : float
        The band, Hz (NaN if not found).
    psd_one_sided : float
        Mean one-sided PSD of the Welch bins in the band, (SI unit)^2/Hz (NaN if not found).
    n_bins : int
        Welch bins in the band.
    reason : str
        Why there is none, when not found.
    """

    found: bool
    f_low_hz: float = math.nan
    f_high_hz: float = math.nan
    psd_one_sided: float = math.nan
    n_bins: int = 0
    reason: str = ""

    @property
    def psd_two_sided(self) -> float:
        """The plateau as a two-sided PSD, ``S1 / 2`` = N^2."""
        return self.psd_one_sided / 2.0

    @property
    def n(self) -> float | None:
        """N from the plateau, ``sqrt(S1 / 2)``: rad/sqrt(s) or m/s/sqrt(s); ``None`` if none."""
        return math.sqrt(self.psd_one_sided / 2.0) if self.found else None


@dataclass(frozen=True)
class NoiseSpectrum:
    """Welch PSD of each column of one sensor, and their plateaus.

    Attributes
    ----------
    names : tuple of str
        One per column (``gyro_x``...).
    sensor : {"gyro", "accel"} or None
    unit : str
        SI unit of the samples; the PSD is in unit^2/Hz.
    rate_hz : float
    frequency_hz : ndarray, shape (m,)
        Welch frequencies, 0 to rate/2, Hz.
    psd : ndarray, shape (k, m)
        One-sided PSD of each column, unit^2/Hz.
    segment_length : int
        Samples per Welch segment (frequency resolution ``rate_hz / segment_length``).
    n_segments : int
        Segments averaged (over all contiguous pieces of the record).
    edf : float
        Equivalent degrees of freedom of each bin (Welch 1967, with the window's overlap).
    plateaus : tuple of Plateau
        One per column.
    flatness : float
        The tolerance the plateaus were found with.
    window : str
    convention : str
        ``one-sided``.
    """

    names: tuple[str, ...]
    sensor: Sensor | None
    unit: str
    rate_hz: float
    frequency_hz: FloatArray
    psd: FloatArray
    segment_length: int
    n_segments: int
    edf: float
    plateaus: tuple[Plateau, ...]
    flatness: float = FLATNESS
    window: str = WINDOW
    convention: str = "one-sided"


def default_segment_length(n_samples: int) -> int:
    """The power of two nearest ``n_samples / 16`` (about 30 averaged segments), within
    256..65536 and at most ``n_samples``."""
    if n_samples < MIN_SAMPLES:
        raise RecordTooShortError(
            f"{n_samples} samples: a noise spectrum needs at least {MIN_SAMPLES}; record longer"
        )
    power = round(math.log2(n_samples / 16.0))
    length = 2 ** max(int(math.log2(MIN_SEGMENT)), min(power, int(math.log2(MAX_SEGMENT))))
    return int(min(length, 2 ** int(math.log2(n_samples))))


def hann(length: int) -> FloatArray:
    """The periodic Hann window, ``scipy.signal.get_window("hann", length)``."""
    window: FloatArray = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(length) / length)
    return window


def welch(
    data: FloatArray, rate_hz: float, segment_length: int, step: int
) -> tuple[FloatArray, FloatArray, int]:
    """One-sided Welch density of each row of ``data`` (k, n): frequencies, PSD (k, m), and
    the number of segments; what ``scipy.signal.welch(data, fs, "hann", segment_length,
    segment_length - step, detrend="constant")`` gives."""
    window = hann(segment_length)
    scale = 1.0 / (rate_hz * float(window @ window))
    count = (data.shape[-1] - segment_length) // step + 1
    total = np.zeros((data.shape[0], segment_length // 2 + 1))
    block = max(1, (1 << 20) // segment_length)  # segments a pass, a few MB of spectrum
    view = np.lib.stride_tricks.sliding_window_view(data, segment_length, axis=-1)[:, ::step]
    for start in range(0, count, block):
        seg = view[:, start : start + block]
        seg = (seg - seg.mean(axis=-1, keepdims=True)) * window
        spectrum = np.fft.rfft(seg, axis=-1)
        total += (spectrum.real**2 + spectrum.imag**2).sum(axis=1)
    psd: FloatArray = total * (scale / count)
    last = -1 if segment_length % 2 == 0 else None
    psd[:, 1:last] *= 2.0
    frequency: FloatArray = np.fft.rfftfreq(segment_length, 1.0 / rate_hz).astype(np.float64)
    return frequency, psd, int(count)


def welch_edf(segment_length: int, n_segments: int, overlap: float = OVERLAP) -> float:
    """Equivalent degrees of freedom of a Welch estimate (Welch 1967, eq. for overlapped
    segments): ``2 K / (1 + 2 sum_j (1 - j/K) rho_j^2)``, ``rho_j`` the window's overlap
    correlation at a shift of ``j`` steps."""
    window = hann(segment_length)
    step = segment_length - int(segment_length * overlap)
    total = float(np.sum(window**2))
    correction = 0.0
    for j in range(1, n_segments):
        shift = j * step
        if shift >= segment_length:
            break
        rho = float(np.sum(window[:-shift] * window[shift:])) / total
        correction += (1.0 - j / n_segments) * rho**2
    return 2.0 * n_segments / (1.0 + 2.0 * correction)


def _pieces(n: int, gap_starts: tuple[int, ...]) -> list[tuple[int, int]]:
    edges = [0, *gap_starts, n]
    return [(a, b) for a, b in itertools.pairwise(edges) if b > a]


def _welch(
    data: FloatArray, rate_hz: float, segment_length: int, pieces: list[tuple[int, int]]
) -> tuple[FloatArray, FloatArray, int]:
    """One-sided Welch PSD (k, m) averaged over the pieces long enough for a segment."""
    step = segment_length - int(segment_length * OVERLAP)
    total: FloatArray | None = None
    frequency: FloatArray | None = None
    count = 0
    for a, b in pieces:
        if b - a < segment_length:
            continue
        f, p, k = welch(np.ascontiguousarray(data[a:b].T), rate_hz, segment_length, step)
        weighted = p * k
        total = weighted if total is None else total + weighted
        frequency = np.asarray(f, dtype=np.float64)
        count += k
    if total is None or frequency is None:
        longest = max(b - a for a, b in pieces)
        raise RecordTooShortError(
            f"the longest stretch without a gap has {longest} samples, fewer than one Welch "
            f"segment of {segment_length}; give a shorter segment length or a longer record"
        )
    return frequency, total / count, count


def find_plateau(
    frequency_hz: FloatArray, psd: FloatArray, edf: float, flatness: float = FLATNESS
) -> Plateau:
    """The white-noise plateau of one one-sided spectrum (see the module's notes).

    Parameters
    ----------
    frequency_hz : ndarray, shape (m,)
        Welch frequencies from 0 to the Nyquist frequency, Hz.
    psd : ndarray, shape (m,)
        One-sided PSD.
    edf : float
        Degrees of freedom of each bin, for the standard error of a band.
    flatness : float
        The factor the bands may stray from the run's median (beyond their noise); > 1.

    Returns
    -------
    Plateau
    """
    if not flatness > 1.0:
        raise InputError(f"flatness {flatness!r}: the plateau's tolerance must be a factor > 1")
    # The DC and Nyquist bins hold half the power of the others in a one-sided spectrum.
    f = frequency_hz[1:-1]
    p = psd[1:-1]
    if f.size < MIN_PLATEAU_BANDS * MIN_BAND_BINS or not np.all(np.isfinite(p)):
        return Plateau(False, reason="too few frequencies for a plateau")
    decades = math.log10(f[-1] / f[0])
    n_edges = max(2, math.ceil(decades * BANDS_PER_DECADE) + 1)
    edges = np.geomspace(f[0], f[-1], n_edges)
    edges[-1] = np.nextafter(f[-1], np.inf)
    index = np.searchsorted(edges, f, side="right") - 1
    counts = np.bincount(index, minlength=n_edges - 1)
    sums = np.bincount(index, weights=p, minlength=n_edges - 1)
    keep = np.flatnonzero(counts >= MIN_BAND_BINS)
    if keep.size < MIN_PLATEAU_BANDS:
        return Plateau(False, reason="too few frequencies for a plateau")
    level = sums[keep] / counts[keep]
    if not np.all(level > 0.0):
        return Plateau(False, reason="the spectrum is zero (a constant channel?)")
    log_level = np.log(level)
    independent = np.maximum(counts[keep] / HANN_ENBW_BINS, 1.0)
    allowed = math.log(flatness) + 3.0 * np.sqrt(2.0 / (edf * independent))
    best: tuple[int, float, int, int] | None = None  # (length, -spread, start, stop)
    m = keep.size
    # In plain Python floats: the runs are short (tens of bands) and numpy's per-call cost
    # dominated (2.6 ms a spectrum, against under 1); the median is numpy's, bit for bit (the
    # middle value, or the mean of the two).
    levels, limits = log_level.tolist(), allowed.tolist()
    for i in range(m):
        ordered = sorted(levels[i : i + MIN_PLATEAU_BANDS - 1])
        for j in range(i + MIN_PLATEAU_BANDS, m + 1):
            bisect.insort(ordered, levels[j - 1])
            k = len(ordered)
            centre = ordered[k // 2] if k % 2 else (ordered[k // 2 - 1] + ordered[k // 2]) / 2.0
            spread = 0.0
            for x, a in zip(levels[i:j], limits[i:j], strict=True):
                d = abs(x - centre)
                if d > a:
                    break
                spread += d
            else:
                score = (j - i, -spread, i, j)
                if best is None or score[:2] > best[:2]:
                    best = score
    if best is None:
        return Plateau(
            False,
            reason="no flat stretch of half a decade: no white-noise region in the spectrum "
            "(is the sensor still? is the record long enough?)",
        )
    _, _, i, j = best
    lo, hi = edges[keep[i]], edges[keep[j - 1] + 1]
    inside = (f >= lo) & (f < hi)
    return Plateau(
        True, float(f[inside][0]), float(f[inside][-1]), float(np.mean(p[inside])),
        int(np.count_nonzero(inside)),
    )  # fmt: skip


def noise_spectrum(
    data: SensorSeries | npt.ArrayLike,
    rate_hz: float | None = None,
    *,
    segment_length: int | None = None,
    flatness: float = FLATNESS,
    names: tuple[str, ...] | None = None,
) -> NoiseSpectrum:
    """Welch PSD of each column and its white-noise plateau.

    Parameters
    ----------
    data : SensorSeries or array_like, shape (n,) or (n, k)
        Samples in SI (rad/s, m/s^2).  A series brings its rate, names and gaps: the Welch
        segments are taken within the contiguous stretches between gaps.
    rate_hz : float, optional
        Sample rate, Hz; needed for an array, and overrides a series' rate.
    segment_length : int, optional
        Samples per Welch segment; default :func:`default_segment_length`.
    flatness : float
        Tolerance of the plateau (see :func:`find_plateau`).
    names : tuple of str, optional
        Column names of an array (default ``ch0``, ``ch1``...).

    Returns
    -------
    NoiseSpectrum

    Raises
    ------
    InputError
        If the array is not 1-D or 2-D, not finite, or the rate is not positive.
    RecordTooShortError
        If there are too few samples for a segment.
    """
    sensor: Sensor | None = None
    gaps: tuple[int, ...] = ()
    if isinstance(data, SensorSeries):
        values = data.data
        sensor = data.sensor
        rate = data.timing.rate_hz if rate_hz is None else rate_hz
        names = data.channel_names
        unit = data.unit
        gaps = tuple(g.index for g in data.timing.gaps)
    else:
        values = np.asarray(data, dtype=np.float64)
        if rate_hz is None:
            raise InputError("noise_spectrum needs rate_hz for an array of samples")
        rate = rate_hz
        unit = "SI"
    if values.ndim == 1:
        values = values[:, np.newaxis]
    if values.ndim != 2:
        raise InputError(f"samples of shape {values.shape}: give shape (n,) or (n, k)")
    if not (math.isfinite(rate) and rate > 0.0):
        raise InputError(f"rate {rate!r} Hz: a sample rate must be a number > 0")
    if not np.all(np.isfinite(values)):
        raise InputError("the samples hold NaN or infinite values; a spectrum needs numbers")
    n, k = values.shape
    if names is None:
        names = tuple(f"ch{i}" for i in range(k))
    if len(names) != k:
        raise InputError(f"{len(names)} names for {k} columns")
    pieces = _pieces(n, gaps)
    length = segment_length or default_segment_length(max(b - a for a, b in pieces))
    if length < 16:
        raise InputError(f"segment length {length}: give at least 16 samples")
    frequency, psd, count = _welch(values, rate, length, pieces)
    edf = welch_edf(length, count)
    plateaus = tuple(find_plateau(frequency, psd[i], edf, flatness) for i in range(k))
    return NoiseSpectrum(
        names, sensor, unit, float(rate), frequency, psd, length, count, edf, plateaus, flatness
    )


__all__ = [
    "NoiseSpectrum",
    "Plateau",
    "default_segment_length",
    "find_plateau",
    "noise_spectrum",
    "welch_edf",
]
