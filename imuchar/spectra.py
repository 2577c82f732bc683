"""The noise spectra of a log's sensors beside the Allan analysis of the same log (``imuchar
psd``): :func:`imuchar.psd.noise_spectrum` of every sensor, and :func:`analyse_log`'s N to
hold the plateau's against.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from imuchar.analysis import LogAnalysis, analyse_log
from imuchar.notices import Notice, notice
from imuchar.psd import FLATNESS, NoiseSpectrum, noise_spectrum
from imuchar.records import ImuLog


@dataclass(frozen=True)
class LogSpectra:
    """The noise spectra of a log's sensors, and the Allan analysis of the same log.

    Attributes
    ----------
    log : ImuLog
    spectra : tuple of NoiseSpectrum
        One per sensor, gyro first.
    analysis : LogAnalysis or None
        The Allan curves and terms (``None`` if not asked for).
    warnings : tuple of Notice
    """

    log: ImuLog
    spectra: tuple[NoiseSpectrum, ...]
    analysis: LogAnalysis | None = None
    warnings: tuple[Notice, ...] = field(default=())

    def allan_n(self, name: str) -> float | None:
        """The Allan-fit N of a channel, SI, or ``None`` (not resolved, or no analysis)."""
        if self.analysis is None:
            return None
        for ch in self.analysis.channels:
            if ch.name == name:
                value: float | None = ch.fit["N"].value
                return value
        return None


def log_spectra(
    log: ImuLog,
    *,
    segment_length: int | None = None,
    flatness: float = FLATNESS,
    allan: bool = True,
) -> LogSpectra:
    """:func:`noise_spectrum` of every sensor of a log, beside its Allan analysis.

    Parameters
    ----------
    log : ImuLog
    segment_length, flatness
        As for :func:`noise_spectrum`.
    allan : bool
        Also run :func:`imuchar.analysis.analyse_log` (default settings) for the Allan N.

    Returns
    -------
    LogSpectra
    """
    spectra = tuple(
        noise_spectrum(s, segment_length=segment_length, flatness=flatness) for s in log.sensors
    )
    warnings = list(log.warnings)
    for spectrum in spectra:
        for name, plateau in zip(spectrum.names, spectrum.plateaus, strict=True):
            if not plateau.found:
                warnings.append(
                    notice("psd.no_plateau", "{channel}: no white-noise plateau: {reason}",
                           channel=name, reason=plateau.reason)
                )  # fmt: skip
    analysis = analyse_log(log) if allan else None
    return LogSpectra(log, spectra, analysis, tuple(warnings))
