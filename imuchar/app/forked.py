"""Pieces of a job at once: the first here, the others in forked copies of this process.

On Linux a fork costs about a millisecond and the copy sees every array of this process
without copying it, where a fresh interpreter (``spawn``, ``forkserver``) costs 0.15-0.2 s of
start-up and a copy of the data: as much as the whole analysis of an hour's log.  The copy is
only an accelerator.  Whatever goes wrong in it (an exception, a signal, no memory, a result
that does not pickle), this process does that piece itself, so the results and the errors are
the same with the copy or without it.

Only where a fork is safe: Linux (on macOS the system libraries are not fork-safe), in a
process with no other Python thread.  numpy's OpenBLAS keeps a pool of threads of its own; it
stops them in its ``pthread_atfork`` handler, which is why Python's warning about forking a
multi-threaded process (3.12 and later; it counts the OpenBLAS threads) is silenced here.
Ctrl-C (and SIGTERM, which the CLI raises as Ctrl-C) stops and reaps every copy.  A copy is
in its parent's process group, and on Linux asks the kernel to kill it when its parent dies
(``PR_SET_PDEATHSIG``): a parent killed outright (SIGKILL) leaves no copy running.
"""

from __future__ import annotations

import contextlib
import ctypes
import fcntl
import mmap
import os
import pickle
import signal
import struct
import sys
import threading
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, NoReturn, TypeVar

import numpy as np
import numpy.typing as npt

__all__ = [
    "COPY_BUDGET_BYTES",
    "MIN_SAMPLES",
    "can_fork",
    "die_with_parent",
    "in_parallel",
    "shared_empty",
]

#: What the copies may add to the peak memory together (the analysis adds a quarter of the
#: log's arrays to it: :func:`imuchar.analysis._pieces`); callers use fewer copies, or none,
#: where their pieces would need more.  It is the constant term of the memory target of a
#: long log (1.5 times the decoded arrays plus 200 MB).  A read in parts needs none: its
#: parts fill slots of arrays made by :func:`shared_empty`.
COPY_BUDGET_BYTES = 200_000_000
#: Samples (per channel, or messages to read) below which a copy costs more than it saves:
#: a fork and the result's way back take a few milliseconds, what 200,000 samples take to
#: read or to analyse on one core.
MIN_SAMPLES = 200_000

T = TypeVar("T")

_LENGTH = struct.Struct("<q")
_FAILED = -1  # the copy's one word when its piece failed: this process redoes the piece
_LOST = object()  # what :func:`_receive` gives for a copy that failed
_PIPE_BYTES = 1 << 20  # the pipe's buffer (Linux's most for a user: /proc/sys/fs/pipe-max-size)


def can_fork() -> bool:
    """Whether :func:`in_parallel` would fork here (Linux, ``os.fork``, no other Python thread)."""
    return (
        sys.platform.startswith("linux")
        and hasattr(os, "fork")
        and threading.active_count() == 1
        and threading.current_thread() is threading.main_thread()
    )


def in_parallel(parts: Sequence[Callable[[], T]], *, fork: bool = True) -> list[T]:
    """``[part() for part in parts]``, the first here and each other in a forked copy.

    Parameters
    ----------
    parts : sequence of callable
        The work, cut in pieces; what each but the first returns must pickle (numpy arrays
        travel as raw bytes, out of band).  No piece may depend on another's side effects:
        a copy's changes to memory are its own.
    fork : bool
        False runs every piece here, one after the other (as where :func:`can_fork` is False).

    Returns
    -------
    list
        What each piece returned, in order.

    Raises
    ------
    Exception
        What the first piece raises; and what another raises when this process redoes it after
        its copy failed.
    """
    if len(parts) < 2 or not (fork and can_fork()):
        return [part() for part in parts]
    copies: list[_Copy | None] = []
    try:
        for part in parts[1:]:
            with _no_interrupts():  # a Ctrl-C here would leave a copy untracked
                copies.append(_start(part, [c.pipe for c in copies if c is not None]))
        results: list[Any] = [parts[0]()]
        for i, copy in enumerate(copies):
            got = _LOST if copy is None else _receive(copy)
            if copy is not None:
                with _no_interrupts():  # closed and reaped once, whatever arrives
                    copies[i] = None
                    copy.close()
                    _reap(copy.pid)
            results.append(got)
    finally:
        with _no_interrupts():  # on an error or Ctrl-C above: the copies still running
            for copy in copies:
                if copy is not None:
                    copy.close()
                    _stop(copy.pid)
    return [part() if got is _LOST else got for part, got in zip(parts, results, strict=True)]


