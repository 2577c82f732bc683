"""The progress bar of long reads: on a terminal only, after a delay, and it reaches the end."""

from __future__ import annotations

import io
from pathlib import Path

import pytest

from imuchar.app import progress as bags
from imuchar.app.read import read_log
from imuchar.io import write_log
from imuchar.simulate import NoiseModel, simulate


class _Terminal(io.StringIO):
    """A stderr that says it is a terminal, keeping what is written."""

    def isatty(self) -> bool:
        return True


@pytest.fixture(scope="module")
def log_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    log = simulate(100.0, 60.0, gyro=NoiseModel(random_walk=1e-3),
                   accel=NoiseModel(random_walk=1e-3), seed=1)  # fmt: skip
    return write_log(log, tmp_path_factory.mktemp("p") / "log.mcap")


def test_a_bar_on_a_terminal_reaches_the_whole_file(
    log_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import tqdm

    closed: list[tuple[float, float]] = []

    class Spy(tqdm.tqdm):  # type: ignore[type-arg]
        def close(self) -> None:
            closed.append((self.n, self.total))
            super().close()

    monkeypatch.setattr(tqdm, "tqdm", Spy)
    term = _Terminal()
    monkeypatch.setattr(bags.sys, "stderr", term)
    monkeypatch.setattr(bags, "PROGRESS_DELAY_S", 0.0)
    read_log(log_path, progress=True)
    text = term.getvalue()
    size = log_path.stat().st_size
    assert f"reading {log_path}" in text
    assert f"{size / 1000:.0f}k" in text  # the total is the file's size, in bytes
    assert closed[0] == (size, size)  # driven to the end, then closed (tqdm closes again at exit)
    assert text.endswith("\r")


def test_no_bar_when_not_a_terminal_or_not_asked(
    log_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    plain = io.StringIO()
    monkeypatch.setattr(bags.sys, "stderr", plain)
    monkeypatch.setattr(bags, "PROGRESS_DELAY_S", 0.0)
    read_log(log_path, progress=True)
    assert plain.getvalue() == ""
    term = _Terminal()
    monkeypatch.setattr(bags.sys, "stderr", term)
    read_log(log_path, progress=False)
    assert term.getvalue() == ""


def test_a_short_read_shows_no_bar_within_the_delay(
    log_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With the real delay (2 s) a read of a fraction of a second prints nothing."""
    term = _Terminal()
    monkeypatch.setattr(bags.sys, "stderr", term)
    read_log(log_path, progress=True)
    assert "reading" not in term.getvalue()


def test_a_bar_of_a_read_in_parts_moves_for_the_whole_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The first part's bar stands for the file: it passes half way before the read ends."""
    import tqdm

    from imuchar.app import forked

    if not forked.can_fork():
        pytest.skip("forks only on Linux")
    log = simulate(100.0, 120.0, gyro=NoiseModel(random_walk=1e-3),
                   accel=NoiseModel(random_walk=1e-3), seed=2)  # fmt: skip
    path = write_log(log, tmp_path / "log.mcap", chunk_size=1 << 14)
    size = path.stat().st_size
    shown: list[float] = []

    class Spy(tqdm.tqdm):  # type: ignore[type-arg]
        def update(self, n: float | None = 1) -> bool | None:
            out = super().update(n)
            shown.append(self.n)
            return out

    monkeypatch.setattr(tqdm, "tqdm", Spy)
    monkeypatch.setattr(forked, "MIN_SAMPLES", 0)
    term = _Terminal()
    monkeypatch.setattr(bags.sys, "stderr", term)
    monkeypatch.setattr(bags, "PROGRESS_DELAY_S", 0.0)
    read_log(path, progress=True, processes=2)
    assert shown[-1] == size
    assert max(n for n in shown[:-1]) > 0.7 * size  # the first half, scaled to the whole
