"""Tests of the batch decoder: the numpy fixed layout against rosbags' own deserializer.

Every message here is serialized by rosbags; the expected numbers come from rosbags'
``deserialize_cdr`` / ``deserialize_ros1`` of the same bytes, and are compared bit for bit.

Throughput of the fixed layout (measured by hand, not a timed test): 10^6
``sensor_msgs/msg/Imu`` in one batch, best of 5-7 runs on the 2-core development machine while
other jobs kept its load average at 3-7.  frame_id "imu": ROS 2 CDR 0.15 s (6.6 M msg/s, up to
0.40 s under the heaviest load), ROS 1 0.12 s (8.3 M msg/s, up to 0.30 s); frame_ids of 8
lengths mixed: CDR 0.24 s, ROS 1 0.17 s.  The generic path (rosbags per message): about 30 s.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from imuchar.errors import LogError, LogFormatError
from imuchar.io.decode import STANDARD_MD5, Decoded, decode, fixed_layout_supported
from imuchar.io.messages import IMU, VECTOR3_STAMPED, RawBatch
from tests.io.helpers import message

ENCODINGS = ("cdr", "ros1")
TYPES = (IMU, VECTOR3_STAMPED)
FRAME_IDS = ("", "a", "abc", "abcd", "abcdefg", "abcdefgh", "x" * 100, "imu_ü")
FIELDS = {IMU: ("angular_velocity", "linear_acceleration"), VECTOR3_STAMPED: ("vector",)}
AWKWARD = np.array(
    [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, -1e-300, 1e300, -1.7976931348623157e308,
     np.inf, -np.inf, np.nan, 1.0, -1.0, np.pi]
)  # fmt: skip


def store(encoding: str) -> Typestore:
    return get_typestore(Stores.ROS2_HUMBLE if encoding == "cdr" else Stores.ROS1_NOETIC)


def floats(rng: np.random.Generator, n: int) -> np.ndarray:
    """Normal values, awkward ones (signed zeros, subnormals, huge, inf, nan) and raw bits."""
    values = rng.normal(0.0, 1.0, n) * 10.0 ** rng.integers(-300, 300, n)
    pick = rng.random(n)
    values[pick < 0.3] = rng.choice(AWKWARD, n)[pick < 0.3]
    raw = rng.integers(0, 2**63, n, dtype=np.int64).view(np.float64)
    values[pick > 0.9] = raw[pick > 0.9]
    return values


def build(
    ts: Typestore,
    encoding: str,
    typename: str,
    sec: int,
    nanosec: int,
    frame_id: str,
    vectors: Any,
    extra: dict[str, Any] | None = None,
) -> Any:
    """A message object of ``typename`` (standard or custom) from a stamp and its vectors."""
    t = ts.types
    stamp = t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)
    if encoding == "ros1":
        header = t["std_msgs/msg/Header"](seq=7, stamp=stamp, frame_id=frame_id)
    else:
        header = t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)
    vec = [t["geometry_msgs/msg/Vector3"](*map(float, v)) for v in vectors]
    if typename == VECTOR3_STAMPED:
        return t[typename](header=header, vector=vec[0])
    fields: dict[str, Any] = dict(
        header=header,
        orientation=t["geometry_msgs/msg/Quaternion"](0.5, -0.5, 0.5, -0.5),
        orientation_covariance=np.arange(9.0),
        angular_velocity=vec[0],
        angular_velocity_covariance=-np.arange(9.0),
        linear_acceleration=vec[1],
        linear_acceleration_covariance=np.full(9, 1e-3),
    )
    return t[typename](**fields, **(extra or {}))


def serialize(
    ts: Typestore, encoding: str, msg: Any, typename: str, little_endian: bool = True
) -> bytes:
    if encoding == "cdr":
        return bytes(ts.serialize_cdr(msg, typename, little_endian=little_endian))
    return bytes(ts.serialize_ros1(msg, typename))


def messages(
    encoding: str,
    typename: str,
    n: int,
    seed: int,
    little_endian: Sequence[bool] | None = None,
    ts: Typestore | None = None,
) -> list[bytes]:
    """``n`` serialized messages with random stamps, values and frame_ids of mixed lengths."""
    rng = np.random.default_rng(seed)
    ts = ts or store(encoding)
    lo = 0 if encoding == "ros1" else -(2**31)
    secs = rng.integers(lo, 2**31, n)
    nanosecs = rng.integers(0, 10**9, n)
    values = floats(rng, n * 6).reshape(n, 2, 3)
    frames = [FRAME_IDS[i % len(FRAME_IDS)] for i in rng.permutation(n)]
    extra = {"temperature": 21.5} if typename == "custom" else None
    name = IMU if typename == "custom" else typename
    out = []
    for i in range(n):
        msg = build(ts, encoding, name, int(secs[i]), int(nanosecs[i]), frames[i], values[i], extra)
        le = True if little_endian is None else little_endian[i]
        out.append(serialize(ts, encoding, msg, name, le))
    return out


def pack(raws: Sequence[bytes], seed: int, topic: str = "/imu") -> RawBatch:
    """The messages at arbitrary offsets in one larger buffer, as in a decompressed chunk.

    Junk of 0-12 bytes lies between them, they are placed in shuffled order, and one of them
    ends exactly at the end of the buffer.
    """
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(raws))
    chunk = bytearray()
    offsets = np.empty(len(raws), np.int64)
    for i in order:
        chunk += rng.integers(0, 256, int(rng.integers(0, 13)), dtype=np.uint8).tobytes()
        offsets[i] = len(chunk)
        chunk += raws[i]
    sizes = np.array([len(r) for r in raws], np.int64)
    log_time = 1_700_000_000_000_000_000 + np.arange(len(raws), dtype=np.int64) * 5_000_000
    buffer = np.frombuffer(bytes(chunk), np.uint8)  # read-only, like a memory-mapped chunk
    return RawBatch(topic, log_time, buffer, offsets, sizes)


def reference(
    raws: Sequence[bytes], encoding: str, typename: str, ts: Typestore | None = None
) -> dict[str, np.ndarray]:
    """What rosbags' own deserializer says, as arrays."""
    ts = ts or store(encoding)
    name = IMU if typename == "custom" else typename
    fields = FIELDS[name]
    out: dict[str, list[Any]] = {"stamp_ns": [], **{f: [] for f in fields}}
    for raw in raws:
        msg: Any = (
            ts.deserialize_cdr(raw, name) if encoding == "cdr" else ts.deserialize_ros1(raw, name)
        )
        sec = msg.header.stamp.sec % 2**32 if encoding == "ros1" else msg.header.stamp.sec
        out["stamp_ns"].append(sec * 10**9 + msg.header.stamp.nanosec)
        for f in fields:
            v = getattr(msg, f)
            out[f].append([v.x, v.y, v.z])
    return {
        k: np.array(v, np.int64 if k == "stamp_ns" else np.float64).reshape(len(raws), -1)
        for k, v in out.items()
    }


