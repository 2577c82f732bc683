"""Checks on input paths that every reader shares (no heavy imports here)."""

from __future__ import annotations

import contextlib
import os
import signal
import stat
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from types import FrameType

from imuchar.errors import LogError, LogFormatError, LogNotFoundError


def file_kind(mode: int) -> str | None:
    """What a file that is not a regular file is (``a FIFO``, ``a character device``...), from
    its ``st_mode``; None for a regular file."""
    if stat.S_ISREG(mode):
        return None
    kinds = (
        (stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    )  # fmt: skip
    return next((name for test, name in kinds if test(mode)), "not a regular file")


def require_file(path: str | os.PathLike[str]) -> Path:
    """``path`` as a Path, if it is a non-empty regular file (a FIFO or a device would block
    the read, or never end).

    Raises
    ------
    LogNotFoundError
        If it does not exist.
    LogFormatError
        If it is a directory, or not a regular file (a FIFO, a device, a socket).
    LogError
        If it is empty or cannot be opened.
    """
    file = Path(path)
    if file.is_dir():
        raise LogFormatError(f"{path} is a directory; give the log file inside it")
    try:
        info = file.stat()
    except FileNotFoundError as exc:
        raise LogNotFoundError(f"{path}: no such file; check the path") from exc
    except OSError as exc:
        raise LogError(f"{path}: cannot open ({exc.strerror or exc}); check it") from exc
    kind = file_kind(info.st_mode)
    if kind is not None:
        raise LogFormatError(
            f"{path} is {kind}, not a regular file; give the log file itself (imuchar reads a "
            "log from a file, not from a stream or a device)"
        )
    size = info.st_size
    if size == 0:
        raise LogError(f"{path}: the file is empty (0 bytes); give a log with samples")
    return file


@contextlib.contextmanager
def watch_interrupts() -> Iterator[Callable[[], bool]]:
    """Within the block, note whether Ctrl-C (SIGINT) arrived; yields a function that says so.

    Ctrl-C still raises KeyboardInterrupt as usual; but a library that calls back into Python
    (pandas reading from a file object, sqlite) may turn that KeyboardInterrupt into an error
    of its own ("Calling read(nbytes) on source failed"), which the reader must not take for a
    damaged file.  Only Python's default SIGINT handler, in the main thread, is replaced (and
    restored after); elsewhere the function always answers False.
    """
    hit = False

    def handler(signum: int, frame: FrameType | None) -> None:
        nonlocal hit
        hit = True
        raise KeyboardInterrupt

    main = threading.current_thread() is threading.main_thread()
    if not main or signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield lambda: False
        return
    signal.signal(signal.SIGINT, handler)
    try:
        yield lambda: hit
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
