"""The noise terms from a curve: the IEEE Std 952 model, its fit range and goodness of fit."""

from imuchar.fit.goodness import FitRange, Goodness
from imuchar.fit.ieee952 import fit_noise
from imuchar.fit.model import (
    CORRELATION_INFLATION,
    FITTABLE,
    FLICKER_FLOOR,
    METHODS,
    READ_TAU_S,
    SLOPE,
    TERM_NAMES,
    Method,
    NoiseFit,
    NoiseTerm,
)

__all__ = [
    "CORRELATION_INFLATION",
    "FITTABLE",
    "FLICKER_FLOOR",
    "METHODS",
    "READ_TAU_S",
    "SLOPE",
    "TERM_NAMES",
    "FitRange",
    "Goodness",
    "Method",
    "NoiseFit",
    "NoiseTerm",
    "fit_noise",
]