def assert_matches(decoded: Decoded, expected: dict[str, np.ndarray], batch: RawBatch) -> None:
    assert decoded.stamp_ns.dtype == np.int64
    assert np.array_equal(decoded.stamp_ns, expected["stamp_ns"].ravel())
    assert np.array_equal(decoded.log_time_ns, batch.log_time_ns)
    for name in ("angular_velocity", "linear_acceleration", "vector"):
        got = getattr(decoded, name)
        if name not in expected:
            assert got is None
            continue
        assert got.dtype == np.float64 and got.shape == (len(batch), 3)
        assert np.array_equal(got.view(np.uint64), expected[name].view(np.uint64)), name


# --- the fixed layout --------------------------------------------------------------------


@pytest.mark.parametrize("typename", TYPES)
@pytest.mark.parametrize("encoding", ENCODINGS)
def test_fixed_layout_is_bit_identical_to_rosbags(encoding: str, typename: str) -> None:
    raws = messages(encoding, typename, 400, seed=1)
    batch = pack(raws, seed=2)
    before: list[np.ndarray] = [batch.buffer.copy(), batch.offsets.copy(), batch.sizes.copy()]
    decoded = decode(batch, typename, encoding)
    assert decoded.n_generic == 0
    assert len(decoded) == 400
    assert_matches(decoded, reference(raws, encoding, typename), batch)
    after: list[np.ndarray] = [batch.buffer, batch.offsets, batch.sizes]
    for was, now in zip(before, after, strict=True):
        assert np.array_equal(was, now)


@pytest.mark.parametrize("encoding", ENCODINGS)
def test_ros1_type_names_and_empty_batch(encoding: str) -> None:
    batch = pack(messages(encoding, IMU, 3, seed=3), seed=4)
    assert decode(batch, "sensor_msgs/Imu", encoding).n_generic == 0
    empty = RawBatch(
        "/imu", np.empty(0, np.int64), np.empty(0, np.uint8), np.empty(0, np.int64),
        np.empty(0, np.int64),
    )  # fmt: skip
    decoded = decode(empty, IMU, encoding)
    assert decoded.stamp_ns.shape == (0,)
    assert decoded.angular_velocity is not None and decoded.angular_velocity.shape == (0, 3)


