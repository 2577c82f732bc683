"""ROS 2 bags and ``imuchar info`` made to hurt: zstd bombs per message and per file, SQLite
schemas that make a query endless or hand back what is not a blob, metadata.yaml that lies
or explodes, bags of very many topics (issue 21)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
import zstandard

from tests.hostile.harness import run
from tests.hostile.ros2_files import IMU, SCHEMA, T0_NS, bag, db3, imu_rows, metadata, zstd_rle

Make = Callable[[Path], Path]
GB = 1 << 30


def _stamps(n: int = 300) -> list[int]:
    return [T0_NS + k * 10_000_000 + 1_000_000 for k in range(n)]


def _zstd_rows(change: Callable[[int, bytes], bytes]) -> list[tuple[int, int, object]]:
    z = zstandard.ZstdCompressor()
    return [
        (1, t, change(k, z.compress(d)))
        for k, (t, d) in enumerate(zip(_stamps(), imu_rows(300), strict=True))
    ]


# -- per-message zstd: some messages bombs, the others read --------------------------------
def _message_bag(change: Callable[[int, bytes], bytes]) -> Make:
    return lambda folder: bag(folder / "bag", _zstd_rows(change), mode="message")


PARTLY_BOMBED = {
    "message-zstd-rle-2GB-without-size": lambda k, d: zstd_rle(2 * GB) if k == 5 else d,
    "message-zstd-rle-1GB-declared": lambda k, d: zstd_rle(GB, declared=GB) if k == 7 else d,
    "message-zstd-declares-2^60-holds-1MB": (
        lambda k, d: zstd_rle(1 << 20, declared=1 << 60) if k == 9 else d
    ),
    "message-zstd-every-tenth-64MB": lambda k, d: zstd_rle(64 << 20) if k % 10 == 0 else d,
    "message-zstd-just-past-the-bound": lambda k, d: zstd_rle(70_000) if k == 3 else d,
    "message-zstd-truncated-frame": lambda k, d: d[: len(d) // 2] if k == 4 else d,
    "message-not-zstd": lambda k, d: b"\x00" * 40 if k == 4 else d,
}


@pytest.mark.parametrize("change", PARTLY_BOMBED.values(), ids=PARTLY_BOMBED.keys())
def test_a_bomb_message_is_dropped_and_the_rest_read(
    change: Callable[[int, bytes], bytes], tmp_path: Path
) -> None:
    folder = _message_bag(change)(tmp_path)
    result = run(["info", folder], tmp_path, expect_success=True)
    assert "/imu/data (header.stamp)" in result.stdout
    assert "dropped" in result.stderr and "lost" in result.stderr


ALL_BOMBED = {
    "message-zstd-all-bombs-256MB": lambda k, d: zstd_rle(256 << 20),
    "message-zstd-all-declare-2^62": lambda k, d: zstd_rle(100, declared=1 << 62),
    "message-zstd-all-skippable-frames": lambda k, d: b"\x50\x2a\x4d\x18\x04\x00\x00\x00abcd",
}


@pytest.mark.parametrize("change", ALL_BOMBED.values(), ids=ALL_BOMBED.keys())
def test_a_bag_of_bomb_messages_is_one_error(
    change: Callable[[int, bytes], bytes], tmp_path: Path
) -> None:
    folder = _message_bag(change)(tmp_path)
    result = run(["allan", folder], tmp_path)
    assert result.code == 1
    assert "bag" in result.stderr


# -- file-level zstd: bounded scratch, nothing left ----------------------------------------
def _file_bag(data: bytes, storage: str = "sqlite3") -> Make:
    def make(folder: Path) -> Path:
        bag = folder / "bag"
        bag.mkdir()
        name = "bag.db3.zstd" if storage == "sqlite3" else "bag.mcap.zstd"
        (bag / name).write_bytes(data)
        metadata(bag, files=[name], storage=storage, mode="file")
        return bag

    return make


def _db3_bytes(folder: Path, **options: object) -> bytes:
    path = db3(folder / "plain.db3", **options)  # type: ignore[arg-type]
    data = path.read_bytes()
    path.unlink()
    return data


FILE_BOMBS = {
    "file-zstd-db3-rle-3GB-without-size": lambda f: _file_bag(zstd_rle(3 * GB))(f),
    "file-zstd-db3-declares-2^50": lambda f: _file_bag(zstd_rle(1000, declared=1 << 50))(f),
    "file-zstd-db3-rle-2GB-declared": lambda f: _file_bag(zstd_rle(2 * GB, declared=2 * GB))(f),
    "file-zstd-mcap-rle-3GB": lambda f: _file_bag(zstd_rle(3 * GB), "mcap")(f),
    "file-zstd-db3-then-a-3GB-frame": lambda f: _file_bag(
        zstandard.ZstdCompressor().compress(_db3_bytes(f)) + zstd_rle(3 * GB)
    )(f),
    "file-zstd-not-zstd": lambda f: _file_bag(b"\x28\xb5\x2f\xfd" + b"\xff" * 5000)(f),
    "file-zstd-empty": lambda f: _file_bag(b"")(f),
}


@pytest.mark.parametrize("make", FILE_BOMBS.values(), ids=FILE_BOMBS.keys())
def test_a_file_compressed_bomb_is_refused_within_bounds(make: Make, tmp_path: Path) -> None:
    folder = make(tmp_path)
    result = run(["allan", folder], tmp_path)
    assert result.code == 1
    assert "bag" in result.stderr.splitlines()[-1]


def test_a_file_compressed_db3_cut_short_gives_its_messages(tmp_path: Path) -> None:
    whole = zstandard.ZstdCompressor().compress(_db3_bytes(tmp_path))
    folder = _file_bag(whole[: len(whole) * 9 // 10])(tmp_path)
    result = run(["info", folder], tmp_path, expect_success=True)
    assert "zstd decompression stopped" in result.stderr
    assert "cut short" in result.stderr


# -- .db3 schemas and columns --------------------------------------------------------------
_ENDLESS = (
    "WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c) "
    f"SELECT x AS id, 1 AS topic_id, {T0_NS} + x AS timestamp, x'00' AS data FROM c"
)
_AS_TABLE = (
    "PRAGMA writable_schema = ON; UPDATE sqlite_master SET type = 'table' WHERE name = '{}';"
)


def _schema(replace: str, by: str) -> str:
    assert replace in SCHEMA
    return SCHEMA.replace(replace, by).replace(
        "CREATE INDEX timestamp_idx ON messages (timestamp ASC);", ""
    )


_MESSAGES = (
    "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,\n"
    "    timestamp INTEGER NOT NULL, data BLOB NOT NULL);"
)
_TOPICS = "CREATE TABLE topics("


def _lone(rows: object = None, **options: object) -> Make:
    def make(folder: Path) -> Path:
        bag = folder / "bag"
        bag.mkdir()
        db3(bag / "bag.db3", rows=rows, **options)  # type: ignore[arg-type]
        return bag

    return make


SCHEMAS = {
    "db3-messages-a-recursive-view-as-table": _lone(
        [], schema=_schema(_MESSAGES, f"CREATE VIEW messages AS {_ENDLESS};"),
        extra=_AS_TABLE.format("messages"),
    ),
    "db3-messages-a-recursive-view": _lone(
        [], schema=_schema(_MESSAGES, f"CREATE VIEW messages AS {_ENDLESS};")
    ),
    "db3-topics-a-recursive-view-as-table": _lone(
        schema=SCHEMA.replace(_TOPICS, "CREATE TABLE t0(").replace(
            "CREATE INDEX", "CREATE VIEW topics AS WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL "
            f"SELECT x + 1 FROM c) SELECT x AS id, '/imu/data' AS name, '{IMU}' AS type, 'cdr' "
            "AS serialization_format FROM c; CREATE INDEX"
        ),
        topics=[], extra=_AS_TABLE.format("topics"),
    ),
    "db3-data-a-generated-zeroblob": _lone(
        [], schema=_schema("data BLOB NOT NULL", "d BLOB, data BLOB AS (zeroblob(900000))"),
        extra="WITH RECURSIVE k(x) AS (SELECT 0 UNION ALL SELECT x + 1 FROM k WHERE x < 299) "
        f"INSERT INTO messages (topic_id, timestamp) SELECT 1, {T0_NS} + x * 10000000 FROM k;",
    ),
    "db3-data-text": _lone([(1, t, "not a blob") for t in _stamps()]),
    "db3-data-integer": _lone([(1, t, 12345) for t in _stamps()]),
    "db3-data-real": _lone([(1, t, 1.5) for t in _stamps()]),
    "db3-topic-id-text": _lone(
        schema=SCHEMA.replace("id INTEGER PRIMARY KEY, name", "id, name"),
        topics=[("one", "/imu/data", IMU)],
    ),
    "db3-no-messages-table": _lone(schema=SCHEMA.replace("messages", "other"), rows=[]),
    "db3-100000-topics": _lone(topics=[(i, f"/t{i}", "std_msgs/msg/String")
                                       for i in range(1, 100_001)]),
    "db3-10001-imu-topics": _lone(topics=[(i, f"/imu{i}", IMU) for i in range(1, 10_002)]),
}  # fmt: skip


@pytest.mark.parametrize("make", SCHEMAS.values(), ids=SCHEMAS.keys())
def test_a_db3_that_is_not_rosbag2s_is_one_error(make: Make, tmp_path: Path) -> None:
    folder = make(tmp_path)
    result = run(["allan", folder], tmp_path)
    assert result.code == 1
    assert "bag" in result.stderr.splitlines()[-1]


def test_log_times_that_are_text_are_one_error(tmp_path: Path) -> None:
    folder = _lone([(1, "soon", d) for d in imu_rows(300)])(tmp_path)
    result = run(["allan", "--time", "log", folder], tmp_path)
    assert "whose time is not an integer" in result.stderr.splitlines()[-1]


INFO_SAYS = {  # what info says, and whether it still lists the topics (exit 0)
    "db3-messages-a-recursive-view-as-table": ("without the rosbag2 tables", False),
    "db3-data-text": ("300 message(s) whose data is not a blob", True),
    "db3-data-a-generated-zeroblob": ("computes a column", False),
    "db3-100000-topics": ("100,000 topics, more than the 10,000", False),
}


@pytest.mark.parametrize("name", INFO_SAYS)
def test_info_says_what_is_wrong_with_a_db3(name: str, tmp_path: Path) -> None:
    folder = SCHEMAS[name](tmp_path)
    says, lists = INFO_SAYS[name]
    result = run(["info", folder], tmp_path, expect_success=lists)
    assert says in result.stdout + result.stderr


def _many_imu_topics(n: int) -> Make:
    return _lone(topics=[(i, f"/imu{i}", IMU) for i in range(1, n + 1)])


def test_info_reads_a_bag_of_2000_imu_topics_once(tmp_path: Path) -> None:
    result = run(["info", _many_imu_topics(2000)(tmp_path)], tmp_path, expect_success=True)
    assert "2000 topic(s)" in result.stdout and "... and 1900 more topic(s)" in result.stdout
    assert "/imu1 (header.stamp): 300 samples" in result.stdout
    assert result.seconds < 5


def test_info_of_10001_topics_is_one_error(tmp_path: Path) -> None:
    result = run(["info", _many_imu_topics(10_001)(tmp_path)], tmp_path)
    assert "10,001 topics, more than the 10,000" in result.stderr


def test_a_db3_with_some_rows_not_blobs_gives_the_others(tmp_path: Path) -> None:
    rows = [(1, t, "text" if k % 10 == 0 else d)
            for k, (t, d) in enumerate(zip(_stamps(), imu_rows(300), strict=True))]  # fmt: skip
    folder = _lone(rows)(tmp_path)
    result = run(["info", folder], tmp_path, expect_success=True)
    assert "30 message(s) whose data is not a blob" in result.stderr
    assert "270 samples" in result.stdout


# -- metadata.yaml -------------------------------------------------------------------------
_LAUGHS = 'a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]\n' + "".join(
    f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join([f'*{chr(97 + i)}'] * 9)}]\n" for i in range(9)
)


def _meta(text: Callable[[str], str] | None = None, db: bool = True, **options: object) -> Make:
    """A bag of a .db3 (unless not ``db``) and a metadata.yaml changed by ``text``."""

    def make(folder: Path) -> Path:
        bag = folder / "bag"
        bag.mkdir()
        if db:
            db3(bag / "bag.db3")
        path = metadata(bag, **options)  # type: ignore[arg-type]
        if text is not None:
            path.write_text(text(path.read_text()), encoding="utf-8")
        return bag

    return make


def _merge_bomb(text: str) -> str:
    keys = "".join(f"k{i}: &k{i} {{<<: [{', '.join(['*k' + str(i - 1)] * 8)}]}}\n"
                   for i in range(1, 12))  # fmt: skip
    return "k0: &k0 {x: 1}\n" + keys + text


READ_WITHOUT_METADATA = {  # metadata.yaml refused, the .db3 read without it
    "yaml-billion-laughs": (lambda t: _LAUGHS + t, "YAML aliases"),
    "yaml-merge-key-bomb": (_merge_bomb, "YAML aliases"),
    "yaml-nested-100000-deep": (lambda t: "x: " + "[" * 100_000 + "]" * 100_000 + "\n" + t,
                                "nested deeper"),
    "yaml-block-nested-1000-deep": (
        lambda t: "".join(" " * i + f"k{i}:\n" for i in range(1000)) + " " * 1000 + "x\n" + t,
        "nested deeper",
    ),
    "yaml-17-aliases": (lambda t: "a: &a 1\nb: [" + ", ".join(["*a"] * 17) + "]\n" + t,
                        "YAML aliases"),
    "yaml-python-tag": (lambda t: t + "  custom_data: !!python/object/apply:os.system [ls]\n",
                        "not valid YAML"),
    "yaml-not-a-mapping": (lambda t: "- " + "\n- ".join(t.splitlines()), "no rosbag2"),
}  # fmt: skip


@pytest.mark.parametrize("change, says", READ_WITHOUT_METADATA.values(), ids=READ_WITHOUT_METADATA)
def test_a_hostile_metadata_yaml_is_set_aside(
    change: Callable[[str], str], says: str, tmp_path: Path
) -> None:
    result = run(["info", _meta(change)(tmp_path)], tmp_path, expect_success=True)
    assert says in result.stderr and "300 samples" in result.stdout


def test_a_hostile_metadata_yaml_alone_is_one_error(tmp_path: Path) -> None:
    folder = _meta(lambda t: _LAUGHS + t, db=False, files=[])(tmp_path)
    result = run(["allan", folder], tmp_path)
    assert "YAML aliases" in result.stderr.splitlines()[-1]


def test_metadata_yaml_that_is_not_utf8_is_set_aside(tmp_path: Path) -> None:
    folder = _meta()(tmp_path)
    (folder / "metadata.yaml").write_bytes(b"\xff\xfe" + (folder / "metadata.yaml").read_bytes())
    result = run(["info", folder], tmp_path, expect_success=True)
    assert "cannot read" in result.stderr


LYING_COUNTS = {
    "yaml-count-2^62": 2**62,
    "yaml-count-10^12": 10**12,
    "yaml-count-2^63-1": 2**63 - 1,
}


@pytest.mark.parametrize("count", LYING_COUNTS.values(), ids=LYING_COUNTS)
@pytest.mark.parametrize("command", ["info", "allan"])
def test_a_count_the_files_cannot_hold_is_not_believed(
    count: int, command: str, tmp_path: Path
) -> None:
    folder = _meta(topics=[("/imu/data", IMU, count)])(tmp_path)
    result = run([command, folder], tmp_path, expect_success=True)
    assert "more messages than its" in result.stderr and "GB" not in result.stderr


@pytest.mark.parametrize("count", [-5, "1e300", "'300'", "[300]"], ids=lambda c: f"yaml-count-{c}")
def test_a_count_that_is_not_a_count_is_unknown(count: object, tmp_path: Path) -> None:
    folder = _meta(topics=[("/imu/data", IMU, count)])(tmp_path)
    result = run(["info", folder], tmp_path, expect_success=True)
    assert "300 samples" in result.stdout


def test_metadata_of_100000_topics_is_set_aside(tmp_path: Path) -> None:
    topics = [(f"/t{i}", "std_msgs/msg/String", 0) for i in range(100_000)]
    result = run(["info", _meta(topics=topics)(tmp_path)], tmp_path, expect_success=True)
    assert "too large for rosbag2 metadata" in result.stderr


@pytest.mark.parametrize("command", ["info"])
def test_20000_missing_files_are_counted_not_listed(command: str, tmp_path: Path) -> None:
    files = ["bag.db3", *(f"gone_{i}.db3" for i in range(20_000))]
    result = run([command, _meta(files=files)(tmp_path)], tmp_path, expect_success=True)
    assert "and 19,995 more" in result.stderr


def test_20000_files_listed_and_none_there_is_one_short_error(tmp_path: Path) -> None:
    files = [f"gone_{i}.db3" for i in range(20_000)]
    result = run(["allan", _meta(files=files, db=False)(tmp_path)], tmp_path)
    assert "and 19,995 more" in result.stderr


@pytest.mark.parametrize("name", ["../../../etc/passwd", "/dev/zero", "/proc/self/mem"],
                         ids=lambda n: f"yaml-file-{n.strip('/').replace('/', '-')}")  # fmt: skip
def test_a_listed_file_outside_the_bag_is_never_read(name: str, tmp_path: Path) -> None:
    result = run(["allan", _meta(files=[name], db=False)(tmp_path)], tmp_path)
    assert "none of the files" in result.stderr
