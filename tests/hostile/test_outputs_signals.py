"""Issue 21, outputs, serializers, signals and child processes: an output never replaces an
input or a device, temporary files have short names and never outlive the run, a full disk is
one line, Kalibr's YAML reads back as the one mapping it should be, the escapes of a bad input
are one line at the boundary, SIGTERM takes Ctrl-C's way out, and no worker or forked copy
outlives its parent.

Every input is made in ``tmp_path``; the CLI runs in a child (:mod:`tests.hostile.harness`)
except where a fault is simulated in this process (CliRunner and monkeypatch).
"""

from __future__ import annotations

import csv
import errno
import io
import json
import os
import signal
import socket
import sqlite3
import stat
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.badinput.helpers import still_log, write_format
from tests.hostile.harness import ROOT, _alive_with, run

FIGURES = ("--arw", "0.2 deg/sqrt(h)", "--rrw", "1 deg/h/sqrt(h)", "--vrw", "0.05 m/s/sqrt(h)",
           "--accel-rrw", "0.001 m/s^2/sqrt(h)", "--rate", "200")  # fmt: skip


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Short logs (10 s at 100 Hz) kept for the module; each case copies what it changes."""
    folder = tmp_path_factory.mktemp("logs")
    log = still_log(10.0)
    formats = ("csv", "ros2-sqlite3", "ros2-mcap")
    return {fmt: write_format(log, folder, fmt, name=fmt.replace("-", "_")) for fmt in formats}


def _copy(source: Path, folder: Path, name: str | None = None) -> Path:
    import shutil

    target = folder / (name or source.name)
    if source.is_dir():
        shutil.copytree(source, target)
    else:
        shutil.copy(source, target)
    return target


def _spec_json(folder: Path) -> Path:
    target = folder / "spec.json"
    empty = {"B": None, "Q": None, "R": None, "bias": None}
    gyro, accel = {"N": 5.8e-5, "K": 8e-8, **empty}, {"N": 8.3e-4, "K": 1.7e-5, **empty}
    doc = {"schema": "imuchar.spec/1", "rate_hz": 200.0, "gyro": gyro, "accel": accel}
    target.write_text(json.dumps(doc))
    return target


# --- an output that names an input: refused before anything runs ---------------------------


def _csv_case(folder: Path, logs: dict[str, Path]) -> tuple[list[str], str]:
    log = _copy(logs["csv"], folder, "log.csv")
    return ["allan", log.name], log.name


def _bag(fmt: str, member: str) -> Callable[[Path, dict[str, Path]], tuple[list[str], str]]:
    def make(folder: Path, logs: dict[str, Path]) -> tuple[list[str], str]:
        bag = _copy(logs[fmt], folder, "bag")
        name = next(p.name for p in bag.iterdir() if p.suffix == member or p.name == member)
        return ["allan", "bag"], f"bag/{name}"

    return make


def _linked(kind: str) -> Callable[[Path, dict[str, Path]], tuple[list[str], str]]:
    def make(folder: Path, logs: dict[str, Path]) -> tuple[list[str], str]:
        log = _copy(logs["csv"], folder, "log.csv")
        if kind == "symlink":
            (folder / "out.json").symlink_to(log.name)
        elif kind == "hardlink":
            os.link(log, folder / "out.json")
        else:  # the same file spelled another way
            (folder / "sub").mkdir()
            return ["allan", "log.csv"], "sub/../log.csv"
        return ["allan", "log.csv"], "out.json"

    return make


def _spec_input(command: str) -> Callable[[Path, dict[str, Path]], tuple[list[str], str]]:
    def make(folder: Path, logs: dict[str, Path]) -> tuple[list[str], str]:
        spec = _spec_json(folder)
        if command == "spec":
            return ["spec", spec.name], spec.name
        return ["drift", "--spec", spec.name, "--duration", "5", "--runs", "20"], spec.name

    return make


def _folder_member(folder: Path, logs: dict[str, Path]) -> tuple[list[str], str]:
    (folder / "logs").mkdir()
    _copy(logs["csv"], folder / "logs", "a.csv")
    _copy(logs["csv"], folder / "logs", "b.csv")
    return ["allan", "logs"], "logs/a.csv"


INPUT_CASES = [
    ("log-as-json", _csv_case, "--json"),
    ("log-as-csv", _csv_case, "--csv"),
    ("log-as-kalibr", _csv_case, "--kalibr"),
    ("ros2-metadata-yaml-as-json", _bag("ros2-sqlite3", "metadata.yaml"), "--json"),
    ("ros2-db3-as-json", _bag("ros2-sqlite3", ".db3"), "--json"),
    ("ros2-db3-as-csv", _bag("ros2-sqlite3", ".db3"), "--csv"),
    ("ros2-mcap-member-as-json", _bag("ros2-mcap", ".mcap"), "--json"),
    ("ros2-mcap-metadata-as-kalibr", _bag("ros2-mcap", "metadata.yaml"), "--kalibr"),
    ("symlink-to-log", _linked("symlink"), "--json"),
    ("hard-link-to-log", _linked("hardlink"), "--json"),
    ("log-spelled-through-dotdot", _linked("dotdot"), "--json"),
    ("spec-input-as-json", _spec_input("spec"), "--json"),
    ("spec-input-as-kalibr", _spec_input("spec"), "--kalibr"),
    ("drift-spec-as-json", _spec_input("drift"), "--json"),
    ("drift-spec-as-csv", _spec_input("drift"), "--csv"),
    ("folder-of-logs-member-as-json", _folder_member, "--json"),
]


@pytest.mark.parametrize(("make", "option"), [c[1:] for c in INPUT_CASES],
                         ids=[c[0] for c in INPUT_CASES])  # fmt: skip
def test_an_output_that_is_an_input_is_refused_before_the_work(
    tmp_path: Path, logs: dict[str, Path], make: Any, option: str
) -> None:
    args, output = make(tmp_path, logs)
    if args[0] == "spec" and option == "--kalibr":
        args += ["--rate", "200"]
    done = run([*args, option, output], tmp_path)  # nothing in the folder may change
    assert done.code == 1 and "would be overwritten" in done.stderr, done
    assert done.stderr.count("\n") == 1, done  # refused before the work: no warning before it


@pytest.mark.parametrize(
    ("options", "words"),
    [(("--json", "out.json", "--csv", "out.json"), "both --json and --csv name it"),
     (("--json", "-", "--csv", "-"), "standard output")],
    ids=["two-outputs-one-file", "two-outputs-to-stdout"],
)  # fmt: skip
def test_two_outputs_on_one_file_are_refused(
    tmp_path: Path, logs: dict[str, Path], options: tuple[str, ...], words: str
) -> None:
    _copy(logs["csv"], tmp_path, "log.csv")
    done = run(["allan", "log.csv", *options], tmp_path)
    assert done.code == 1 and words in done.stderr, done


# --- outputs that exist and are not regular files --------------------------------------------


def _command(kind: str, option: str, target: str) -> list[str]:
    if kind == "allan":
        return ["allan", "log.csv", option, target]
    if kind == "psd":
        return ["psd", "log.csv", option, target]
    if kind == "spec":
        return ["spec", *FIGURES, option, target]
    return ["drift", "--tilt", "1 deg", "--duration", "5", "--runs", "20", option, target]


def _is_device(path: str) -> bool:
    return stat.S_ISCHR(os.stat(path).st_mode)


@pytest.mark.parametrize(
    ("kind", "option"),
    [("allan", "--json"), ("allan", "--csv"), ("allan", "--kalibr"), ("allan", "--plot"),
     ("spec", "--kalibr")],
    ids=["allan-json", "allan-csv", "allan-kalibr", "allan-plot-svg", "spec-kalibr"],
)  # fmt: skip
def test_dev_null_is_written_through_and_stays_a_device(
    tmp_path: Path, logs: dict[str, Path], kind: str, option: str
) -> None:
    _copy(logs["csv"], tmp_path, "log.csv")
    target = "/dev/null"
    args = _command(kind, option, target)
    if option == "--plot":  # a plot's format is its suffix: a link named .svg to the device
        (tmp_path / "null.svg").symlink_to(target)
        args[-1] = "null.svg"
    run(args, tmp_path, expect_success=True)
    assert _is_device(target)
    assert not (tmp_path / "null.svg").exists() or (tmp_path / "null.svg").is_symlink()


@pytest.mark.parametrize(
    ("kind", "option"),
    [("allan", "--json"), ("allan", "--csv"), ("allan", "--kalibr"), ("allan", "--plot"),
     ("psd", "--json"), ("spec", "--json"), ("drift", "--json"), ("drift", "--csv")],
    ids=["allan-json", "allan-csv", "allan-kalibr", "allan-plot-png", "psd-json", "spec-json",
         "drift-json", "drift-csv"],
)  # fmt: skip
def test_dev_full_is_one_line_saying_the_disk_is_full(
    tmp_path: Path, logs: dict[str, Path], kind: str, option: str
) -> None:
    _copy(logs["csv"], tmp_path, "log.csv")
    target = "/dev/full"
    args = _command(kind, option, target)
    if option == "--plot":
        (tmp_path / "full.png").symlink_to(target)
        args[-1] = "full.png"
    done = run(args, tmp_path)
    assert done.code == 1, done
    assert done.stderr.splitlines()[-1] == (
        f"imuchar: error: no space left on device writing {args[-1]}; nothing was written"
    ), done
    assert _is_device(target)


def test_a_pipe_with_a_reader_is_written_through(tmp_path: Path, logs: dict[str, Path]) -> None:
    _copy(logs["csv"], tmp_path, "log.csv")
    fifo = tmp_path / "out.json"
    os.mkfifo(fifo)
    got: list[bytes] = []

    def read() -> None:  # opened non-blocking: the reader never waits for a writer forever
        fd = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)
        end = time.monotonic() + 60
        chunks: list[bytes] = []
        try:
            while time.monotonic() < end:
                try:
                    chunk = os.read(fd, 1 << 16)
                except BlockingIOError:  # a writer, nothing yet
                    chunk = None
                if chunk == b"" and chunks:
                    break  # the writer is done
                if chunk:
                    chunks.append(chunk)
                else:
                    time.sleep(0.01)
        finally:
            os.close(fd)
        got.append(b"".join(chunks))

    reader = threading.Thread(target=read)
    reader.start()
    run(["allan", "log.csv", "--json", "out.json"], tmp_path, expect_success=True)
    reader.join(70)
    assert json.loads(got[0])["schema"] == "imuchar.allan/1"
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_a_pipe_that_no_one_reads_is_an_error_not_a_hang(
    tmp_path: Path, logs: dict[str, Path]
) -> None:
    _copy(logs["csv"], tmp_path, "log.csv")
    os.mkfifo(tmp_path / "out.json")
    done = run(["allan", "log.csv", "--json", "out.json"], tmp_path, timeout_s=30)
    assert "no process reads the pipe" in done.stderr.splitlines()[-1], done
    assert stat.S_ISFIFO(os.stat(tmp_path / "out.json").st_mode)


def test_a_socket_is_refused_before_the_work(tmp_path: Path, logs: dict[str, Path]) -> None:
    _copy(logs["csv"], tmp_path, "log.csv")
    server = socket.socket(socket.AF_UNIX)
    try:
        server.bind(str(tmp_path / "out.json"))
        done = run(["allan", "log.csv", "--json", "out.json"], tmp_path)
        assert "it is a socket" in done.stderr and done.stderr.count("\n") == 1, done
        assert stat.S_ISSOCK(os.stat(tmp_path / "out.json").st_mode)
    finally:
        server.close()


@pytest.mark.parametrize("option", ["--json", "--plot"], ids=["json-folder", "plot-folder"])
def test_a_folder_is_refused_before_the_work(
    tmp_path: Path, logs: dict[str, Path], option: str
) -> None:
    _copy(logs["csv"], tmp_path, "log.csv")
    (tmp_path / "out.png").mkdir()
    (tmp_path / "out.png" / "keep").write_text("kept")
    done = run(["allan", "log.csv", option, "out.png"], tmp_path)
    assert "it is a folder" in done.stderr and done.stderr.count("\n") == 1, done


@pytest.mark.parametrize("kind", ["allan", "spec", "drift"])
def test_dash_is_standard_output_and_holds_the_output_alone(
    tmp_path: Path, logs: dict[str, Path], kind: str
) -> None:
    _copy(logs["csv"], tmp_path, "log.csv")
    done = run(_command(kind, "--json", "-"), tmp_path, expect_success=True)
    assert json.loads(done.stdout)["schema"].startswith("imuchar.")
    assert not (tmp_path / "-").exists()


def test_dash_as_the_plot_is_refused(tmp_path: Path, logs: dict[str, Path]) -> None:
    _copy(logs["csv"], tmp_path, "log.csv")
    done = run(["allan", "log.csv", "--plot", "-"], tmp_path)
    assert "standard output" in done.stderr, done


def test_dev_stdout_is_written_through_after_the_table(
    tmp_path: Path, logs: dict[str, Path]
) -> None:
    _copy(logs["csv"], tmp_path, "log.csv")
    done = run(["allan", "log.csv", "--csv", "/dev/stdout"], tmp_path, expect_success=True)
    assert "channel,sensor,unit,tau_s" in done.stdout and os.path.islink("/dev/stdout")


def test_a_link_to_a_file_writes_the_file_and_stays_a_link(
    tmp_path: Path, logs: dict[str, Path]
) -> None:
    _copy(logs["csv"], tmp_path, "log.csv")
    (tmp_path / "real.json").write_text("old")
    (tmp_path / "out.json").symlink_to("real.json")
    run(["allan", "log.csv", "--json", "out.json"], tmp_path, outputs=["real.json"],
        expect_success=True)  # fmt: skip
    assert (tmp_path / "out.json").is_symlink()
    assert json.loads((tmp_path / "real.json").read_text())["schema"] == "imuchar.allan/1"


# --- names at the file system's limit ----------------------------------------------------


@pytest.mark.parametrize(
    "name", ["a" * 250 + ".json", "é" * 125 + ".json"], ids=["255-ascii", "255-bytes-utf8"]
)
def test_a_name_at_the_limit_is_written(tmp_path: Path, logs: dict[str, Path], name: str) -> None:
    assert len(os.fsencode(name)) <= 255
    _copy(logs["csv"], tmp_path, "log.csv")
    run(["allan", "log.csv", "--json", name], tmp_path, outputs=[name], expect_success=True)
    assert json.loads((tmp_path / name).read_text())["schema"] == "imuchar.allan/1"
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")) == []


def test_a_name_beyond_the_limit_is_refused_before_the_work(
    tmp_path: Path, logs: dict[str, Path]
) -> None:
    _copy(logs["csv"], tmp_path, "log.csv")
    done = run(["allan", "log.csv", "--json", "a" * 251 + ".json"], tmp_path)
    assert "more than the 255" in done.stderr and done.stderr.count("\n") == 1, done


# --- a full disk, simulated in this process ------------------------------------------------


@pytest.mark.parametrize(
    ("code", "words"),
    [(errno.ENOSPC, "no space left on device writing {}; nothing was written"),
     (errno.EDQUOT, "disk quota exceeded writing {}; nothing was written"),
     (errno.EIO, "cannot write {}: Input/output error; nothing was written"),
     (errno.EROFS, "cannot write {}: Read-only file system; nothing was written (choose a")],
    ids=["enospc", "edquot", "eio", "erofs"],
)  # fmt: skip
def test_a_failing_disk_is_one_line_and_leaves_the_old_file(
    tmp_path: Path, logs: dict[str, Path], monkeypatch: pytest.MonkeyPatch, code: int, words: str
) -> None:
    from click.testing import CliRunner

    from imuchar.cli.main import cli

    target = tmp_path / "results.json"
    target.write_text("old")
    real = Path.write_text

    def full(self: Path, text: str, *args: Any, **kwargs: Any) -> int:
        real(self, text[: len(text) // 2], *args, **kwargs)
        raise OSError(code, os.strerror(code))

    monkeypatch.setattr(Path, "write_text", full)
    result = CliRunner().invoke(cli, ["allan", str(logs["csv"]), "--json", str(target)])
    assert result.exit_code == 1 and "Traceback" not in result.stderr
    assert result.stderr.splitlines()[-1].startswith("imuchar: error: " + words.format(target))
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["results.json"]


# --- Kalibr's YAML: a hostile topic or file name reads back as it was -------------------------

TOPICS = {
    "newline-key": "/imu\nupdate_rate: 1",
    "colon": "a: b",
    "flow-sequence": "[1, 2]",
    "flow-mapping": "{a: 1}",
    "python-tag": "!!python/object/apply:os.system ['echo hi']",
    "alias": "*anchor",
    "anchor": "&anchor x",
    "yes": "yes",
    "capital-no": "No",
    "on": "on",
    "number": "12",
    "float": "1e3",
    "sexagesimal": "1:20",
    "null-word": "null",
    "tilde": "~",
    "empty": "",
    "leading-space": " /imu",
    "comment": "/imu # note",
    "document-end": "...",
    "line-separator": "/imu\u2028x",
    "nul-byte-escape": "/imu\x01",
}


def _read_back(text: str) -> list[dict[str, Any]]:
    """The documents of ``text`` by ruamel's safe loader and, if installed, PyYAML's."""
    from ruamel.yaml import YAML

    docs = [YAML(typ="safe", pure=True).load(io.StringIO(text))]
    try:
        import yaml
    except ImportError:
        return docs
    docs.append(yaml.safe_load(text))
    return docs


@pytest.mark.parametrize("topic", list(TOPICS.values()), ids=list(TOPICS))
def test_a_hostile_rostopic_reads_back_as_itself(tmp_path: Path, topic: str) -> None:
    from click.testing import CliRunner

    from imuchar.cli.main import cli

    target = tmp_path / "imu.yaml"
    result = CliRunner().invoke(
        cli, ["spec", *FIGURES, "--kalibr", str(target), "--rostopic", topic]
    )
    assert result.exit_code == 0, result.output
    for doc in _read_back(target.read_text(encoding="utf-8")):
        assert isinstance(doc, dict) and len(doc) == 6, doc
        assert doc["rostopic"] == topic and doc["update_rate"] == 200


def test_a_log_name_with_a_newline_stays_in_its_comment(tmp_path: Path) -> None:
    from click.testing import CliRunner

    from imuchar.cli.main import cli

    log = write_format(still_log(30.0), tmp_path, "csv", name="log\nrostopic: evil\n#")
    target = tmp_path / "imu.yaml"
    result = CliRunner().invoke(cli, ["allan", str(log), "--kalibr", str(target)])
    assert result.exit_code == 0, result.output
    for doc in _read_back(target.read_text(encoding="utf-8")):
        assert isinstance(doc, dict) and len(doc) == 6 and doc["rostopic"] == "/imu0", doc


# --- CSV: a hostile log name is one quoted field ------------------------------------------


@pytest.mark.parametrize(
    "name",
    ['a,"b".csv', "a\nb,c.csv", "=cmd|x.csv"],
    ids=["comma-quote", "newline", "formula-one-field"],
)
def test_a_hostile_log_name_is_one_field_of_the_comparison_csv(tmp_path: Path, name: str) -> None:
    from click.testing import CliRunner

    from imuchar.cli.main import cli

    folder = tmp_path / "logs"
    folder.mkdir()
    for stem in (name.removesuffix(".csv"), "plain"):
        write_format(still_log(30.0), folder, "csv", name=stem)
    target = tmp_path / "out.csv"
    result = CliRunner().invoke(cli, ["allan", str(folder), "--csv", str(target)])
    assert result.exit_code == 0, result.output
    with target.open(newline="", encoding="utf-8") as handle:
        rows = list(csv.reader(handle))
    assert all(len(row) == len(rows[0]) for row in rows)
    assert {row[0] for row in rows[1:]} == {name, "plain.csv"}


# --- the boundary: a bad input's escape is one line, a bug keeps its traceback --------------


def _raiser(exc: BaseException) -> Callable[..., Any]:
    def read_log(*args: Any, **kwargs: Any) -> Any:
        raise exc

    return read_log


def _arrow_error() -> BaseException:
    import pyarrow as pa

    return pa.ArrowInvalid("Parquet magic bytes not found in footer.\nEither the file is corrupted")


ESCAPES = {
    "memory-error": (lambda: MemoryError(), "not enough memory to read it"),
    "recursion-error": (lambda: RecursionError("maximum depth"), "nested too deeply"),
    "unicode-decode-error": (
        lambda: UnicodeDecodeError("utf-8", b"\xff", 0, 1, "invalid start byte"),
        "not UTF-8 text (byte 0xff at position 0)",
    ),
    "csv-error": (lambda: csv.Error("field larger than field limit (131072)"), "as CSV"),
    "sqlite-error": (lambda: sqlite3.DatabaseError("file is not a database"), "SQLite"),
    "arrow-error": (_arrow_error, "as Parquet (Parquet magic bytes not found in footer."),
}


@pytest.mark.parametrize(("make", "words"), list(ESCAPES.values()), ids=list(ESCAPES))
def test_an_escape_of_a_bad_input_is_one_line_naming_the_file(
    logs: dict[str, Path], monkeypatch: pytest.MonkeyPatch, make: Any, words: str
) -> None:
    from click.testing import CliRunner

    import imuchar.app.read
    from imuchar.cli.main import cli

    monkeypatch.setattr(imuchar.app.read, "read_log", _raiser(make()))
    result = CliRunner().invoke(cli, ["allan", str(logs["csv"])])
    assert result.exit_code == 1 and "Traceback" not in result.stderr, result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"imuchar: error: {logs['csv']}: ")
    assert words in lines[0], lines[0]


def test_a_bug_still_shows_its_traceback(
    logs: dict[str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    from click.testing import CliRunner

    import imuchar.app.read
    from imuchar.cli.main import cli

    monkeypatch.setattr(imuchar.app.read, "read_log", _raiser(KeyError("a bug")))
    result = CliRunner().invoke(cli, ["allan", str(logs["csv"])])
    assert isinstance(result.exception, KeyError)


# --- signals: SIGTERM as Ctrl-C, and no child outlives its parent ---------------------------

_SLOW_SAVE = """
import os, sys, time
from pathlib import Path
import imuchar.plot.allan
def save_figure(fig, path, fmt):
    Path(path).write_bytes(b"half a plot")
    Path(os.environ["MARKER"]).write_text("saving")
    time.sleep(60)
