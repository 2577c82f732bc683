"""Allan deviation and its relatives (NIST SP 1065), with confidence intervals.

Names are loaded on first use: the CLI imports :mod:`imuchar.allan.names` for its help
without paying for numpy and scipy.
"""

from __future__ import annotations

import importlib
from typing import Any

_PUBLIC = {
    "AllanDeviation": "imuchar.allan.deviation",
    "allan_deviation": "imuchar.allan.deviation",
    "ESTIMATORS": "imuchar.allan.names",
    "Estimator": "imuchar.allan.names",
    "TauGrid": "imuchar.allan.taus",
    "tau_grid": "imuchar.allan.taus",
}

__all__ = sorted(_PUBLIC)


def __getattr__(name: str) -> Any:
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'imuchar.allan' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return __all__
