"""Ctrl-C while a log is read: exit status 130 and how far the read got, never a traceback and
never a "damaged file" (libraries that turn the KeyboardInterrupt into an error of their own)."""

from __future__ import annotations

import os
import re
import signal
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pandas as pd
import pytest

from imuchar.errors import LogError, ReadInterrupted
from imuchar.io.mcap import McapContainer
from imuchar.io.messages import RawBatch
from tests.badinput.helpers import run, still_log, write_format


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("logs")
    log = still_log(60.0)
    return {fmt: write_format(log, folder, fmt) for fmt in ("csv", "mcap")}


def _interrupted(result: Any, path: Path) -> str:
    assert result.code == 130, (result.code, result.stderr)
    assert "Traceback" not in result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"imuchar: interrupted while reading {path}: ")
    line: str = lines[0]
    return line


def _batches_then(monkeypatch: pytest.MonkeyPatch, after: int, then: Any) -> dict[str, int]:
    """McapContainer.batches yields ``after`` real batches, then calls ``then()``."""
    real = McapContainer.batches
    seen = {"messages": 0}

    def batches(self: McapContainer, topics: Any, log_times: bool = True) -> Iterator[RawBatch]:
        for k, batch in enumerate(real(self, topics, log_times=log_times)):
            if k == after:
                then()
            seen["messages"] += len(batch)
            yield batch

    monkeypatch.setattr(McapContainer, "batches", batches)
    return seen


def _ctrl_c() -> None:
    raise KeyboardInterrupt


def test_ctrl_c_while_an_mcap_is_read_says_how_far(
    logs: dict[str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    seen = _batches_then(monkeypatch, 1, _ctrl_c)
    line = _interrupted(run("allan", logs["mcap"]), logs["mcap"])
    done = seen["messages"]
    assert 0 < done < 6000
    assert line.endswith(f": {done:,} of 6,000 messages ({100 * done / 6000:.0f}%)")


def test_ctrl_c_that_a_library_turns_into_an_error_is_still_ctrl_c(
    logs: dict[str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A real SIGINT, caught by the library and raised again as its own error."""

    def library_swallows_sigint() -> None:
        try:
            os.kill(os.getpid(), signal.SIGINT)
        except KeyboardInterrupt:
            raise LogError("the read failed") from None

    _batches_then(monkeypatch, 1, library_swallows_sigint)
    _interrupted(run("allan", logs["mcap"]), logs["mcap"])


def test_ctrl_c_while_a_csv_is_parsed(
    logs: dict[str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    size = logs["csv"].stat().st_size
    real = pd.read_csv

    def read_csv(handle: Any, **kwargs: Any) -> Any:
        if kwargs.get("nrows") == 0:  # the header, read first
            return real(handle, **kwargs)
        handle.read(size // 3)
        raise KeyboardInterrupt

    monkeypatch.setattr(pd, "read_csv", read_csv)
    line = _interrupted(run("allan", logs["csv"]), logs["csv"])
    shown = f"{size // 3 / 1e6:,.1f} MB of {size / 1e6:,.1f} MB (33%)"
    assert line.endswith(shown), line


def test_ctrl_c_that_pandas_turns_into_a_parser_error(
    logs: dict[str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    """pandas' C parser reports a KeyboardInterrupt raised in its read() as "Calling
    read(nbytes) on source failed" (measured with a real Ctrl-C on a 90 MB CSV): not a
    damaged file, an interrupted read."""

    real = pd.read_csv

    def read_csv(handle: Any, **kwargs: Any) -> Any:
        if kwargs.get("nrows") == 0:  # the header, read first
            return real(handle, **kwargs)
        handle.read(1000)
        try:
            os.kill(os.getpid(), signal.SIGINT)
        except KeyboardInterrupt:
            pass
        raise pd.errors.ParserError(
            "Error tokenizing data. C error: Calling read(nbytes) on source failed."
        )

    monkeypatch.setattr(pd, "read_csv", read_csv)
    line = _interrupted(run("allan", logs["csv"]), logs["csv"])
    assert "cannot parse" not in line


def test_ctrl_c_after_the_read_is_a_plain_interruption(
    logs: dict[str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    import imuchar.app.channels

    def analyse_log(*args: Any, **kwargs: Any) -> Any:
        raise KeyboardInterrupt

    monkeypatch.setattr(imuchar.app.channels, "analyse_log", analyse_log)
    result = run("allan", logs["mcap"])
    assert result.code == 130 and result.stderr == "imuchar: interrupted\n"


@pytest.mark.parametrize(
    ("args", "text"),
    [
        (("log.mcap", 312_000, 720_000, "messages"), "312,000 of 720,000 messages (43%)"),
        (("log.db3", 5, 0, "messages"), "5 messages"),
        (("log.csv", 45_100_000, 120_000_000, "bytes"), "45.1 MB of 120.0 MB (38%)"),
    ],
)
def test_the_interruption_message(args: tuple[Any, ...], text: str) -> None:
    error = ReadInterrupted(*args)
    assert isinstance(error, KeyboardInterrupt) and not isinstance(error, Exception)
    assert str(error) == f"interrupted while reading {args[0]}: {text}"
    assert re.fullmatch(r"interrupted while reading \S+: .+", error.message)