imuchar.plot.allan.save_figure = save_figure
from imuchar.cli.main import main
sys.argv = ["imuchar", *sys.argv[1:]]
main()
"""

_SLOW_WORKERS = """
import os, sys, time
from pathlib import Path
import imuchar.app.compare as compare
real = compare._run
def slow(job):
    with open(os.environ["MARKER"], "a") as out:
        out.write(f"{os.getpid()}\\n")
    time.sleep(60)
    return real(job)
compare._run = slow
from imuchar.cli.main import main
sys.argv = ["imuchar", *sys.argv[1:]]
main()
"""

_SLOW_COPIES = """
import os, signal, sys, time
from imuchar.app import forked
from imuchar.cli.main import _terminate
signal.signal(signal.SIGTERM, _terminate)
def piece():
    with open(os.environ["MARKER"], "a") as out:
        out.write(f"{os.getpid()}\\n")
    time.sleep(60)
    return 1
try:
    forked.in_parallel([piece, piece, piece])
except KeyboardInterrupt:
    sys.exit(143)
"""


class _Child:
    """A child Python running ``script`` with ``args``, in its own process group, marked with
    a token in its environment (so that what it leaves can be found)."""

    def __init__(self, script: str, args: list[str], folder: Path) -> None:
        self.token, self.marker = uuid.uuid4().hex, folder / "marker"
        self.scratch = folder / ".tmp-of-the-run"
        self.scratch.mkdir(exist_ok=True)
        env = {**os.environ, "PYTHONPATH": str(ROOT), "IMUCHAR_HOSTILE_RUN": self.token,
               "MARKER": str(self.marker), "TMPDIR": str(self.scratch)}  # fmt: skip
        self.process = subprocess.Popen(
            [sys.executable, "-c", script, *args], cwd=folder, env=env, start_new_session=True,
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
        )  # fmt: skip

    def working(self, lines: int = 1) -> None:
        """Wait (at most 60 s) until the marker has ``lines`` lines."""
        end = time.monotonic() + 60
        while time.monotonic() < end:
            if self.marker.exists() and len(self.marker.read_text().splitlines()) >= lines:
                return
            assert self.process.poll() is None, self.process.communicate()[1]
            time.sleep(0.02)
        raise AssertionError("the child never started its work")

    def end(self, sig: int) -> tuple[int, str]:
        self.process.send_signal(sig)
        _, err = self.process.communicate(timeout=30)
        return self.process.returncode, err.decode(errors="replace")

    def left(self) -> list[int]:
        """The processes of the run still alive 3 s after it ended (then killed)."""
        end = time.monotonic() + 3.0
        while (alive := _alive_with(self.token)) and time.monotonic() < end:
            time.sleep(0.05)
        for pid in alive:
            os.kill(pid, signal.SIGKILL)
        return alive

    def cleanup(self) -> None:
        if self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait()


@pytest.fixture
def child(tmp_path: Path) -> Iterator[Callable[[str, list[str]], _Child]]:
    made: list[_Child] = []

    def start(script: str, args: list[str]) -> _Child:
        made.append(_Child(script, args, tmp_path))
        return made[-1]

    yield start
    for c in made:
        c.cleanup()


@pytest.mark.parametrize(
    ("sig", "status", "said"),
    [(signal.SIGTERM, 143, "terminated"), (signal.SIGINT, 130, "interrupted")],
    ids=["sigterm", "sigint"],
)
def test_a_signal_while_the_plot_is_saved_leaves_no_temporary(
    tmp_path: Path, logs: dict[str, Path], child: Any, sig: int, status: int, said: str
) -> None:
    (tmp_path / "out.png").write_bytes(b"an old plot")
    run_ = child(_SLOW_SAVE, ["allan", str(logs["csv"]), "--json", "out.json",
                              "--plot", "out.png"])  # fmt: skip
    run_.working()
    code, err = run_.end(sig)
    assert code == status and "Traceback" not in err, err
    assert err.splitlines()[-1] == f"imuchar: {said}", err
    assert (tmp_path / "out.png").read_bytes() == b"an old plot"
    assert json.loads((tmp_path / "out.json").read_text())["schema"] == "imuchar.allan/1"
    assert sorted(p.name for p in tmp_path.iterdir()) == [".tmp-of-the-run", "marker",
                                                         "out.json", "out.png"]  # fmt: skip
    assert list(run_.scratch.iterdir()) == [] and run_.left() == []


@pytest.mark.parametrize(
    ("sig", "status"),
    [(signal.SIGTERM, 143), (signal.SIGINT, 130), (signal.SIGKILL, -9)],
    ids=["sigterm", "sigint", "sigkill"],
)
def test_a_signal_to_a_several_log_run_leaves_no_worker(
    tmp_path: Path, logs: dict[str, Path], child: Any, sig: int, status: int
) -> None:
    folder = tmp_path / "logs"
    folder.mkdir()
    for name in ("a.csv", "b.csv", "c.csv"):
        _copy(logs["csv"], folder, name)
    run_ = child(_SLOW_WORKERS, ["allan", str(folder), "--jobs", "2", "--out-dir", "out"])
    run_.working(2)  # both workers at work
    code, err = run_.end(sig)
    assert code == status and "Traceback" not in err, err
    assert run_.left() == []
    assert not (tmp_path / "out").exists() or list((tmp_path / "out").iterdir()) == []


@pytest.mark.parametrize(("sig", "status"), [(signal.SIGTERM, 143), (signal.SIGKILL, -9)],
                         ids=["sigterm", "sigkill"])  # fmt: skip
def test_a_signal_to_a_parent_of_forked_copies_leaves_no_copy(
    child: Any, sig: int, status: int
) -> None:
    run_ = child(_SLOW_COPIES, [])
    run_.working(3)  # the two copies and this process's own piece
    code, err = run_.end(sig)
    assert code == status and "Traceback" not in err, err
    assert run_.left() == []