def test_ros1_seconds_are_unsigned() -> None:
    ts = store("ros1")
    raw = serialize(ts, "ros1", build(ts, "ros1", IMU, -2, 5, "imu", [[1, 2, 3]] * 2), IMU)
    batch = pack([raw], seed=5)
    fast = decode(batch, IMU, "ros1")
    slow = decode(batch, IMU, "ros1", md5="0" * 32)  # not the standard sum: generic path
    assert fast.n_generic == 0 and slow.n_generic == 1
    assert fast.stamp_ns[0] == slow.stamp_ns[0] == (2**32 - 2) * 10**9 + 5


@pytest.mark.parametrize("extra", [1, 3])
def test_cdr_trailing_padding_is_accepted_like_rosbags(extra: int) -> None:
    raws = [r + b"\0" * extra for r in messages("cdr", VECTOR3_STAMPED, 20, seed=6)]
    batch = pack(raws, seed=7)
    decoded = decode(batch, VECTOR3_STAMPED, "cdr")
    assert decoded.n_generic == 0
    assert_matches(decoded, reference(raws, "cdr", VECTOR3_STAMPED), batch)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(
    bits=st.lists(st.integers(0, 2**64 - 1), min_size=6, max_size=6),
    frame_id=st.text(max_size=20),
    encoding=st.sampled_from(ENCODINGS),
    pad=st.integers(0, 9),
)
def test_any_float_bits_and_frame_id_round_trip(
    bits: list[int], frame_id: str, encoding: str, pad: int
) -> None:
    ts = store(encoding)
    values = np.array(bits, np.uint64).view(np.float64).reshape(2, 3)
    raw = serialize(ts, encoding, build(ts, encoding, IMU, 12, 34, frame_id, values), IMU)
    buffer = np.frombuffer(b"\x7f" * pad + raw, np.uint8)
    batch = RawBatch("/imu", np.zeros(1, np.int64), buffer, np.array([pad]), np.array([len(raw)]))
    decoded = decode(batch, IMU, encoding)
    assert decoded.n_generic == 0
    assert_matches(decoded, reference([raw], encoding, IMU), batch)


# --- the generic path ----------------------------------------------------------------------


@pytest.mark.parametrize("typename", TYPES)
def test_big_endian_cdr_goes_through_rosbags_and_matches(typename: str) -> None:
    raws = messages("cdr", typename, 60, seed=8, little_endian=[False] * 60)
    batch = pack(raws, seed=9)
    decoded = decode(batch, typename, "cdr")
    assert decoded.n_generic == 60
    assert_matches(decoded, reference(raws, "cdr", typename), batch)


def test_mixed_endianness_decodes_each_message_its_way() -> None:
    little = [bool(b) for b in np.random.default_rng(10).integers(0, 2, 80)]
    raws = messages("cdr", IMU, 80, seed=11, little_endian=little)
    batch = pack(raws, seed=12)
    decoded = decode(batch, IMU, "cdr")
    assert decoded.n_generic == little.count(False)
    assert_matches(decoded, reference(raws, "cdr", IMU), batch)


def custom_imu(encoding: str) -> tuple[str, Typestore]:
    """The standard Imu definition with an extra field, and a store that can write it."""
    standard, _ = store(encoding).generate_msgdef(IMU, ros_version=1 if encoding == "ros1" else 2)
    main, _, rest = standard.partition("=" * 80)
    text = f"{main.rstrip()}\nfloat64 temperature  # an extra field\n\n{'=' * 80}{rest}"
    ts = get_typestore(Stores.EMPTY)
    ts.register(get_types_from_msg(text, IMU))
    return text, ts


@pytest.mark.parametrize("encoding", ENCODINGS)
def test_a_definition_with_an_extra_field_turns_the_fast_path_off(encoding: str) -> None:
    definition, ts = custom_imu(encoding)
    assert not fixed_layout_supported(IMU, encoding, definition)
    raws = messages(encoding, "custom", 30, seed=13, ts=ts)
    batch = pack(raws, seed=14)
    decoded = decode(batch, IMU, encoding, definition)
    assert decoded.n_generic == 30
    assert_matches(decoded, reference(raws, encoding, "custom", ts=ts), batch)


