"""imuchar: characterise inertial sensors from recorded data.

The front door.  Names are loaded on first use so that ``imuchar --help`` stays fast.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0.dev0"

_PUBLIC = {
    "allan_deviation": "imuchar.allan.deviation",
    "AllanDeviation": "imuchar.allan.deviation",
    "tau_grid": "imuchar.allan.taus",
    "fit_noise": "imuchar.fit",
    "NoiseFit": "imuchar.fit",
    "NoiseTerm": "imuchar.fit",
    "read_log": "imuchar.io",
    "ImuLog": "imuchar.records",
    "SensorSeries": "imuchar.records",
    "NoiseModel": "imuchar.simulate",
    "simulate": "imuchar.simulate",
    "ImucharError": "imuchar.errors",
    "predict_drift": "imuchar.drift.predict",
    "DriftPrediction": "imuchar.drift.predict",
    "analyse_log": "imuchar.analysis",
    "analyse_logs": "imuchar.app.compare",
}

__all__ = ["__version__", *sorted(_PUBLIC)]


def __getattr__(name: str) -> Any:
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'imuchar' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return __all__
