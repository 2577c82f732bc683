"""Hypothesis fuzzing of every reader and of the CSV sniffing.

Real small files from :func:`imuchar.simulate.simulate` in every format, mutated (bits
flipped, cut short, bytes inserted, deleted or repeated), and CSV text made up from names,
separators and tokens.  The property: ``read_log`` and ``describe_log`` (``imuchar info``)
return, or raise an :class:`imuchar.errors.ImucharError`; nothing else escapes, and no input
takes more than a few seconds.  The examples that found bugs stay as ``@example`` cases.
"""

from __future__ import annotations

import contextlib
import shutil
import signal
from collections.abc import Iterator
from datetime import timedelta
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from imuchar.errors import ImucharError
from imuchar.io import ReadOptions, read_log, write_log
from imuchar.io.info import describe_log
from imuchar.simulate import NoiseModel, simulate

#: Seconds one example may take before the watchdog calls it a hang (a read of these small
#: files takes 5-50 ms).
WATCHDOG_S = 10
SETTINGS = settings(
    derandomize=True,
    database=None,
    deadline=timedelta(seconds=3),
    suppress_health_check=[HealthCheck.too_slow],
)


class Hang(Exception):
    """An example that ran past :data:`WATCHDOG_S`."""


@contextlib.contextmanager
def watchdog(seconds: int = WATCHDOG_S) -> Iterator[None]:
    """Raise :class:`Hang` in the main thread if the block runs longer than ``seconds``."""

    def expire(signum: int, frame: Any) -> None:
        raise Hang(f"no answer after {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def _answers(path: Path) -> None:
    """The property: each reader returns, or raises an ImucharError."""
    for read in (read_log, describe_log):
        with watchdog(), contextlib.suppress(ImucharError):
            read(path)


# --- mutated files of every format ---------------------------------------------------------

#: name -> (write options, storage file inside a ROS 2 bag folder or None)
SOURCES: dict[str, dict[str, Any]] = {
    "log.csv": {},
    "log.parquet": {},
    "zstd.mcap": {"compression": "zstd", "chunk_size": 2000},
    "ros1.mcap": {"encoding": "ros1", "compression": "lz4", "chunk_size": 2000},
    "plain.mcap": {"compression": "none", "chunk_size": 2000},
    "plain.bag": {"compression": "none", "chunk_bytes": 2000},
    "lz4.bag": {"compression": "lz4", "chunk_bytes": 2000},
    "sqlite3": {"format": "ros2", "storage": "sqlite3"},
    "mcap": {"format": "ros2", "storage": "mcap"},
}


@pytest.fixture(scope="module")
def sources(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """One second at 50 Hz in each format: a few kilobytes, several chunks each."""
    folder = tmp_path_factory.mktemp("fuzz-sources")
    log = simulate(50.0, 1.0, gyro=NoiseModel(random_walk=1e-3),
                   accel=NoiseModel(random_walk=1e-2), seed=3, t0_s=1.7e9)  # fmt: skip
    found = {}
    for name, options in SOURCES.items():
        target = folder / (f"bag-{name}" if "format" in options else name)
        found[name] = write_log(log, target, **options)
    return found


def _storage(path: Path) -> Path:
    if path.is_dir():
        return next(p for p in sorted(path.iterdir()) if p.suffix in (".db3", ".mcap"))
    return path


Mutation = tuple[str, float, int, int]
MUTATIONS = st.tuples(
    st.sampled_from(["flip", "cut", "insert", "delete", "repeat", "zero"]),
    st.floats(0.0, 1.0, exclude_max=True),  # where, as a share of the file
    st.integers(0, 255),  # a byte, or a bit number
    st.integers(1, 600),  # how many bytes
)


def mutate(data: bytes, mutations: list[Mutation]) -> bytes:
    out = bytearray(data)
    for kind, where, value, size in mutations:
        if not out:
            break
        at = int(where * len(out))
        if kind == "flip":
            out[at] ^= 1 << (value % 8)
        elif kind == "cut":
            del out[at:]
        elif kind == "insert":
            out[at:at] = bytes([value]) * size
        elif kind == "delete":
            del out[at : at + size]
        elif kind == "repeat":
            out[at:at] = out[at : at + size]
        else:
            out[at : at + size] = bytes(len(out[at : at + size]))
    return bytes(out)


@pytest.fixture(scope="module")
def scratch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


@pytest.mark.parametrize("name", list(SOURCES))
@settings(SETTINGS, max_examples=40)
@given(mutations=st.lists(MUTATIONS, min_size=1, max_size=4))
@example(mutations=[("cut", 0.5, 0, 1)])
@example(mutations=[("zero", 0.05, 0, 600)])
def test_mutated_files_give_a_log_or_an_imuchar_error(
    sources: dict[str, Path], scratch: Path, name: str, mutations: list[Mutation]
) -> None:
    source = sources[name]
    target = scratch / source.name
    if target.is_dir():
        shutil.rmtree(target)
    if source.is_dir():
        shutil.copytree(source, target)
    else:
        shutil.copyfile(source, target)
    storage = _storage(target)
    storage.write_bytes(mutate(storage.read_bytes(), mutations))
    _answers(target)


# --- CSV text -------------------------------------------------------------------------------

NAMES = ["t", "time", "timestamp_ns", "t [ms]", "gx", "gy", "gz", "gyro_x", "gyro_y", "gyro_z",
         "ax", "ay", "az", "accel_x", "accel_y", "accel_z", "gx [deg/s]", "x", "", '"gx"',
         "#timestamp [ns]"]  # fmt: skip
TOKENS = ["0", "1", "-1", "0.01", "1e308", "1e309", "nan", "inf", "-inf", "", " ", "1,5",
          '"1.5"', "abc", "0x10", "9.81", "1e-300", "True", "-0", "1_000", '"', "'", "\ufeff",
          "1e", "+"]  # fmt: skip


@st.composite
def csv_texts(draw: st.DrawFn) -> str:
    sep = draw(st.sampled_from([",", ";", "\t", " "]))
    header = sep.join(draw(st.lists(st.sampled_from(NAMES), min_size=0, max_size=8)))
    rows = draw(st.lists(st.lists(st.one_of(
        st.sampled_from(TOKENS),
        st.floats(allow_nan=True, allow_infinity=True).map(repr),
        st.integers(-(2**63), 2**64).map(str),
    ), max_size=9), max_size=12))  # fmt: skip
    eol = draw(st.sampled_from(["\n", "\r\n", "\r"]))
    body = eol.join(sep.join(r) for r in rows)
    text = header + eol + body + draw(st.sampled_from(["", eol]))
    if draw(st.booleans()):
        text = "\ufeff" + text
    return text


@settings(SETTINGS, max_examples=150)
@given(text=csv_texts())
# Found by fuzzing: a file of a byte-order mark and blank lines raised pandas' EmptyDataError,
# and a header with an unclosed quote pandas' ParserError, both as tracebacks.
@example(text="\ufeff\n\n\n")
@example(text="\ufeff\r\r\r\r")
@example(text='\ufefft [ms]\taz\t"gx')
def test_csv_text_gives_a_log_or_an_imuchar_error(scratch: Path, text: str) -> None:
    path = scratch / "fuzz.csv"
    path.write_bytes(text.encode("utf-8", "surrogatepass"))
    _answers(path)
    for rate in (None, 100.0):
        with watchdog(), contextlib.suppress(ImucharError):
            read_log(path, ReadOptions(rate_hz=rate))


def test_the_watchdog_bites() -> None:
    """The control case: a block that hangs is stopped and named."""
    import time

    with pytest.raises(Hang), watchdog(1):
        time.sleep(5)


def test_a_parquet_footer_whose_schema_disagrees_with_its_chunks(tmp_path: Path) -> None:
    """Found by fuzzing: one flipped bit in the footer made column t FLOAT in the schema and
    DOUBLE in its chunk, and reading the chunk's statistics aborted the whole process inside
    pyarrow (std::terminate).  Run in a child process, so that an abort fails this test
    rather than ending the test session."""
    import subprocess
    import sys

    log = simulate(50.0, 2.0, gyro=NoiseModel(random_walk=1e-3), seed=1)
    path = write_log(log, tmp_path / "log.parquet")
    data = path.read_bytes()
    double_t = b"\x15\x0a%\x02\x18\x01t"  # SchemaElement: type DOUBLE, required, name "t"
    assert data.count(double_t) == 1
    path.write_bytes(data.replace(double_t, b"\x15\x08%\x02\x18\x01t"))  # type FLOAT
    code = (
        "import sys\nfrom imuchar.errors import ImucharError\nfrom imuchar.io import read_log\n"
        "from imuchar.io.info import describe_log\n"
        "for read in (read_log, describe_log):\n"
        "    try:\n        read(sys.argv[1])\n    except ImucharError as exc:\n"
        "        print(exc)\n"
    )
    done = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True,
                          text=True, timeout=60)  # fmt: skip
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert len(lines) == 2 and all("column t is FLOAT in the schema but DOUBLE" in s for s in lines)
