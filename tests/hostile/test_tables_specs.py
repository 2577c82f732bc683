"""Hostile tables (CSV, Parquet), spec and drift JSON inputs, text options and several-log runs
(issue 21): each case builds its file in ``tmp_path`` and checks the promise of
:func:`tests.hostile.harness.run` and the words of the message.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from tests.hostile.harness import run

N = 2000  # rows of an honest table: 10 s at 200 Hz


def _rows(n: int = N, columns: int = 3) -> str:
    rng = np.random.default_rng(0)
    values = rng.normal(0.0, 1e-3, (n, columns))
    t = np.arange(n) * 0.005
    lines = [f"{t[i]:.3f}," + ",".join(f"{v:.6f}" for v in values[i]) for i in range(n)]
    return "\n".join(lines) + "\n"


def _csv(folder: Path, text: str | bytes, name: str = "log.csv") -> str:
    path = folder / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return name


# --- CSV -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    """A crafted input: what to build in the folder, the arguments, the exit status and the
    words the last line must hold."""

    name: str
    build: Callable[[Path], list[str]]
    code: int
    words: tuple[str, ...]
    outputs: tuple[str, ...] = ()


def _allan(text: str | bytes, *extra: str) -> Callable[[Path], list[str]]:
    return lambda folder: ["allan", _csv(folder, text), *extra]


def _wide_header(folder: Path) -> list[str]:
    names = ["t", "gx", "gy", "gz"] + [f"c{i}" for i in range(100_000)]
    return ["allan", _csv(folder, ",".join(names) + "\n" + "0,1,2,3\n")]


def _ten_million_fields(folder: Path) -> list[str]:  # the attack, at the size of 10^6 fields
    with (folder / "log.csv").open("w") as out:
        out.write("t,gx,gy,gz\n")
        out.write("," * 1_000_000 + "\n")
    return ["allan", "log.csv"]


def _fifo(folder: Path) -> str:
    os.mkfifo(folder / "pipe.csv")
    return "pipe.csv"


CSV_CASES = [
    Case("csv-100k-columns", _wide_header, 1, ("100,004 columns", "10,000")),
    Case("csv-1e5-duplicate-names",
         _allan("t,gx,gy,gz," + ",".join(["x"] * 100_000) + "\n" + _rows(20)), 1, ("columns",)),
    Case("csv-9000-copies-of-gx",
         _allan("t,gy,gz," + ",".join(["gx"] * 9000) + "\n" + _rows(20)), 1,
         ("9000 columns are named 'gx'",)),
    Case("csv-duplicate-gyro-column", _allan("t,gx,gx,gy,gz\n" + _rows(columns=4)), 1,
         ("2 columns are named 'gx'", "--gyro-columns")),
    Case("csv-duplicate-time-column", _allan("t,t,gx,gy,gz\n" + _rows(columns=4)), 1,
         ("2 columns are named 't'", "--time-column")),
    Case("csv-duplicate-named-by-option",
         _allan("t,a,b,b\n" + _rows(), "--gyro-columns", "a,b,c"), 1, ("'c'",)),
    Case("csv-duplicate-given-column",
         _allan("t,a,b,b\n" + _rows(), "--gyro-columns", "a,b"), 1,
         ("2 columns are named 'b'",)),
    Case("csv-200kB-field-in-header", _allan("t,gx,gy," + "z" * 200_000 + "\n" + _rows()), 1,
         ("header line", "field larger")),
    Case("csv-200kB-field-in-data", _allan("t,gx,gy,gz\n0,1,2," + "9" * 200_000 + "\n" + _rows()),
         1, ("data line 1", "field larger")),
    Case("csv-2MB-field-in-data", _allan("t,gx,gy,gz\n0,1,2," + "9" * 2_000_000 + "\n"), 1,
         ("data line 1 is longer than 1 MB",)),
    Case("csv-2MB-header", _allan("t,gx,gy,gz" + " " * 2_000_000 + "\n" + _rows()), 1,
         ("header line is longer than 1 MB",)),
    Case("csv-1e6-fields-in-a-row", _ten_million_fields, 1, ("data line 1",)),
    Case("csv-1e5-fields-in-a-row", _allan("t,gx,gy,gz\n" + "1," * 100_000 + "1\n" + _rows()), 1,
         ("data line 1 has 100001 fields", "header names 4")),
    Case("csv-3-samples", _allan("t,gx,gy,gz\n" + _rows(3)), 1,
         ("3 samples are too few", "at least 16 samples", "0.08 s at 200 Hz")),
    Case("csv-15-samples-psd", lambda f: ["psd", _csv(f, "t,gx,gy,gz\n" + _rows(15))], 1, ()),
    Case("csv-15-samples", _allan("t,gx,gy,gz\n" + _rows(15)), 1, ("at least 16 samples",)),
    Case("csv-modified-estimator-short",
         _allan("t,gx,gy,gz\n" + _rows(20), "--estimator", "modified"), 1,
         ("20 samples are too few", "at least 23")),
    Case("csv-only-blank-lines", _allan("\n" * 100_000), 1, ()),
    Case("csv-header-only-with-bom", _allan(b"\xef\xbb\xbft,gx,gy,gz\n"), 1, ("no data rows",)),
    Case("csv-not-utf8-header", _allan(b"t,g\xe9x,gy,gz\n" + _rows().encode()), 1, ("UTF-8",)),
    Case("csv-nul-bytes", _allan(b"\0" * 100_000), 1, ()),
    Case("csv-unclosed-quote-header", _allan('t,"gx,gy,gz\n' + _rows()), 1, ()),
    Case("csv-fifo-as-log", lambda f: ["allan", _fifo(f)], 1, ("FIFO", "not a regular file")),
    Case("csv-fifo-as-log-info", lambda f: ["info", _fifo(f)], 1, ("FIFO",)),
    Case("dev-zero-as-log", lambda f: ["allan", "/dev/zero"], 1, ("character device",)),
    Case("dev-zero-as-log-psd", lambda f: ["psd", "/dev/zero"], 1, ("character device",)),
    Case("dev-null-as-log-info", lambda f: ["info", "/dev/null"], 1, ("character device",)),
]  # fmt: skip


# --- options given as text -----------------------------------------------------------------


def _honest(folder: Path) -> str:
    return _csv(folder, "t,gx,gy,gz\n" + _rows())


OPTION_CASES = [
    Case("taus-1e9-per-decade", lambda f: ["allan", _honest(f), "--taus", "1000000000"], 2,
         ("--taus 1000000000", "at most 1000 points per decade")),
    Case("taus-1001-per-decade", lambda f: ["allan", _honest(f), "--taus", "1001"], 2,
         ("at most 1000",)),
    Case("taus-6000-explicit",
         lambda f: ["allan", _honest(f), "--taus", ",".join(str(i) for i in range(1, 6001))],
         2, ("at most 5000 taus",)),
]  # fmt: skip


# --- several logs --------------------------------------------------------------------------


def _folder_of(*files: tuple[str, str]) -> Callable[[Path], list[str]]:
    def build(folder: Path) -> list[str]:
        (folder / "logs").mkdir()
        for name, text in files:
            (folder / "logs" / name).write_text(text)
        return ["allan", "logs", "--json", "out.json", "--csv", "out.csv"]

    return build


SEVERAL_CASES = [
    Case("folder-of-one-text-file", _folder_of(("notes.txt", "hello\n")), 1,
         ("the log could not be analysed", "nothing was written")),
    Case("folder-of-two-text-files", _folder_of(("a.txt", "hello\n"), ("b.csv", "x\n1\n")), 1,
         ("none of the 2 logs could be analysed", "nothing was written")),
    Case("folder-of-one-good-one-bad",
         _folder_of(("a.csv", "t,gx,gy,gz\n" + _rows()), ("b.txt", "hello\n")), 1,
         ("1 of 2 logs could not be analysed", "the other log's results are complete"),
         outputs=("out.json", "out.csv")),
]  # fmt: skip


@pytest.mark.parametrize("case", CSV_CASES + OPTION_CASES + SEVERAL_CASES, ids=lambda c: c.name)
def test_a_table_or_an_option(case: Case, tmp_path: Path) -> None:
    args = case.build(tmp_path)
    result = run(args, tmp_path, outputs=case.outputs)
    assert result.code == case.code, str(result)
    last = result.stderr.splitlines()[-1]
    for word in case.words:
        assert word in last, (word, str(result))
    assert result.seconds < 20, str(result)


def test_a_folder_of_one_bad_log_writes_nothing(tmp_path: Path) -> None:
    args = _folder_of(("notes.txt", "hello\n"))(tmp_path)
    run(args, tmp_path)
    assert not (tmp_path / "out.json").exists() and not (tmp_path / "out.csv").exists()


def test_a_log_without_read_permission(tmp_path: Path) -> None:
    if os.geteuid() == 0:
        pytest.skip("root reads every file: a permission error cannot be made here")
    path = tmp_path / "log.csv"
    path.write_text("t,gx,gy,gz\n" + _rows())
    path.chmod(0)
    result = run(["allan", "log.csv"], tmp_path)
    assert result.code == 1 and "log.csv" in result.stderr.splitlines()[-1], str(result)


# --- Parquet -------------------------------------------------------------------------------


def _parquet(folder: Path, *, names: list[str] | None = None, groups: int = 4) -> Path:
    import pyarrow as pa
    import pyarrow.parquet as pq

    rng = np.random.default_rng(0)
    columns = [np.arange(N) * 0.005, *rng.normal(0.0, 1e-3, (3, N))]
    names = names or ["t", "gx", "gy", "gz"]
    if len(names) > len(columns):
        columns.append(columns[1])
    path = folder / "log.parquet"
    pq.write_table(pa.table(columns, names=names), path, row_group_size=N // groups)
    return path


def _damaged_group(fill: bytes, at: int = 30, size: int = 200) -> Callable[[Path], list[str]]:
    """Bytes of the third row group's gx chunk overwritten (``size`` of them from ``at``; all
    of the chunk for size 0)."""

    def build(folder: Path) -> list[str]:
        import pyarrow.parquet as pq

        path = _parquet(folder)
        chunk = pq.ParquetFile(path).metadata.row_group(2).column(1)
        data = bytearray(path.read_bytes())
        start = chunk.data_page_offset + at
        n = size or chunk.total_compressed_size - at
        data[start : start + n] = (fill * n)[:n]
        path.write_bytes(bytes(data))
        return ["allan", path.name]

    return build


def _truncated(keep: int) -> Callable[[Path], list[str]]:
    def build(folder: Path) -> list[str]:
        path = _parquet(folder)
        path.write_bytes(path.read_bytes()[:keep])
        return ["allan", path.name]

    return build


def _footer_lie(folder: Path) -> list[str]:
    path = _parquet(folder)
    data = bytearray(path.read_bytes())
    data[-8:-4] = (2**31 - 1).to_bytes(4, "little")  # the footer claims 2 GB
    path.write_bytes(bytes(data))
    return ["allan", path.name]


def _wide_parquet(folder: Path) -> list[str]:
    import pyarrow as pa
    import pyarrow.parquet as pq

    names = ["t", "gx", "gy", "gz"] + [f"c{i}" for i in range(10_001)]
    table = pa.table({n: pa.array([0.0]) for n in names})
    pq.write_table(table, folder / "log.parquet", write_statistics=False)
    return ["allan", "log.parquet"]


PARQUET_CASES = [
    Case("parquet-duplicate-gx",
         lambda f: ["allan", _parquet(f, names=["t", "gx", "gx", "gy", "gz"]).name], 1,
         ("2 columns are named 'gx'",)),
    Case("parquet-corrupt-row-group-zeros", _damaged_group(b"\0"), 1,
         ("row group 3 of 4", "damaged")),
    Case("parquet-corrupt-page-header", _damaged_group(b"\xff", at=0, size=0), 1,
         ("row group 3 of 4", "thrift")),
    Case("parquet-truncated-half", _truncated(N * 8), 1, ("not a readable Parquet file",)),
    Case("parquet-footer-length-lie", _footer_lie, 1, ("not a readable Parquet file",)),
    Case("parquet-10k-columns", _wide_parquet, 1, ("columns, more than imuchar reads",)),
]  # fmt: skip


@pytest.mark.parametrize("case", PARQUET_CASES, ids=lambda c: c.name)
def test_a_parquet_file(case: Case, tmp_path: Path) -> None:
    args = case.build(tmp_path)
    result = run(args, tmp_path)
    assert result.code == case.code, str(result)
    last = result.stderr.splitlines()[-1]
    for word in case.words:
        assert word in last, (word, str(result))


# --- spec and drift JSON -------------------------------------------------------------------

SPEC = {"schema": "imuchar.spec/1", "rate_hz": 200.0, "gyro": {"N": 1e-4}, "accel": {"N": 1e-3}}


def _json_text(folder: Path, text: str | bytes) -> str:
    path = folder / "spec.json"
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return path.name


def _spec_text(**changes: object) -> str:
    return json.dumps({**SPEC, **changes}, ensure_ascii=False)


def _sparse(folder: Path) -> str:
    path = folder / "spec.json"
    with path.open("wb") as out:
        out.write(json.dumps(SPEC).encode() + b" ")
        out.truncate(40 << 20)  # 40 MB of holes: no disk, a size the reader must refuse
    return path.name


SPEC_INPUTS: list[tuple[str, Callable[[Path], str], tuple[str, ...]]] = [
    ("not-utf8", lambda f: _json_text(f, _spec_text(source="caf\xe9").encode("latin-1")),
     ("not UTF-8",)),
    ("nested-1e5-lists", lambda f: _json_text(f, "[" * 100_000 + "]" * 100_000),
     ("nested too deep",)),
    ("nested-1e5-objects", lambda f: _json_text(f, '{"a":' * 100_000 + "1" + "}" * 100_000),
     ("nested too deep",)),
    ("dev-zero", lambda f: "/dev/zero", ("character device",)),
    ("fifo", lambda f: (os.mkfifo(f / "spec.json"), "spec.json")[1], ("FIFO",)),
    ("folder", lambda f: ((f / "spec.d").mkdir(), "spec.d")[1], ()),
    ("40MB-sparse", _sparse, ("more than a spec or allan JSON",)),
    ("rate-10e4000", lambda f: _json_text(f, _spec_text().replace("200.0", "1" + "0" * 4000)),
     ("about 4000 digits",)),
    ("rate-5000-digits", lambda f: _json_text(f, _spec_text().replace("200.0", "1" + "0" * 5000)),
     ("4300 digits",)),
    ("terms-1e308", lambda f: _json_text(f, _spec_text(gyro={t: 1e308 for t in "QNBKR"})),
     ("beyond 1e+100",)),
    ("rate-1e308", lambda f: _json_text(f, _spec_text(rate_hz=1e308)), ("rate_hz",)),
    ("allan-curve-terms-1e308",
     lambda f: _json_text(f, json.dumps({"schema": "imuchar.allan/1", "channels": [
         {"sensor": "gyro", "name": "gyro_x", "terms": {"N": 1e308, "floor": 1e308}}]})),
     ("beyond 1e+100",)),
    ("nan-term", lambda f: _json_text(f, _spec_text().replace("0.0001", "NaN")), ("not a number",)),
]  # fmt: skip


@pytest.mark.parametrize("command", ["spec", "drift"])
@pytest.mark.parametrize("name, build, words", SPEC_INPUTS, ids=[c[0] for c in SPEC_INPUTS])
def test_a_spec_file(
    command: str, name: str, build: Callable[[Path], str], words: tuple[str, ...], tmp_path: Path
) -> None:
    given = build(tmp_path)
    args = ["spec", given] if command == "spec" else ["drift", "--spec", given]
    if name == "folder" and command == "spec":
        result = run(args, tmp_path)  # click refuses a folder for spec's argument
        assert result.code == 2, str(result)
        return
    result = run(args, tmp_path)
    assert result.code == 1, str(result)
    last = result.stderr.splitlines()[-1]
    assert given in last, str(result)
    for word in words:
        assert word in last, (word, str(result))
