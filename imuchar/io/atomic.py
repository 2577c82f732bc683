"""Atomic output: a file is either complete or not written."""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

from imuchar.errors import OutputError


def not_a_file(path: str | os.PathLike[str]) -> str | None:
    """What ``path`` is if it exists and is not a regular file (``"a device"``, ``"a pipe"``,
    ``"a socket"``, ``"a folder"``), else None: an output is renamed over its path, which
    would put a file in the place of a device such as /dev/null."""
    try:
        mode = os.stat(path).st_mode  # through links: /dev/stdout is a device or a pipe
    except OSError:
        return None
    if stat.S_ISREG(mode):
        return None
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISFIFO(mode):
        return "a pipe"
    return "a socket" if stat.S_ISSOCK(mode) else "not a regular file"


def _refuse_special(target: Path) -> None:
    kind = not_a_file(target)
    if kind is not None:
        raise OutputError(
            f"cannot write {target}: it is {kind}, not a file, and an output replaces its "
            "path; give a file name"
        )


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it over ``path`` when the block succeeds.

    On any exception (including KeyboardInterrupt) the temporary file is removed and an
    existing ``path`` is left as it was.

    Raises
    ------
    OutputError
        If the folder does not exist or is not writable, or ``path`` is a device, a pipe, a
        socket or a folder (which the rename would replace).
    """
    target = Path(path)
    _refuse_special(target)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise OutputError(f"cannot write {target}: folder {folder} does not exist; create it first")
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise OutputError(
            f"cannot write {target}: {exc.strerror or exc}; choose a writable folder"
        ) from exc
    os.close(fd)
    tmp = Path(tmp_name)
    # mkstemp makes the file private (0600); an output should get the usual mode (0666 less
    # the umask), as open() would give it.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        yield tmp
        _refuse_special(target)  # again: it may have appeared while the output was written
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
