"""Reading a log on every CPU: :func:`imuchar.io.read_log` with the file's parts decoded in
forked copies of this process (:mod:`imuchar.app.forked`) and a progress bar."""

from __future__ import annotations

import os

from imuchar.app import forked
from imuchar.app.progress import bar
from imuchar.errors import OptionError
from imuchar.io import ReadOptions
from imuchar.io import read_log as read_here
from imuchar.io.messages import Parts
from imuchar.records import ImuLog


def parts(processes: int) -> Parts | None:
    """The :class:`~imuchar.io.messages.Parts` of a read on ``processes`` processes (None for
    one: the file in one piece, here)."""
    if isinstance(processes, bool) or not isinstance(processes, int) or processes < 1:
        raise OptionError("processes", processes, "give a whole number, at least 1")
    return Parts(processes, forked) if processes > 1 else None


def read_log(
    path: str | os.PathLike[str],
    options: ReadOptions | None = None,
    *,
    processes: int = 1,
    progress: bool = False,
    format: str | None = None,
) -> ImuLog:
    """:func:`imuchar.io.read_log` (the same ``options``) in up to ``processes`` parts at
    once, with a bar on stderr if ``progress`` (and stderr is a terminal)."""
    return read_here(
        path, options, format=format, parts=parts(processes), progress=bar if progress else None
    )
