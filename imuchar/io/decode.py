"""Decode batches of raw IMU messages (:class:`~imuchar.io.messages.RawBatch`) into arrays.

Two paths give the same :class:`Decoded`, bit for bit:

* the fixed-layout path reads ``sensor_msgs/msg/Imu`` and ``geometry_msgs/msg/Vector3Stamped``
  in ROS 2 CDR (little-endian) and ROS 1 straight out of the batch's buffer with numpy, a few
  gathers per batch and no Python loop over messages;
* the generic path deserializes message by message with rosbags' type store (the standard
  ROS 2 Humble or ROS 1 Noetic types, or the definition the file embeds when it is another one).

The fixed layout is used only when :func:`fixed_layout_supported` says the topic's type,
encoding and embedded definition are the standard ones.  Inside such a batch, a message whose
bytes do not fit the layout (big-endian CDR, a size that disagrees with its frame_id length, a
missing string terminator) is handed to the generic path alone; if that fails too the message is
damaged and :class:`~imuchar.errors.LogError` names the topic and the message.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt

from imuchar.errors import LogError, LogFormatError
from imuchar.io.messages import IMU, VECTOR3_STAMPED, RawBatch, normalise_type

if TYPE_CHECKING:  # rosbags is imported where the generic path needs it: the fixed layout
    # path never does, and its type system costs 20-30 ms of every run's start
    from rosbags.interfaces.typing import Typesdict
    from rosbags.typesys.store import Typestore

__all__ = ["STANDARD_MD5", "Decoded", "decode", "fixed_layout_supported"]

#: ROS 1 MD5 sums of the standard definitions (as in bag connection headers).
STANDARD_MD5: dict[str, str] = {
    IMU: "6a62c6daae103f4ff57a132d6f95cec2",
    VECTOR3_STAMPED: "7b324c7325e683bf02a9b14b01090ec7",
}

VectorField = Literal["angular_velocity", "linear_acceleration", "vector"]
VECTOR_FIELDS: tuple[VectorField, ...] = ("angular_velocity", "linear_acceleration", "vector")

_F64 = npt.NDArray[np.float64]
_I64 = npt.NDArray[np.int64]


@dataclass(frozen=True)
class Decoded:
    """The numbers of one batch of IMU messages.

    Attributes
    ----------
    stamp_ns : ndarray of int64, shape (n,)
        ``header.stamp``, ns since the epoch (sec * 1e9 + nanosec; ROS 1 seconds read unsigned).
    log_time_ns : ndarray of int64, shape (n,)
        Log (receive) time, ns since the epoch, copied from the batch.
    angular_velocity : ndarray of float64, shape (n, 3), or None
        ``angular_velocity`` x, y, z as stored (rad/s for a conforming ``Imu``); None when the
        type has no such field (``Vector3Stamped``).
    linear_acceleration : ndarray of float64, shape (n, 3), or None
        ``linear_acceleration`` x, y, z as stored (m/s^2 for a conforming ``Imu``), or None.
    vector : ndarray of float64, shape (n, 3), or None
        ``vector`` x, y, z of a ``Vector3Stamped`` (unit set by the topic), or None.
    n_generic : int
        How many messages went through the generic (per-message, rosbags) decoder rather than
        the fixed layout: 0 on the fast path, n when the layout was not usable.
    """

    stamp_ns: _I64
    log_time_ns: _I64
    angular_velocity: _F64 | None = None
    linear_acceleration: _F64 | None = None
    vector: _F64 | None = None
    n_generic: int = 0

    def __len__(self) -> int:
        return int(self.stamp_ns.size)


@dataclass(frozen=True)
class _Layout:
    """Fixed layout of one type: float64 count after the header, first float of each vector."""

    n_floats: int
    vectors: tuple[tuple[VectorField, int], ...]


_LAYOUTS: dict[str, _Layout] = {
    # orientation (4), its covariance (9), angular_velocity (3), covariance (9),
    # linear_acceleration (3), covariance (9)
    IMU: _Layout(37, (("angular_velocity", 13), ("linear_acceleration", 25))),
    VECTOR3_STAMPED: _Layout(3, (("vector", 0),)),
}

_STORES = {"cdr": "ROS2_HUMBLE", "ros1": "ROS1_NOETIC"}  # rosbags.typesys.Stores members


# --------------------------------------------------------------------------------------------
# Public API


def fixed_layout_supported(
    msgtype: str, encoding: str, definition: str | None = None, md5: str | None = None
) -> bool:
    """Whether messages of this type can be read with the fixed layout.

    Parameters
    ----------
    msgtype : str
        Type name, ``sensor_msgs/msg/Imu`` or ``sensor_msgs/Imu``.
    encoding : str
        Message encoding, ``cdr`` or ``ros1``.
    definition : str or None
        The message definition the file embeds (ros2msg, ros2idl or ros1msg text), if any.
        Compared field by field (after parsing, so comments and spacing do not matter) with the
        standard definition; a type it does not define is taken as standard.
    md5 : str or None
        ROS 1 only: the MD5 sum the container gives for the type.  When present (and not
        ``*``) it decides alone: equal to :data:`STANDARD_MD5` means standard.

    Returns
    -------
    bool
        True for ``Imu`` or ``Vector3Stamped`` in ``cdr`` or ``ros1`` with the standard fields.
        Each message's CDR encapsulation is still checked by :func:`decode`.
    """
    return _fixed_layout_supported(normalise_type(msgtype), encoding, definition or None, md5)


def decode(
    batch: RawBatch,
    msgtype: str,
    encoding: str,
    definition: str | None = None,
    *,
    md5: str | None = None,
    start_index: int = 0,
    source: str = "log",
) -> Decoded:
    """Decode every message of a batch.

    Parameters
    ----------
    batch : RawBatch
        Raw messages of one topic; the arrays are not modified.
    msgtype : str
        Type name of the topic (``sensor_msgs/msg/Imu``, ``sensor_msgs/Imu``...).  Another type
        is decoded if it has a ``header`` and any of ``angular_velocity``,
        ``linear_acceleration``, ``vector`` (each with x, y, z).
    encoding : str
        ``cdr`` (ROS 2) or ``ros1``.
    definition : str or None
        The embedded message definition, if the file has one (see
        :func:`fixed_layout_supported`); needed for a type that rosbags does not know.
    md5 : str or None
        ROS 1 MD5 sum of the type, if the container gives it.
    start_index : int
        Index of the batch's first message within its topic, for error messages.
    source : str
        The file, for error messages.

    Returns
    -------
    Decoded
        ``angular_velocity`` and ``linear_acceleration`` for ``Imu``, ``vector`` for
        ``Vector3Stamped``; the other fields None.

    Raises
    ------
    LogFormatError
        If the encoding is neither ``cdr`` nor ``ros1``.
    LogError
        If a message does not parse (truncated, garbage, outside its chunk), or the type cannot
        be decoded (unknown without a usable definition, or without the fields above).
    """
    typename = normalise_type(msgtype)
    if encoding not in _STORES:
        raise LogFormatError(
            f"{source}: topic {batch.topic} ({typename}) has message encoding {encoding!r}; "
            "imuchar decodes only 'cdr' (ROS 2) and 'ros1' messages"
        )
    where = _Where(source, batch.topic, typename, encoding, start_index)
    definition = definition or None
    n = len(batch)
    layout = _LAYOUTS.get(typename)
    if layout is not None and _fixed_layout_supported(typename, encoding, definition, md5):
        return _decode_fixed(batch, layout, where, definition, md5)

    generic = _generic_for(where, definition, md5)
    stamp_ns = np.empty(n, np.int64)
    vectors = {name: np.empty((n, 3), np.float64) for name in generic.vectors}
    _decode_generic(batch, np.arange(n), generic, where, stamp_ns, vectors)
    return _make_decoded(batch, stamp_ns, vectors, n)


# --------------------------------------------------------------------------------------------
# Context for messages


@dataclass(frozen=True)
class _Where:
    source: str
    topic: str
    typename: str
    encoding: str
    start_index: int

    def error(self, index: int, size: int, problem: str) -> LogError:
        return LogError(
            f"{self.source}: message {self.start_index + index} on {self.topic} "
            f"({self.typename}, {self.encoding}, {size} bytes) does not parse: {problem}; "
            "the log is damaged there (or the topic's type is not what the file declares)"
        )

    def type_error(self, problem: str) -> LogError:
        return LogError(
            f"{self.source}: cannot decode {self.topic} ({self.typename}, {self.encoding}): "
            f"{problem}; choose an IMU topic of type {IMU} or {VECTOR3_STAMPED}"
        )


def _make_decoded(
    batch: RawBatch, stamp_ns: _I64, vectors: dict[VectorField, _F64], n_generic: int
) -> Decoded:
    return Decoded(
        stamp_ns=stamp_ns,
        log_time_ns=np.array(batch.log_time_ns, dtype=np.int64, copy=True),
        angular_velocity=vectors.get("angular_velocity"),
        linear_acceleration=vectors.get("linear_acceleration"),
        vector=vectors.get("vector"),
        n_generic=n_generic,
    )


# --------------------------------------------------------------------------------------------
# Fixed layout


def _windows(buffer: npt.NDArray[np.uint8], width: int) -> npt.NDArray[np.void]:
    """Every ``width``-byte window of ``buffer`` (one starting at each byte), as one void item.

    Indexing it with byte positions copies ``width`` bytes per position, whatever their
    alignment: the fixed-layout path's gather.
    """
    count = max(buffer.size - width + 1, 0)
    return np.ndarray((count,), dtype=f"V{width}", buffer=buffer, strides=(1,))


def _decode_fixed(
    batch: RawBatch, layout: _Layout, where: _Where, definition: str | None, md5: str | None
) -> Decoded:
    """Read the fixed layout; messages that do not fit it go to the generic decoder.

    Both layouts keep sec at +4, nanosec at +8 and the frame_id length at +12 from the start of
    the message (CDR: after the 4-byte encapsulation header; ROS 1: after ``seq``).
    """
    n = len(batch)
    buffer = np.ascontiguousarray(batch.buffer, dtype=np.uint8).reshape(-1)
    offsets = np.asarray(batch.offsets, dtype=np.int64)
    sizes = np.asarray(batch.sizes, dtype=np.int64)
    cdr = where.encoding == "cdr"
    float_bytes = 8 * layout.n_floats
    min_size = (20 if cdr else 16) + float_bytes
    ok = (offsets >= 0) & (sizes >= min_size) & (offsets <= buffer.size - sizes)
    if ok.any():
        # Where ok is False read at 0 instead: some message fits, so the buffer is long enough.
        start = np.where(ok, offsets, 0)
        # CDR: encapsulation, sec, nanosec, frame_id length; ROS 1: seq, sec, nanosec, length.
        head = _windows(buffer, 16)[start].view("<u4").reshape(n, 4)
        length = head[:, 3].astype(np.int64)
        if cdr:
            sec = head[:, 1].view("<i4").astype(np.int64)
            first_float = 4 + ((12 + length + 7) & ~7)
            tail = sizes - first_float - float_bytes
            ok &= ((head[:, 0] & 0xFFFF) == 0x0100) & (length >= 1) & (tail >= 0) & (tail <= 3)
            ok &= buffer[np.where(ok, start + 15 + length, 0)] == 0  # the string's NUL
        else:
            sec = head[:, 1].astype(np.int64)
            first_float = 16 + length
            ok &= sizes == first_float + float_bytes
        stamp_ns = sec * 1_000_000_000 + head[:, 2]
        at = np.where(ok, start + first_float, 0)
        window = _windows(buffer, 24)
        vectors = {
            name: window[at + 8 * first].view("<f8").reshape(n, 3).astype(np.float64, copy=False)
            for name, first in layout.vectors
        }
    else:
        stamp_ns = np.empty(n, np.int64)
        vectors = {name: np.empty((n, 3), np.float64) for name, _ in layout.vectors}
    suspects = np.flatnonzero(~ok)
    if suspects.size:
        generic = _generic_for(where, definition, md5)
        _decode_generic(batch, suspects, generic, where, stamp_ns, vectors)
    return _make_decoded(batch, stamp_ns, vectors, int(suspects.size))


# --------------------------------------------------------------------------------------------
# Generic path


@dataclass(frozen=True)
class _Generic:
    """A rosbags deserializer for one type and the vector fields to take from it."""

    deserialize: Callable[[bytes, str], Any]
    vectors: tuple[VectorField, ...]
    unsigned_sec: bool


def _decode_generic(
    batch: RawBatch,
    indices: _I64,
    generic: _Generic,
    where: _Where,
    stamp_ns: _I64,
    vectors: dict[VectorField, _F64],
) -> None:
    """Deserialize messages ``indices`` one by one into ``stamp_ns`` and ``vectors``."""
    buffer_size = int(np.asarray(batch.buffer).size)
    typename = where.typename
    for i in indices.tolist():
        offset, size = int(batch.offsets[i]), int(batch.sizes[i])
        if offset < 0 or size < 0 or offset + size > buffer_size:
            raise where.error(
                i, size, f"it lies outside its chunk (offset {offset}, chunk {buffer_size} bytes)"
            )
        try:
            message = generic.deserialize(batch.message(i), typename)
            stamp = message.header.stamp
            sec = int(stamp.sec)
            nanosec = int(stamp.nanosec)
            for name in generic.vectors:
                value = getattr(message, name)
                vectors[name][i] = (value.x, value.y, value.z)
        except Exception as exc:  # rosbags raises SerdeError, struct.error, ValueError...
            raise where.error(i, size, str(exc).rstrip(".") or type(exc).__name__) from exc
        if generic.unsigned_sec:
            sec &= 0xFFFFFFFF
        stamp_ns[i] = sec * 1_000_000_000 + nanosec


def _generic_for(where: _Where, definition: str | None, md5: str | None) -> _Generic:
    found = _generic(where.typename, where.encoding, definition, _clean_md5(md5))
    if isinstance(found, str):
        raise where.type_error(found)
    return found


@functools.lru_cache(maxsize=32)
def _generic(
    typename: str, encoding: str, definition: str | None, md5: str | None
) -> _Generic | str:
    """The deserializer for a topic, or why there is none (cached per type and definition)."""
    from rosbags.typesys.store import Typestore

    standard = _standard_store(encoding)
    store = standard
    standard_md5 = md5 is not None and md5 == STANDARD_MD5.get(typename)
    parsed = None if standard_md5 else _parse_definition(definition, typename)
    if parsed is not None and not _same_as_standard(typename, parsed, standard.fielddefs):
        custom = _custom_store(typename, parsed, standard)
        if isinstance(custom, Typestore):
            store = custom
        elif typename not in standard.fielddefs:
            return custom
    if typename not in store.fielddefs:
        return "rosbags does not know this type and the file embeds no usable definition of it"
    header = _field_type(store, typename, "header")
    stamp = _field_type(store, header, "stamp")
    if not _has_fields(store, stamp, {"sec", "nanosec"}):
        return "the type has no header.stamp with sec and nanosec"
    found = tuple(
        name
        for name in VECTOR_FIELDS
        if _has_fields(store, _field_type(store, typename, name), {"x", "y", "z"})
    )
    if not found:
        return "the type has no angular_velocity, linear_acceleration or vector field"
    try:
        store.get_msgdef(typename)
    except Exception as exc:  # rosbags' code generation for a user definition
        return f"rosbags cannot use its definition ({exc})"
    deserialize = store.deserialize_cdr if encoding == "cdr" else store.deserialize_ros1
    return _Generic(deserialize, found, unsigned_sec=encoding == "ros1")


def _field_type(store: Typestore, typename: str | None, field: str) -> str | None:
    """The message type of field ``field`` of ``typename``, or None if it is not a message."""
    from rosbags.interfaces import Nodetype

    entry = store.fielddefs.get(typename or "")
    desc = dict(entry[1]).get(field) if entry is not None else None
    return desc[1] if desc is not None and desc[0] == Nodetype.NAME else None


def _has_fields(store: Typestore, typename: str | None, names: set[str]) -> bool:
    entry = store.fielddefs.get(typename or "")
    return entry is not None and names <= {name for name, _ in entry[1]}


@functools.lru_cache(maxsize=2)
def _standard_store(encoding: str) -> Typestore:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores[_STORES[encoding]])


def _custom_store(typename: str, parsed: Typesdict, standard: Typestore) -> Typestore | str:
    """A type store holding the embedded definition, completed from the standard types."""
    from rosbags.typesys import Stores, get_typestore

    types: Typesdict = dict(parsed)
    pending = list(types)
    empty = get_typestore(Stores.EMPTY)
    while pending:
        for ref in _references(types[pending.pop()]):
            if ref in types or ref in empty.fielddefs:
                continue
            if ref not in standard.fielddefs:
                return f"its embedded definition uses {ref}, which it does not define"
            types[ref] = standard.fielddefs[ref]
            pending.append(ref)
    try:
        empty.register(types)
    except Exception as exc:  # TypesysError, or code generation failing on odd input
        return f"rosbags cannot use its embedded definition ({exc})"
    return empty


# --------------------------------------------------------------------------------------------
# Definitions


@functools.lru_cache(maxsize=64)
def _fixed_layout_supported(
    typename: str, encoding: str, definition: str | None, md5: str | None
) -> bool:
    if typename not in _LAYOUTS or encoding not in _STORES:
        return False
    md5 = _clean_md5(md5)
    if encoding == "ros1" and md5 is not None:
        return md5 == STANDARD_MD5[typename]
    if definition is None:
        return True
    if normal_form(definition) == STANDARD_DEFINITIONS.get((typename, encoding)):
        return True  # the standard text, comments and spacing aside: no need to parse it
    parsed = _parse_definition(definition, typename)
    return parsed is not None and _same_as_standard(
        typename, parsed, _standard_store(encoding).fielddefs
    )


# The parts of the standard definitions below, as rosbags writes them.
_IMU_FIELDS = (
    "std_msgs/Header header",
    "geometry_msgs/Quaternion orientation",
    "float64[9] orientation_covariance",
    "geometry_msgs/Vector3 angular_velocity",
    "float64[9] angular_velocity_covariance",
    "geometry_msgs/Vector3 linear_acceleration",
    "float64[9] linear_acceleration_covariance",
)
_STAMPED_FIELDS = ("std_msgs/Header header", "geometry_msgs/Vector3 vector")
_HEADER = {
    "cdr": ("MSG: std_msgs/Header", "builtin_interfaces/Time stamp", "string frame_id",
            "MSG: builtin_interfaces/Time", "int32 sec", "uint32 nanosec"),
    "ros1": ("MSG: std_msgs/Header", "uint32 seq", "time stamp", "string frame_id"),
}  # fmt: skip
_QUATERNION = ("MSG: geometry_msgs/Quaternion", "float64 x", "float64 y", "float64 z", "float64 w")
_VECTOR3 = ("MSG: geometry_msgs/Vector3", "float64 x", "float64 y", "float64 z")
#: The standard definitions (ROS 2 Humble for CDR, ROS 1 Noetic for ros1) in the normal form of
#: :func:`normal_form`, as rosbags' ``generate_msgdef`` (and the ROS tools) write them: a
#: definition of this form is the standard one without parsing it, which spares loading
#: rosbags' type stores (0.15 s). ``tests/io/test_decode.py`` checks them against rosbags.
STANDARD_DEFINITIONS: dict[tuple[str, str], str] = {
    **{(IMU, enc): "\n".join((*_IMU_FIELDS, *head, *_QUATERNION, *_VECTOR3))
       for enc, head in _HEADER.items()},
    **{(VECTOR3_STAMPED, enc): "\n".join((*_STAMPED_FIELDS, *head, *_VECTOR3))
       for enc, head in _HEADER.items()},
}  # fmt: skip


def normal_form(definition: str) -> str:
    """A msg definition with comments, blank lines and separators removed, spaces collapsed."""
    lines = []
    for line in definition.splitlines():
        line = line.split("#", 1)[0].strip()
        if line and set(line) != {"="}:
            lines.append(" ".join(line.split()))
    return "\n".join(lines)


def _clean_md5(md5: str | None) -> str | None:
    md5 = (md5 or "").strip().lower()
    return None if md5 in ("", "*") else md5


_SEPARATOR = re.compile(r"^={3,}\s*$", re.MULTILINE)
_IDL_HEADER = re.compile(r"^\s*IDL:\s*\S+\s*$", re.MULTILINE)
_PREPROCESSOR = re.compile(r"^\s*#.*$", re.MULTILINE)  # rosbags' IDL parser has no #include


def _parse_definition(definition: str | None, typename: str) -> Typesdict | None:
    """Parse msg or IDL text into rosbags' field lists; None if absent or unparseable."""
    from rosbags.typesys import get_types_from_idl, get_types_from_msg

    if not definition or not definition.strip():
        return None
    try:
        if _IDL_HEADER.search(definition) or re.search(r"^\s*module\s", definition, re.M):
            types: Typesdict = {}
            for section in _SEPARATOR.split(definition):
                text = _PREPROCESSOR.sub("", _IDL_HEADER.sub("", section))
                if text.strip():
                    types.update(get_types_from_idl(text))
        else:
            types = get_types_from_msg(definition, typename)
    except Exception:  # rosbags' parser: TypesysError or a grammar failure
        return None
    return types if typename in types else None


def _references(entry: tuple[list[Any], list[tuple[str, Any]]]) -> Iterator[str]:
    """Names of the types that the fields of one type refer to."""
    from rosbags.interfaces import Nodetype

    for _, desc in entry[1]:
        while desc[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            desc = desc[1][0]
        if desc[0] == Nodetype.NAME:
            yield desc[1]


def _same_as_standard(typename: str, parsed: Typesdict, standard: Any) -> bool:
    """Whether ``typename`` and every type it uses have the standard fields (names and types).

    A type that ``parsed`` does not define is taken from ``standard``; constants are ignored.
    """
    seen: set[str] = set()
    pending = [typename]
    while pending:
        name = pending.pop()
        if name in seen:
            continue
        seen.add(name)
        mine, reference = parsed.get(name, standard.get(name)), standard.get(name)
        if mine is None or reference is None:
            return False
        if [(f.lower(), d) for f, d in mine[1]] != [(f.lower(), d) for f, d in reference[1]]:
            return False
        pending.extend(_references(mine))
    return True
