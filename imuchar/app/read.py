"""Reading a log on every CPU: :func:`imuchar.io.read_log` with the file's parts decoded in
forked copies of this process (:mod:`imuchar.app.forked`) and a progress bar."""

from __future__ import annotations

import os
from typing import Any

from imuchar.app import forked
from imuchar.app.progress import bar
from imuchar.errors import InputError
from imuchar.io import read_log as read_here
from imuchar.io.messages import Parts
from imuchar.records import ImuLog


def parts(processes: int) -> Parts | None:
    """The :class:`~imuchar.io.messages.Parts` of a read on ``processes`` processes (None for
    one: the file in one piece, here)."""
    if isinstance(processes, bool) or not isinstance(processes, int) or processes < 1:
        raise InputError(f"processes must be a whole number, at least 1; got {processes!r}")
    return Parts(processes, forked) if processes > 1 else None


def read_log(
    path: str | os.PathLike[str],
    *,
    processes: int = 1,
    progress: bool = False,
    format: str | None = None,
    **options: Any,
) -> ImuLog:
    """:func:`imuchar.io.read_log` (the same ``options``) in up to ``processes`` parts at
    once, with a bar on stderr if ``progress`` (and stderr is a terminal)."""
    return read_here(
        path, format=format, parts=parts(processes), progress=bar if progress else None,
        **options,
    )  # fmt: skip