_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def die_with_parent(parent: int) -> None:
    """In a child process: be killed (SIGKILL) when the parent ``parent`` ends, however it
    ends (Linux's ``PR_SET_PDEATHSIG``; elsewhere nothing is asked).  If the parent is gone
    already, end now."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError, TypeError):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    if os.getppid() != parent:  # it died before the request was made
        os._exit(1)


def shared_empty(shape: int | tuple[int, ...], dtype: npt.DTypeLike) -> npt.NDArray[Any]:
    """An uninitialised array in memory shared with the copies forked after it is made
    (an anonymous shared mapping): what a copy writes there, this process sees.  Its pages
    are allocated as they are first written, like ``np.empty``'s."""
    dtype = np.dtype(dtype)
    count = int(np.prod(shape))
    area = mmap.mmap(-1, max(1, count * dtype.itemsize))  # MAP_SHARED | MAP_ANONYMOUS
    out: npt.NDArray[Any] = np.frombuffer(area, dtype=dtype, count=count).reshape(shape)
    return out


@dataclass
class _Copy:
    """A forked copy: its pid and the read end of its pipe."""

    pid: int
    pipe: int

    def close(self) -> None:
        """Close its pipe (once: a second call does nothing)."""
        if self.pipe >= 0:
            os.close(self.pipe)
        self.pipe = -1


@contextlib.contextmanager
def _no_interrupts() -> Iterator[None]:
    """Hold Ctrl-C (SIGINT) and SIGTERM back until the block is done; they are raised right
    after."""
    held = {signal.SIGINT, signal.SIGTERM}
    signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, held)


def _start(part: Callable[[], Any], others: list[int]) -> _Copy | None:
    """Fork a copy that runs ``part``; ``others`` are the pipes of the earlier copies, which
    the new one closes (so that a copy whose parent died finds its pipe closed).  None: no
    copy could be made (no file descriptor, memory or process left): the piece is done here.
    """
    made: list[int] = []
    try:
        read_fd, write_fd = os.pipe()
        made += [read_fd, write_fd]
        with contextlib.suppress(AttributeError, OSError):  # fewer trips for large results
            fcntl.fcntl(write_fd, fcntl.F_SETPIPE_SZ, _PIPE_BYTES)
        parent = os.getpid()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)  # OpenBLAS: see above
            pid = os.fork()
    except OSError:
        for fd in made:
            os.close(fd)
        return None
    if pid == 0:  # the copy: never returns into the caller's frames
        for fd in [read_fd, *others]:
            os.close(fd)
        _child(part, write_fd, parent)
    os.close(write_fd)
    return _Copy(pid, read_fd)


def _child(work: Callable[[], Any], fd: int, parent: int) -> NoReturn:
    """Run ``work`` and send its result up the pipe (its arrays as raw bytes after the
    pickle); end the process without cleaning up, and with ``parent`` if it ends first."""
    status = 1
    try:
        for sig in (signal.SIGINT, signal.SIGTERM):  # the parent reports them
            signal.signal(sig, signal.SIG_DFL)
        die_with_parent(parent)
        held = {signal.SIGINT, signal.SIGTERM}
        signal.pthread_sigmask(signal.SIG_UNBLOCK, held)  # held by _no_interrupts
        try:
            buffers: list[pickle.PickleBuffer] = []
            head = pickle.dumps(work(), protocol=5, buffer_callback=buffers.append)
            views = [b.raw() for b in buffers]
        except BaseException:
            _write_all(fd, _LENGTH.pack(_FAILED))
        else:
            words = [len(views), *(v.nbytes for v in views), len(head)]
            _write_all(fd, b"".join(_LENGTH.pack(w) for w in words) + head)
            for view in views:
                _write_all(fd, view)
            status = 0
    finally:
        os._exit(status)


def _write_all(fd: int, data: bytes | memoryview) -> None:
    view = memoryview(data).cast("B")
    while view.nbytes:
        view = view[os.write(fd, view) :]


def _read_exactly(fd: int, n: int) -> bytearray | None:
    out = bytearray(n)
    view = memoryview(out)
    got = 0
    while got < n:
        k = os.readv(fd, [view[got:]])
        if k == 0:
            return None  # the copy ended early
        got += k
    return out


def _read_length(fd: int) -> int | None:
    raw = _read_exactly(fd, _LENGTH.size)
    return None if raw is None else int(_LENGTH.unpack(raw)[0])


def _receive(copy: _Copy) -> Any:
    """The copy's result, or :data:`_LOST` if it failed or ended before sending it all."""
    fd = copy.pipe
    count = _read_length(fd)
    if count is None or count == _FAILED:
        return _LOST
    words = [_read_length(fd) for _ in range(count + 1)]
    if any(w is None for w in words):
        return _LOST
    *sizes, size = (int(w or 0) for w in words)
    head = _read_exactly(fd, size)
    if head is None:
        return _LOST
    buffers: list[Any] = []
    for n in sizes:
        buffer = _read_exactly(fd, n)
        if buffer is None:
            return _LOST
        buffers.append(buffer)
    try:
        return pickle.loads(head, buffers=buffers)
    except Exception:
        return _LOST


def _reap(pid: int) -> None:
    try:
        os.waitpid(pid, 0)
    except ChildProcessError:
        pass


def _stop(pid: int) -> None:
    try:
        os.kill(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    _reap(pid)