def test_an_unknown_type_is_decoded_from_its_definition() -> None:
    text = "std_msgs/Header header\ngeometry_msgs/Vector3 angular_velocity\nuint8 quality\n"
    ts = get_typestore(Stores.ROS2_HUMBLE)
    ts.register(get_types_from_msg(text, "my_msgs/msg/Gyro"))
    t = ts.types
    header = t["std_msgs/msg/Header"](t["builtin_interfaces/msg/Time"](3, 4), "g")
    msg = t["my_msgs/msg/Gyro"](header, t["geometry_msgs/msg/Vector3"](1.0, -0.0, 1e-310), 9)
    batch = pack([bytes(ts.serialize_cdr(msg, "my_msgs/msg/Gyro"))], seed=15)
    decoded = decode(batch, "my_msgs/Gyro", "cdr", text)
    assert decoded.stamp_ns.tolist() == [3_000_000_004]
    assert decoded.angular_velocity is not None and decoded.linear_acceleration is None
    assert decoded.angular_velocity.view(np.uint64).tolist() == (
        np.array([[1.0, -0.0, 1e-310]]).view(np.uint64).tolist()
    )
    with pytest.raises(LogError, match=r"my_msgs/msg/Other.*no angular_velocity") as info:
        decode(batch, "my_msgs/msg/Other", "cdr", "std_msgs/Header header\nfloat64 x\n")
    assert "/imu" in message(info)
    with pytest.raises(LogError, match="does not know this type"):
        decode(batch, "my_msgs/msg/Other", "cdr")


# --- when the fixed layout applies ---------------------------------------------------------

ROS1_IMU_TEXT = """# This is a message to hold data from an IMU (Inertial Measurement Unit)
#
# Accelerations should be in m/s^2 (not in g's), and rotational velocity should be in rad/sec

Header header

geometry_msgs/Quaternion orientation
float64[9] orientation_covariance # Row major about x, y, z axes

geometry_msgs/Vector3 angular_velocity
float64[9]   angular_velocity_covariance # Row major about x, y, z axes

geometry_msgs/Vector3 linear_acceleration
float64[9] linear_acceleration_covariance # Row major x, y z

================================================================================
MSG: std_msgs/Header
# Standard metadata for higher-level stamped data types.
uint32 seq
#Two-integer timestamp that is expressed as:
time stamp
#Frame this data is associated with
string frame_id

================================================================================
MSG: geometry_msgs/Quaternion
# This represents an orientation in free space in quaternion form.

float64 x
float64 y
float64 z
float64 w

================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
"""

ROS2_V3S_IDL = """================================================================================
IDL: geometry_msgs/msg/Vector3Stamped
// generated from rosidl_adapter/resource/msg.idl.em
#include "geometry_msgs/msg/Vector3.idl"
#include "std_msgs/msg/Header.idl"

module geometry_msgs {
  module msg {
    @verbatim (language="comment", text=
      "This represents a Vector3 with reference coordinate frame and timestamp")
    struct Vector3Stamped {
      std_msgs::msg::Header header;
      geometry_msgs::msg::Vector3 vector;
    };
  };
};
================================================================================
IDL: geometry_msgs/msg/Vector3
module geometry_msgs {
  module msg {
    struct Vector3 {
      double x;
      double y;
      double z;
    };
  };
};
"""


@pytest.mark.parametrize("typename", TYPES)
@pytest.mark.parametrize("encoding", ENCODINGS)
def test_standard_definitions_keep_the_fast_path(encoding: str, typename: str) -> None:
    text, _ = store(encoding).generate_msgdef(typename, ros_version=1 if encoding == "ros1" else 2)
    spaced = "# leading comment\n\n" + "\n".join(
        line if line.startswith(("MSG:", "=")) else f"  {line.replace(' ', '   ')}  # note\n"
        for line in text.splitlines()
    )
    assert fixed_layout_supported(typename, encoding, text)
    assert fixed_layout_supported(typename, encoding, spaced)
    assert fixed_layout_supported(typename, encoding, None)
    assert fixed_layout_supported(typename, encoding, "")


def test_real_world_definition_texts_keep_the_fast_path() -> None:
    assert fixed_layout_supported("sensor_msgs/Imu", "ros1", ROS1_IMU_TEXT)
    assert not fixed_layout_supported("sensor_msgs/Imu", "cdr", ROS1_IMU_TEXT)  # seq
    ros1_v3s = "Header header\nVector3 vector\n"  # relative names, types taken as standard
    assert fixed_layout_supported("geometry_msgs/Vector3Stamped", "ros1", ros1_v3s)
    assert fixed_layout_supported(VECTOR3_STAMPED, "cdr", ROS2_V3S_IDL)
    assert not fixed_layout_supported(
        VECTOR3_STAMPED, "cdr", ROS2_V3S_IDL.replace("double z;", "float z;")
    )
    assert not fixed_layout_supported(IMU, "cdr", "this is } not a definition {")


