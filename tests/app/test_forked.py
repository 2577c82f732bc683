"""imuchar.app.forked: pieces of work in forked copies, this process the fallback for each."""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from imuchar.app import forked

pytestmark = pytest.mark.skipif(not forked.can_fork(), reason="forks only on Linux")

PARENT = os.getpid()


def _in_copy() -> bool:
    return os.getpid() != PARENT


def test_each_piece_but_the_first_runs_in_a_copy_and_its_arrays_come_back(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    reads: list[int] = []
    real_read = forked._read_exactly

    def read_exactly(fd: int, n: int) -> bytearray | None:
        reads.append(n)
        return real_read(fd, n)

    monkeypatch.setattr(forked, "_read_exactly", read_exactly)
    rng = np.random.default_rng(3)
    big = rng.standard_normal((300_000, 3))  # 7 MB: more than a pipe holds
    ints = rng.integers(-(2**62), 2**62, 1000)
    got = forked.in_parallel(
        [
            lambda: ("here", os.getpid()),
            lambda: ("copy", os.getpid(), big[::1], ints[100:200], big[:, 1].copy()),
            lambda: ("copy", os.getpid(), [big[:10]], {"k": ints}),
        ]
    )
    assert got[0] == ("here", PARENT)
    name, pid, whole, part, column = got[1]
    assert name == "copy" and pid != PARENT
    assert whole.tobytes() == big.tobytes() and whole.dtype == big.dtype
    assert part.tobytes() == ints[100:200].tobytes()
    np.testing.assert_array_equal(column, big[:, 1])
    whole[0, 0] = 1.0  # what comes back is this process's own, writable memory
    assert got[2][1] not in (PARENT, pid)
    np.testing.assert_array_equal(got[2][2][0], big[:10])
    np.testing.assert_array_equal(got[2][3]["k"], ints)
    assert max(reads) >= big.nbytes  # the arrays came up the pipe, as raw bytes


def test_a_piece_that_fails_in_its_copy_is_redone_here() -> None:
    def fails_in_copy() -> int:
        if _in_copy():
            raise RuntimeError("only in the copy")
        return os.getpid()

    def dies_in_copy() -> int:
        if _in_copy():
            os.kill(os.getpid(), signal.SIGKILL)
        return os.getpid()

    def unpicklable() -> object:
        return lambda: os.getpid()  # a lambda does not pickle: it cannot come back

    got = forked.in_parallel([lambda: 0, fails_in_copy, dies_in_copy, unpicklable])
    assert got[:3] == [0, PARENT, PARENT]
    assert callable(got[3])  # made here: a lambda cannot come back from a copy


def test_an_error_of_a_piece_is_raised_here_as_without_copies() -> None:
    def bad() -> None:
        raise ValueError("no such channel: gyro_w")

    with pytest.raises(ValueError, match="no such channel: gyro_w"):
        forked.in_parallel([lambda: 1, bad])
    with pytest.raises(ValueError, match="no such channel: gyro_w"):
        forked.in_parallel([bad, lambda: 1])


def test_ctrl_c_here_stops_and_reaps_every_copy(tmp_path: Path) -> None:
    marker = tmp_path / "pid"

    def sleeper() -> None:
        marker.write_text(str(os.getpid()))
        time.sleep(60)

    def interrupted() -> None:
        deadline = time.monotonic() + 10
        while not marker.exists() and time.monotonic() < deadline:
            time.sleep(0.01)
        raise KeyboardInterrupt

    started = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        forked.in_parallel([interrupted, sleeper])
    assert time.monotonic() - started < 20  # not the copy's 60 s
    pid = int(marker.read_text())
    with pytest.raises((ProcessLookupError, ChildProcessError)):
        os.waitpid(pid, os.WNOHANG)  # already reaped: no zombie left behind
        os.kill(pid, 0)


def test_no_copy_with_another_thread_running_or_when_told_not_to() -> None:
    assert forked.in_parallel([os.getpid, os.getpid], fork=False) == [PARENT, PARENT]
    stop = threading.Event()
    other = threading.Thread(target=stop.wait)
    other.start()
    try:
        assert not forked.can_fork()
        assert forked.in_parallel([os.getpid, os.getpid]) == [PARENT, PARENT]
    finally:
        stop.set()
        other.join()
    assert forked.can_fork()
    assert forked.in_parallel([os.getpid]) == [PARENT]
    assert forked.in_parallel([]) == []


def test_ctrl_c_while_a_copy_is_reaped_still_reaps_every_copy(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Ctrl-C is held back while a copy is closed and reaped, then raised: no descriptor is
    closed twice, no reaped pid is signalled, and the other copies are stopped and reaped."""
    real_reap = forked._reap
    reaped: list[int] = []

    def reap(pid: int) -> None:
        real_reap(pid)
        reaped.append(pid)
        if len(reaped) == 1:
            os.kill(os.getpid(), signal.SIGINT)  # arrives inside the held-back block

    monkeypatch.setattr(forked, "_reap", reap)
    with pytest.raises(KeyboardInterrupt):
        forked.in_parallel([lambda: 0, lambda: 1, lambda: time.sleep(30), lambda: 3])
    assert len(reaped) == 3  # the first, then the two still running, stopped
    with pytest.raises(ChildProcessError):
        os.waitpid(-1, os.WNOHANG)  # no child left at all


def test_no_descriptor_left_for_a_pipe_means_the_piece_is_done_here(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def no_pipe() -> tuple[int, int]:
        raise OSError(24, "Too many open files")

    monkeypatch.setattr(os, "pipe", no_pipe)
    assert forked.in_parallel([os.getpid, os.getpid]) == [PARENT, PARENT]


def test_small_results_take_the_pipe_and_hold_no_descriptor() -> None:
    before = len(os.listdir("/proc/self/fd"))
    kept = [forked.in_parallel([lambda: 0, lambda: np.arange(1000)])[1] for _ in range(20)]
    assert all(k.tobytes() == np.arange(1000).tobytes() for k in kept)
    assert len(os.listdir("/proc/self/fd")) == before
