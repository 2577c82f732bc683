"""A sinusoid in the samples, and its Allan variance (a nuisance term of the fit)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Tone:
    """A narrow spectral line.

    Attributes
    ----------
    frequency_hz : float
    amplitude : float
        Peak amplitude of the sinusoid it stands for, SI (rad/s, m/s^2): ``sqrt(2 P)`` for
        the line's power ``P`` above the spectrum around it.
    """

    frequency_hz: float
    amplitude: float

    def allan_variance(self, tau_s: FloatArray) -> FloatArray:
        """The Allan variance of ``amplitude sin(2 pi f t)``: A^2 sin^4(pi f tau)/(pi f tau)^2
        (IEEE Std 952-1997, annex C.2; a sinusoid's Allan variance)."""
        x = np.pi * self.frequency_hz * np.asarray(tau_s, dtype=np.float64)
        out: FloatArray = self.amplitude**2 * np.sin(x) ** 4 / x**2
        return out
