"""The promise every hostile case checks: ``python -m imuchar ...`` run on a crafted input
ends within its time, under its memory, with exit status 1 or 2 and one line per message on
stderr (never a traceback), changes and creates no file but the outputs it was asked for,
leaves nothing in the temporary folder, and leaves no process behind.

A case runs the real CLI in a child process: an address-space limit (``RLIMIT_AS``) is its
backstop against a runaway allocation, and its peak resident memory is read from the kernel
(``wait4``'s ``ru_maxrss``) and held to :data:`PEAK_MB`.  The child's ``TMPDIR`` is a private
folder of the case, so a scratch file left anywhere a library puts one is seen.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import resource
import signal
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

#: The peak resident memory a run on a crafted file of under 1 MB may reach (issue 21).
PEAK_MB = 1024
#: The address space a run may map: a backstop, well above PEAK_MB (numpy, pyarrow and their
#: thread pools map far more than they touch).
ADDRESS_SPACE_MB = 6144
#: The time a run may take (issue 21: every run ends within 60 s on this machine).
TIMEOUT_S = 60.0
#: The longest line a message may be (a warning that lists 10^5 files in full is a defect).
LONGEST_LINE = 2000
ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class Run:
    """What one run did."""

    args: tuple[str, ...]
    code: int
    stdout: str
    stderr: str
    seconds: float
    peak_mb: float

    def __str__(self) -> str:
        return (
            f"imuchar {' '.join(self.args)[:300]}: exit {self.code} in {self.seconds:.1f} s, "
            f"peak {self.peak_mb:.0f} MB\nstderr: {self.stderr[:2000]}"
        )


def _limit() -> None:  # in the child, before exec
    size = ADDRESS_SPACE_MB * 1024 * 1024
    resource.setrlimit(resource.RLIMIT_AS, (size, size))
    os.setsid()  # its own process group, so that what it leaves can be found and killed


def _snapshot(folder: Path) -> dict[str, tuple[int, str]]:
    """Every file under ``folder``: size and a digest of its first MB (for files of crafted
    inputs, which are small; a bomb's output would differ in size)."""
    out = {}
    for path in sorted(folder.rglob("*")):
        if path.is_file() and not path.is_symlink():
            with path.open("rb") as handle:
                digest = hashlib.sha256(handle.read(1 << 20)).hexdigest()
            out[str(path.relative_to(folder))] = (path.stat().st_size, digest)
        elif path.is_dir() and not any(path.iterdir()):
            out[str(path.relative_to(folder)) + "/"] = (0, "")
    return out


def _alive_with(token: str) -> list[int]:
    """The processes whose environment holds ``token``."""
    found = []
    needle = f"IMUCHAR_HOSTILE_RUN={token}".encode()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            environ = (entry / "environ").read_bytes()
            state = (entry / "stat").read_text().split(") ", 1)[1][:1]
        except OSError:
            continue
        if needle in environ and state != "Z":
            found.append(int(entry.name))
    return found


def run(
    args: Sequence[str | os.PathLike[str]],
    folder: Path,
    *,
    outputs: Sequence[str] = (),
    timeout_s: float = TIMEOUT_S,
    stdin: bytes | None = None,
    expect_success: bool = False,
) -> Run:
    """Run ``python -m imuchar *args`` with ``folder`` as its working folder and check the
    promise; ``outputs`` are the names (relative to ``folder``) it may create or change.
    With ``expect_success`` the run is to end with exit 0 (a damaged file read in part, with
    a warning), the rest of the promise as ever.

    Returns the run for the case's own checks (its exit status, its message).
    """
    argv = tuple(str(a) for a in args)
    scratch = folder / ".tmp-of-the-run"
    scratch.mkdir(exist_ok=True)
    before = _snapshot(folder)
    token = uuid.uuid4().hex
    env = {
        **os.environ,
        "TMPDIR": str(scratch),
        "IMUCHAR_HOSTILE_RUN": token,
        "PYTHONPATH": str(ROOT),
        "PYTHONWARNINGS": "ignore",
    }
    start = time.monotonic()
    child = subprocess.Popen(
        [sys.executable, "-m", "imuchar", *argv], cwd=folder, env=env,
        stdin=subprocess.PIPE if stdin is not None else subprocess.DEVNULL,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, preexec_fn=_limit,
    )  # fmt: skip
    streams: dict[str, bytes] = {}
    readers = [
        threading.Thread(target=lambda k=k, s=s: streams.__setitem__(k, s.read()))
        for k, s in (("out", child.stdout), ("err", child.stderr))
    ]
    for reader in readers:
        reader.start()
    if stdin is not None and child.stdin is not None:
        with contextlib.suppress(BrokenPipeError):
            child.stdin.write(stdin)
        child.stdin.close()
    status, usage = _wait(child.pid, start + timeout_s)
    for reader in readers:
        reader.join()
    for pipe in (child.stdout, child.stderr):
        if pipe is not None:
            pipe.close()
    if status is None:
        raise AssertionError(f"imuchar {' '.join(argv)[:300]}: still running after {timeout_s} s")
    child.returncode = os.waitstatus_to_exitcode(status)
    result = Run(
        argv, child.returncode, streams["out"].decode(errors="replace"),
        streams["err"].decode(errors="replace"), time.monotonic() - start, usage / 1024,
    )  # fmt: skip
    _check(result, folder, before, scratch, token, outputs, expect_success)
    return result


def _wait(pid: int, deadline: float) -> tuple[int | None, float]:
    """The wait status and peak resident memory (kB, the child's and the descendants it
    waited for) of ``pid``; (None, 0) and the process group killed at ``deadline``."""
    while True:
        done, status, usage = os.wait4(pid, os.WNOHANG)
        if done == pid:
            return status, float(usage.ru_maxrss)
        if time.monotonic() > deadline:
            os.killpg(pid, signal.SIGKILL)
            os.wait4(pid, 0)
            return None, 0.0
        time.sleep(0.01)


def _check(
    result: Run,
    folder: Path,
    before: dict[str, tuple[int, str]],
    scratch: Path,
    token: str,
    outputs: Sequence[str],
    expect_success: bool = False,
) -> None:
    deadline = time.monotonic() + 3.0
    while (alive := _alive_with(token)) and time.monotonic() < deadline:
        time.sleep(0.05)
    for pid in alive:
        os.kill(pid, signal.SIGKILL)
    assert not alive, f"{result}\nleft processes {alive} running"
    assert "Traceback" not in result.stderr, str(result)
    lines = result.stderr.splitlines()
    if expect_success:
        assert result.code == 0, str(result)
    else:
        assert result.code in (1, 2), str(result)
        assert lines and lines[-1].startswith("imuchar: error: "), str(result)
    assert all(line.startswith("imuchar: ") for line in lines), str(result)
    assert max((len(line) for line in lines), default=0) <= LONGEST_LINE, str(result)
    assert result.peak_mb < PEAK_MB, str(result)
    left = sorted(p.name for p in scratch.iterdir())
    assert not left, f"{result}\nleft in the temporary folder: {left[:10]}"
    after = _snapshot(folder)
    changed = sorted(
        name for name in set(before) | set(after)
        if before.get(name) != after.get(name) and name.split("/")[0] not in outputs
    )  # fmt: skip
    assert not changed, f"{result}\nchanged or created: {changed[:10]}"
