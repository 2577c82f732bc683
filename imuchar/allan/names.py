"""Names of the estimators, importable without numpy (the CLI's help uses them)."""

from __future__ import annotations

from typing import Literal, get_args

Estimator = Literal[
    "overlapping", "non-overlapping", "modified", "hadamard", "overlapping-hadamard", "total"
]
ESTIMATORS: tuple[Estimator, ...] = get_args(Estimator)

#: How each estimator's curve is called in tables and plots.
TITLES: dict[Estimator, str] = {
    "overlapping": "overlapping Allan deviation",
    "non-overlapping": "Allan deviation (non-overlapping)",
    "modified": "modified Allan deviation",
    "hadamard": "Hadamard deviation",
    "overlapping-hadamard": "overlapping Hadamard deviation",
    "total": "total deviation",
}