def test_ros1_md5_decides_when_given() -> None:
    for typename in TYPES:  # the well-known sums are rosbags' own
        assert STANDARD_MD5[typename] == store("ros1").generate_msgdef(typename)[1]
    assert fixed_layout_supported(IMU, "ros1", None, md5=STANDARD_MD5[IMU])
    assert fixed_layout_supported(IMU, "ros1", "garbage", md5=STANDARD_MD5[IMU].upper())
    assert not fixed_layout_supported(IMU, "ros1", ROS1_IMU_TEXT, md5=STANDARD_MD5[VECTOR3_STAMPED])
    assert fixed_layout_supported(IMU, "ros1", ROS1_IMU_TEXT, md5="*")
    assert fixed_layout_supported(IMU, "cdr", None, md5="0" * 32)  # ROS 1 only


def test_other_types_and_encodings_are_not_fixed() -> None:
    assert not fixed_layout_supported("sensor_msgs/msg/MagneticField", "cdr", None)
    assert not fixed_layout_supported(IMU, "json", None)
    batch = pack(messages("cdr", IMU, 2, seed=16), seed=17)
    with pytest.raises(LogFormatError, match="'json'") as info:
        decode(batch, IMU, "json", source="log.mcap")
    assert "log.mcap" in message(info)


# --- damaged messages ----------------------------------------------------------------------


def damage(raws: list[bytes], index: int, how: str, encoding: str) -> list[bytes]:
    raw = bytearray(raws[index])
    if how == "truncated":
        raw = raw[: len(raw) - 5]
    elif how == "garbage":
        raw[:] = np.random.default_rng(18).integers(0, 256, len(raw), dtype=np.uint8).tobytes()
        raw[0] = 0x42  # not a CDR encapsulation
        raw[12:16] = (10**6).to_bytes(4, "little")  # ROS 1: a frame_id longer than the message
    elif how == "length":
        raw[12:16] = (int.from_bytes(raw[12:16], "little") + 8).to_bytes(4, "little")
    elif how == "padded":
        raw += b"\0" * (4 if encoding == "cdr" else 1)
    out = list(raws)
    out[index] = bytes(raw)
    return out


@pytest.mark.parametrize("how", ["truncated", "garbage", "length", "padded"])
@pytest.mark.parametrize("encoding", ENCODINGS)
def test_damaged_messages_raise_log_error_naming_topic_and_index(encoding: str, how: str) -> None:
    raws = damage(messages(encoding, IMU, 40, seed=19), 17, how, encoding)
    batch = pack(raws, seed=20, topic="/sensors/imu")
    with pytest.raises(LogError, match="message 1017 on /sensors/imu") as info:
        decode(batch, IMU, encoding, start_index=1000, source="run.bag")
    assert message(info).startswith("run.bag: ")
    assert info.value.__cause__ is not None


def test_missing_string_terminator_raises_log_error() -> None:
    raws = messages("cdr", VECTOR3_STAMPED, 5, seed=21)
    raw = bytearray(raws[2])
    length = int.from_bytes(raw[12:16], "little")
    raw[16 + length - 1] = ord("z")
    raws[2] = bytes(raw)
    with pytest.raises(LogError, match=r"message 2 .*terminator"):
        decode(pack(raws, seed=22), VECTOR3_STAMPED, "cdr")


def test_message_outside_its_chunk_raises_log_error() -> None:
    batch = pack(messages("ros1", IMU, 3, seed=23), seed=24)
    sizes = batch.sizes.copy()
    sizes[1] = batch.buffer.size
    broken = RawBatch(batch.topic, batch.log_time_ns, batch.buffer, batch.offsets, sizes)
    with pytest.raises(LogError, match=r"message 1 .*outside its chunk"):
        decode(broken, IMU, "ros1")


def test_standard_definitions_are_those_of_rosbags() -> None:
    from rosbags.typesys import Stores, get_typestore

    from imuchar.io.decode import STANDARD_DEFINITIONS, normal_form

    assert len(STANDARD_DEFINITIONS) == 4
    for (typename, encoding), standard in STANDARD_DEFINITIONS.items():
        store = get_typestore(Stores.ROS2_HUMBLE if encoding == "cdr" else Stores.ROS1_NOETIC)
        text, _ = store.generate_msgdef(typename, ros_version=2 if encoding == "cdr" else 1)
        assert normal_form(text) == standard, (typename, encoding)
        # comments and spacing do not change it; a changed field does
        assert normal_form("# comment\n" + text.replace(" ", "  ")) == standard
        assert normal_form(text.replace("float64 x", "float32 x", 1)) != standard
