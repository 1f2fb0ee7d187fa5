"""Fast CDR encoders and vectorised decoders for the loop messages of ``iso_core.topics``.

The in-process engine writes about ten messages per 0.5 ms step, so serialising through generic
message objects is too slow. The encoders here build the little-endian CDR (XCDR1, encapsulation
``00 01 00 00``) of the few standard message types the loop uses by hand, with every constant part
(frame id, channel names, alignment padding, sequence lengths) precomputed once per topic. Their
output is byte-identical to ``typestore.serialize_cdr(msg, msgtype)`` of the rosbags ROS2_JAZZY
typestore, and therefore to what rclpy publishes (checked in ``test_cdr.py``).

The decoders go the other way for the bag reader: all messages of one topic in our bags have the
same layout (same frame id, same channel names), so a topic is decoded as one ``(n, L)`` byte matrix
with fixed-offset column slices instead of message by message. When the layout varies, they fall
back to rosbags' ``deserialize_cdr``.

CDR alignment is relative to the end of the 4-byte encapsulation header; ``header.stamp`` is
``sec = stamp_ns // 10**9`` (int32) and ``nanosec = stamp_ns - sec 10**9`` (uint32).
"""

from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

__all__ = [
    "ACCEL_NAMES",
    "ACCEL_STAMPED",
    "CLOCK",
    "CLOCK_NAMES",
    "DIAGNOSTIC_ARRAY",
    "ENCAPSULATION_LE",
    "JOINT_STATE",
    "NS_PER_S",
    "VECTOR3_NAMES",
    "VECTOR3_STAMPED",
    "WRENCH_NAMES",
    "WRENCH_STAMPED",
    "AccelStampedEncoder",
    "DecodedArrays",
    "DiagnosticArrayRecord",
    "DiagnosticStatus",
    "JointStateEncoder",
    "RawMessages",
    "Stamp",
    "Values",
    "Vector3StampedEncoder",
    "WrenchStampedEncoder",
    "decode_accel_stamped",
    "decode_clock",
    "decode_diagnostic_arrays",
    "decode_joint_state_positions",
    "decode_vector3_stamped",
    "decode_wrench_stamped",
    "encode_accel_stamped",
    "encode_clock",
    "encode_diagnostic_array",
    "encode_vector3_stamped",
    "encode_wrench_stamped",
    "split_stamp",
    "stack_raw",
]

NS_PER_S = 1_000_000_000
ENCAPSULATION_LE = b"\x00\x01\x00\x00"
"""CDR little-endian encapsulation header (representation id CDR_LE, options 0)."""

JOINT_STATE = "sensor_msgs/msg/JointState"
ACCEL_STAMPED = "geometry_msgs/msg/AccelStamped"
VECTOR3_STAMPED = "geometry_msgs/msg/Vector3Stamped"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
CLOCK = "rosgraph_msgs/msg/Clock"
DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"

ACCEL_NAMES: tuple[str, ...] = ("linear.x", "linear.y", "linear.z", "angular.x", "angular.y", "angular.z")
VECTOR3_NAMES: tuple[str, ...] = ("x", "y", "z")
WRENCH_NAMES: tuple[str, ...] = ("force.x", "force.y", "force.z", "torque.x", "torque.y", "torque.z")
CLOCK_NAMES: tuple[str, ...] = ("clock",)

RawMessages = Sequence[bytes] | Sequence[memoryview] | np.ndarray
"""Serialized messages: a sequence of CDR buffers, or an ``(n, L)`` uint8 matrix of equal-length ones."""
Stamp = int | np.integer[Any]
"""A time in ns (Python or numpy integer)."""
Values = Sequence[float] | np.ndarray
"""Float values (list, tuple or 1-D array)."""

_STAMP = struct.Struct("<iI")
_U32 = struct.Struct("<I")
_STAMP_RANGE = (-(2**31) * NS_PER_S, 2**31 * NS_PER_S)


def split_stamp(stamp_ns: Stamp) -> tuple[int, int]:
    """Split a time in ns into ``(sec, nanosec)`` of ``builtin_interfaces/Time`` (nanosec in [0, 1e9))."""
    stamp_ns = int(stamp_ns)
    if not _STAMP_RANGE[0] <= stamp_ns < _STAMP_RANGE[1]:
        raise ValueError(f"stamp {stamp_ns} ns is outside the int32 seconds range of builtin_interfaces/Time")
    return divmod(stamp_ns, NS_PER_S)


# --------------------------------------------------------------------------------------------------
# constant blocks
# --------------------------------------------------------------------------------------------------


class _Block:
    """Builder for a constant run of CDR bytes that starts at a known (relative) stream offset."""

    def __init__(self, offset: int) -> None:
        self.offset = offset
        self.parts: list[bytes] = []

    def align(self, size: int) -> None:
        """Insert zero padding so that the next item starts at a multiple of ``size``."""
        pad = -self.offset % size
        if pad:
            self.parts.append(b"\x00" * pad)
            self.offset += pad

    def uint32(self, value: int) -> None:
        """Append an aligned uint32."""
        self.align(4)
        self.parts.append(_U32.pack(value))
        self.offset += 4

    def string(self, text: str) -> None:
        """Append an aligned CDR string (uint32 length including the NUL, bytes, NUL)."""
        data = text.encode("utf-8")
        if b"\x00" in data:
            raise ValueError(f"string {text!r} contains a NUL character")
        self.uint32(len(data) + 1)
        self.parts.append(data + b"\x00")
        self.offset += len(data) + 1

    def getvalue(self) -> bytes:
        """Return the bytes built so far."""
        return b"".join(self.parts)


def _header_tail(frame_id: str) -> _Block:
    """Block after ``header.stamp``: the frame id string (stream offset 8 after the stamp)."""
    block = _Block(8)
    block.string(frame_id)
    return block


def _doubles_block(frame_id: str) -> bytes:
    """Frame id plus the padding that 8-aligns the float64 fields of a geometry message."""
    block = _header_tail(frame_id)
    block.align(8)
    return block.getvalue()


# --------------------------------------------------------------------------------------------------
# encoders
# --------------------------------------------------------------------------------------------------


class JointStateEncoder:
    """Encoder of ``sensor_msgs/JointState`` with fixed ``name`` and empty ``velocity``/``effort``.

    Parameters
    ----------
    names
        Channel names (``JointState.name``); the encoded ``position`` must have this length.
    frame_id
        ``header.frame_id``.

    Calling the encoder with ``(stamp_ns, position)`` returns the CDR bytes; only the stamp and the
    doubles are formatted per call, everything else is precomputed.
    """

    __slots__ = ("_mid", "_n", "_struct", "frame_id", "names")

    def __init__(self, names: Sequence[str], frame_id: str = "") -> None:
        if isinstance(names, str):
            raise TypeError("names must be a sequence of strings, not a string")
        self.names: tuple[str, ...] = tuple(str(name) for name in names)
        self.frame_id = str(frame_id)
        self._n = len(self.names)
        block = _header_tail(self.frame_id)
        block.uint32(self._n)  # name: sequence<string>
        for name in self.names:
            block.string(name)
        block.uint32(self._n)  # position: sequence<float64>
        if self._n:
            block.align(8)  # the elements are 8-aligned; an empty sequence has no padding
        self._mid = block.getvalue()
        # position doubles, then velocity and effort: two empty sequences (8 zero bytes; the
        # position block ends 4-aligned, so no padding)
        self._struct = struct.Struct(f"<4siI{len(self._mid)}s{8 * self._n}s8x")

    def __call__(self, stamp_ns: Stamp, position: Values) -> bytes:
        """Return the CDR bytes of the message stamped ``stamp_ns`` carrying ``position``."""
        values = np.asarray(position, dtype="<f8")
        if values.shape != (self._n,):
            raise ValueError(
                f"JointState {self.names!r}: position has shape {values.shape}, expected ({self._n},)"
            )
        sec, nanosec = split_stamp(stamp_ns)
        return self._struct.pack(ENCAPSULATION_LE, sec, nanosec, self._mid, values.tobytes())


class AccelStampedEncoder:
    """Encoder of ``geometry_msgs/AccelStamped`` for one ``frame_id``: ``(stamp_ns, linear, angular)``."""

    __slots__ = ("_mid", "_struct", "frame_id")
    msgtype = ACCEL_STAMPED

    def __init__(self, frame_id: str = "") -> None:
        self.frame_id = str(frame_id)
        self._mid = _doubles_block(self.frame_id)
        self._struct = struct.Struct(f"<4siI{len(self._mid)}s6d")

    def __call__(self, stamp_ns: Stamp, linear: Values, angular: Values) -> bytes:
        """Return the CDR bytes; ``linear`` and ``angular`` are xyz triples."""
        sec, nanosec = split_stamp(stamp_ns)
        lx, ly, lz = _triple(linear, "linear")
        ax, ay, az = _triple(angular, "angular")
        return self._struct.pack(ENCAPSULATION_LE, sec, nanosec, self._mid, lx, ly, lz, ax, ay, az)


class Vector3StampedEncoder:
    """Encoder of ``geometry_msgs/Vector3Stamped`` for one ``frame_id``: ``(stamp_ns, xyz)``."""

    __slots__ = ("_mid", "_struct", "frame_id")
    msgtype = VECTOR3_STAMPED

    def __init__(self, frame_id: str = "") -> None:
        self.frame_id = str(frame_id)
        self._mid = _doubles_block(self.frame_id)
        self._struct = struct.Struct(f"<4siI{len(self._mid)}s3d")

    def __call__(self, stamp_ns: Stamp, xyz: Values) -> bytes:
        """Return the CDR bytes of the vector ``xyz``."""
        sec, nanosec = split_stamp(stamp_ns)
        x, y, z = _triple(xyz, "vector")
        return self._struct.pack(ENCAPSULATION_LE, sec, nanosec, self._mid, x, y, z)


class WrenchStampedEncoder:
    """Encoder of ``geometry_msgs/WrenchStamped`` for one ``frame_id``: ``(stamp_ns, force, torque)``."""

    __slots__ = ("_mid", "_struct", "frame_id")
    msgtype = WRENCH_STAMPED

    def __init__(self, frame_id: str = "") -> None:
        self.frame_id = str(frame_id)
        self._mid = _doubles_block(self.frame_id)
        self._struct = struct.Struct(f"<4siI{len(self._mid)}s6d")

    def __call__(self, stamp_ns: Stamp, force: Values, torque: Values) -> bytes:
        """Return the CDR bytes; ``force`` and ``torque`` are xyz triples."""
        sec, nanosec = split_stamp(stamp_ns)
        fx, fy, fz = _triple(force, "force")
        tx, ty, tz = _triple(torque, "torque")
        return self._struct.pack(ENCAPSULATION_LE, sec, nanosec, self._mid, fx, fy, fz, tx, ty, tz)


def _triple(values: Values, what: str) -> Values:
    """Check that ``values`` has three entries (cheap: no copy)."""
    if len(values) != 3:
        raise ValueError(f"{what} must have 3 components (x, y, z), got {len(values)}")
    return values


def encode_clock(stamp_ns: Stamp) -> bytes:
    """CDR bytes of ``rosgraph_msgs/Clock`` with ``clock = stamp_ns``."""
    sec, nanosec = split_stamp(stamp_ns)
    return ENCAPSULATION_LE + _STAMP.pack(sec, nanosec)


def encode_accel_stamped(stamp_ns: Stamp, frame_id: str, linear_xyz: Values, angular_xyz: Values) -> bytes:
    """CDR bytes of ``geometry_msgs/AccelStamped`` (use :class:`AccelStampedEncoder` in loops)."""
    return AccelStampedEncoder(frame_id)(stamp_ns, linear_xyz, angular_xyz)


def encode_vector3_stamped(stamp_ns: Stamp, frame_id: str, xyz: Values) -> bytes:
    """CDR bytes of ``geometry_msgs/Vector3Stamped`` (use :class:`Vector3StampedEncoder` in loops)."""
    return Vector3StampedEncoder(frame_id)(stamp_ns, xyz)


def encode_wrench_stamped(stamp_ns: Stamp, frame_id: str, force_xyz: Values, torque_xyz: Values) -> bytes:
    """CDR bytes of ``geometry_msgs/WrenchStamped`` (use :class:`WrenchStampedEncoder` in loops)."""
    return WrenchStampedEncoder(frame_id)(stamp_ns, force_xyz, torque_xyz)


# --------------------------------------------------------------------------------------------------
# diagnostics (rare: rosbags' own serializer)
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DiagnosticStatus:
    """One ``diagnostic_msgs/DiagnosticStatus``: level 0 OK, 1 WARN, 2 ERROR, 3 STALE."""

    level: int
    name: str
    message: str = ""
    hardware_id: str = ""
    values: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.level, int | np.integer) or not 0 <= int(self.level) <= 3:
            raise ValueError(f"diagnostic status {self.name!r}: level must be 0..3, got {self.level!r}")
        object.__setattr__(self, "level", int(self.level))
        object.__setattr__(self, "values", {str(k): str(v) for k, v in dict(self.values).items()})

    @classmethod
    def coerce(cls, status: DiagnosticStatus | Mapping[str, Any]) -> DiagnosticStatus:
        """Accept a :class:`DiagnosticStatus` or a dict with the same keys."""
        if isinstance(status, cls):
            return status
        if isinstance(status, Mapping):
            try:
                return cls(**status)
            except TypeError as err:
                raise ValueError(f"bad diagnostic status {dict(status)!r}: {err}") from None
        raise TypeError(f"diagnostic status must be a DiagnosticStatus or a dict, not {type(status).__name__}")


@dataclass(frozen=True)
class DiagnosticArrayRecord:
    """A decoded ``diagnostic_msgs/DiagnosticArray``: header stamp, frame id and statuses."""

    stamp_ns: int
    statuses: tuple[DiagnosticStatus, ...]
    frame_id: str = ""


def _jazzy_typestore() -> Typestore:
    """The rosbags ROS 2 Jazzy typestore (rosbags caches it)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def encode_diagnostic_array(
    stamp_ns: Stamp,
    statuses: Sequence[DiagnosticStatus | Mapping[str, Any]],
    *,
    frame_id: str = "",
    typestore: Typestore | None = None,
) -> bytes:
    """CDR bytes of ``diagnostic_msgs/DiagnosticArray`` (serialised by rosbags; rare message)."""
    store = typestore if typestore is not None else _jazzy_typestore()
    types = store.types
    sec, nanosec = split_stamp(stamp_ns)
    items = [DiagnosticStatus.coerce(status) for status in statuses]
    msg = types[DIAGNOSTIC_ARRAY](
        header=types["std_msgs/msg/Header"](
            stamp=types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec), frame_id=frame_id
        ),
        status=[
            types["diagnostic_msgs/msg/DiagnosticStatus"](
                level=item.level,
                name=item.name,
                message=item.message,
                hardware_id=item.hardware_id,
                values=[
                    types["diagnostic_msgs/msg/KeyValue"](key=key, value=value)
                    for key, value in item.values.items()
                ],
            )
            for item in items
        ],
    )
    return bytes(store.serialize_cdr(msg, DIAGNOSTIC_ARRAY))


def decode_diagnostic_arrays(
    raw: Sequence[bytes] | Sequence[memoryview], *, typestore: Typestore | None = None
) -> list[DiagnosticArrayRecord]:
    """Decode ``diagnostic_msgs/DiagnosticArray`` messages into :class:`DiagnosticArrayRecord`."""
    store = typestore if typestore is not None else _jazzy_typestore()
    records = []
    for data in raw:
        msg: Any = _deserialize(store, bytes(data), DIAGNOSTIC_ARRAY)
        stamp = msg.header.stamp
        records.append(
            DiagnosticArrayRecord(
                stamp_ns=int(stamp.sec) * NS_PER_S + int(stamp.nanosec),
                statuses=tuple(
                    DiagnosticStatus(
                        level=int(s.level),
                        name=s.name,
                        message=s.message,
                        hardware_id=s.hardware_id,
                        values={kv.key: kv.value for kv in s.values},
                    )
                    for s in msg.status
                ),
                frame_id=msg.header.frame_id,
            )
        )
    return records


# --------------------------------------------------------------------------------------------------
# vectorised decoders
# --------------------------------------------------------------------------------------------------


class DecodedArrays(NamedTuple):
    """Decoded topic: header stamps [ns], channel names and one row of float64 values per message."""

    stamps_ns: np.ndarray
    names: tuple[str, ...]
    values: np.ndarray


def stack_raw(raw: RawMessages) -> np.ndarray | None:
    """Return ``raw`` as an ``(n, L)`` uint8 matrix, or ``None`` if the messages differ in length."""
    if isinstance(raw, np.ndarray):
        if raw.ndim != 2 or raw.dtype != np.uint8:
            raise ValueError(f"raw message matrix must be 2-D uint8, got {raw.ndim}-D {raw.dtype}")
        return raw
    if not raw:
        return np.zeros((0, 0), dtype=np.uint8)
    length = len(raw[0])
    if any(len(item) != length for item in raw):
        return None
    return np.frombuffer(b"".join(raw), dtype=np.uint8).reshape(len(raw), length)


def _column(rows: np.ndarray, start: int, dtype: str) -> np.ndarray:
    """Read one fixed-offset scalar column of ``rows`` as ``dtype`` (little-endian)."""
    width = np.dtype(dtype).itemsize
    return np.ascontiguousarray(rows[:, start : start + width]).view(dtype)[:, 0]


def _stamps_of(rows: np.ndarray, start: int = 4) -> np.ndarray:
    """int64 stamps [ns] of the ``builtin_interfaces/Time`` at byte ``start`` of each row."""
    sec = _column(rows, start, "<i4").astype(np.int64)
    nanosec = _column(rows, start + 4, "<u4").astype(np.int64)
    return sec * NS_PER_S + nanosec


def _doubles(rows: np.ndarray, start: int, count: int) -> np.ndarray:
    """``(n, count)`` float64 matrix read from byte ``start`` of each row."""
    block = np.ascontiguousarray(rows[:, start : start + 8 * count])
    return block.view("<f8").astype(np.float64, copy=False).reshape(rows.shape[0], count)


def _is_little_endian_cdr(rows: np.ndarray) -> bool:
    """True if every row carries the CDR_LE encapsulation header."""
    return rows.shape[1] >= 4 and bool(np.all(rows[:, :4] == np.frombuffer(ENCAPSULATION_LE, np.uint8)))


def _read_u32(data: bytes, offset: int) -> tuple[int, int]:
    """Read an aligned uint32 at relative ``offset``; return ``(value, next relative offset)``."""
    offset += -offset % 4
    (value,) = _U32.unpack_from(data, 4 + offset)
    return value, offset + 4


def _read_string(data: bytes, offset: int) -> tuple[str, int]:
    """Read a CDR string at relative ``offset``; return ``(text, next relative offset)``."""
    size, offset = _read_u32(data, offset)
    if size < 1 or 4 + offset + size > len(data):
        raise ValueError(f"bad CDR string length {size} at offset {offset}")
    return data[4 + offset : 4 + offset + size - 1].decode("utf-8"), offset + size


class _JointStateLayout(NamedTuple):
    names: tuple[str, ...]
    const_end: int  # absolute end of the constant block (frame id .. position padding)
    data_start: int  # absolute start of the position doubles


def _joint_state_layout(data: bytes) -> _JointStateLayout:
    """Parse the first message of a JointState topic far enough to locate ``position``."""
    try:
        _frame_id, offset = _read_string(data, 8)
        count, offset = _read_u32(data, offset)
        names = []
        for _ in range(count):
            name, offset = _read_string(data, offset)
            names.append(name)
        npos, offset = _read_u32(data, offset)
    except (struct.error, UnicodeDecodeError) as err:
        raise ValueError(f"malformed {JOINT_STATE} CDR: {err}") from None
    const_end = 4 + offset
    if npos:
        offset += -offset % 8
    if npos != count or 4 + offset + 8 * npos > len(data):
        raise ValueError(f"{JOINT_STATE}: {count} names but {npos} positions")
    return _JointStateLayout(tuple(names), const_end, 4 + offset)


def decode_joint_state_positions(
    raw: RawMessages, *, typestore: Typestore | None = None
) -> DecodedArrays:
    """Decode the stamps, channel names and positions of a ``sensor_msgs/JointState`` topic.

    Fast path: all messages have the same length and the same bytes from ``header.frame_id`` to
    the start of ``position`` (same frame id and names), so the positions are one fixed-offset
    column block of the ``(n, L)`` byte matrix. Otherwise every message is deserialised by rosbags
    and the channels are the ordered union of all names (NaN where a message lacks a channel).
    """
    rows = stack_raw(raw)
    if rows is not None and rows.shape[0] == 0:
        return DecodedArrays(np.zeros(0, np.int64), (), np.zeros((0, 0)))
    if rows is not None and _is_little_endian_cdr(rows):
        layout = _joint_state_layout(rows[0].tobytes())
        const = rows[:, 12 : layout.const_end]
        if bool(np.all(const == const[0])):
            values = _doubles(rows, layout.data_start, len(layout.names))
            return DecodedArrays(_stamps_of(rows), layout.names, values)
    return _decode_joint_state_generic(_as_list(raw), typestore)


def _deserialize(store: Typestore, data: bytes, msgtype: str) -> Any:
    """rosbags ``deserialize_cdr`` with its errors turned into ``ValueError``."""
    try:
        return store.deserialize_cdr(data, msgtype)
    except Exception as err:  # rosbags raises SerdeError (and struct/unicode errors inside it)
        raise ValueError(f"not a valid {msgtype} CDR message ({err})") from None


def _as_list(raw: RawMessages) -> list[bytes]:
    """Messages as a list of bytes (for the generic per-message paths)."""
    if isinstance(raw, np.ndarray):
        return [row.tobytes() for row in raw]
    return [bytes(item) for item in raw]


def _decode_joint_state_generic(raw: list[bytes], typestore: Typestore | None) -> DecodedArrays:
    """Per-message JointState decoding through rosbags; channels are the union of all names."""
    store = typestore if typestore is not None else _jazzy_typestore()
    msgs: list[Any] = [_deserialize(store, data, JOINT_STATE) for data in raw]
    index: dict[str, int] = {}
    for msg in msgs:
        if len(msg.position) != len(msg.name):
            raise ValueError(f"{JOINT_STATE}: {len(msg.name)} names but {len(msg.position)} positions")
        for name in msg.name:
            index.setdefault(name, len(index))
    values = np.full((len(msgs), len(index)), np.nan)
    stamps = np.empty(len(msgs), np.int64)
    for row, msg in enumerate(msgs):
        stamps[row] = int(msg.header.stamp.sec) * NS_PER_S + int(msg.header.stamp.nanosec)
        values[row, [index[name] for name in msg.name]] = msg.position
    return DecodedArrays(stamps, tuple(index), values)


def _decode_stamped_doubles(
    raw: RawMessages, msgtype: str, names: tuple[str, ...], typestore: Typestore | None
) -> DecodedArrays:
    """Decode ``Header header`` + ``len(names)`` float64 (AccelStamped, Vector3Stamped, WrenchStamped).

    The doubles are the last ``8 len(names)`` bytes of each message; the frame id length field is
    checked against the message length so that a wrong type is not decoded silently.
    """
    count = len(names)
    rows = stack_raw(raw)
    if rows is not None and rows.shape[0] == 0:
        return DecodedArrays(np.zeros(0, np.int64), names, np.zeros((0, count)))
    if rows is not None and _is_little_endian_cdr(rows):
        if rows.shape[1] < 16 + 8 * count:
            raise ValueError(f"{msgtype}: messages of {rows.shape[1]} bytes are too short")
        strlen = _column(rows, 12, "<u4").astype(np.int64)
        # doubles start at the 8-aligned relative offset after the frame id string
        start = 4 + (12 + strlen + 7) // 8 * 8
        if bool(np.all(start + 8 * count == rows.shape[1])):
            return DecodedArrays(_stamps_of(rows), names, _doubles(rows, int(start[0]), count))
        raise ValueError(f"{msgtype}: message length does not match the frame id length")
    store = typestore if typestore is not None else _jazzy_typestore()
    return _decode_stamped_generic(_as_list(raw), msgtype, names, store)


def _decode_stamped_generic(
    raw: list[bytes], msgtype: str, names: tuple[str, ...], store: Typestore
) -> DecodedArrays:
    """Per-message decoding of a stamped geometry type through rosbags."""
    stamps = np.empty(len(raw), np.int64)
    values = np.empty((len(raw), len(names)))
    for row, data in enumerate(raw):
        msg: Any = _deserialize(store, data, msgtype)
        stamps[row] = int(msg.header.stamp.sec) * NS_PER_S + int(msg.header.stamp.nanosec)
        body = msg.accel if msgtype == ACCEL_STAMPED else msg.wrench if msgtype == WRENCH_STAMPED else msg
        for col, name in enumerate(names):
            obj = body.vector if msgtype == VECTOR3_STAMPED else body
            for part in name.split("."):
                obj = getattr(obj, part)
            values[row, col] = obj
    return DecodedArrays(stamps, names, values)


def decode_accel_stamped(raw: RawMessages, *, typestore: Typestore | None = None) -> DecodedArrays:
    """Decode ``geometry_msgs/AccelStamped``; channels :data:`ACCEL_NAMES`."""
    return _decode_stamped_doubles(raw, ACCEL_STAMPED, ACCEL_NAMES, typestore)


def decode_vector3_stamped(raw: RawMessages, *, typestore: Typestore | None = None) -> DecodedArrays:
    """Decode ``geometry_msgs/Vector3Stamped``; channels :data:`VECTOR3_NAMES`."""
    return _decode_stamped_doubles(raw, VECTOR3_STAMPED, VECTOR3_NAMES, typestore)


def decode_wrench_stamped(raw: RawMessages, *, typestore: Typestore | None = None) -> DecodedArrays:
    """Decode ``geometry_msgs/WrenchStamped``; channels :data:`WRENCH_NAMES`."""
    return _decode_stamped_doubles(raw, WRENCH_STAMPED, WRENCH_NAMES, typestore)


def decode_clock(raw: RawMessages, *, typestore: Typestore | None = None) -> DecodedArrays:
    """Decode ``rosgraph_msgs/Clock``; stamps are the clock, the one channel ``clock`` is it in s."""
    rows = stack_raw(raw)
    if rows is not None and rows.shape[0] == 0:
        return DecodedArrays(np.zeros(0, np.int64), CLOCK_NAMES, np.zeros((0, 1)))
    if rows is not None and rows.shape[1] == 12 and _is_little_endian_cdr(rows):
        stamps = _stamps_of(rows)
    else:
        store = typestore if typestore is not None else _jazzy_typestore()
        msgs: list[Any] = [_deserialize(store, data, CLOCK) for data in _as_list(raw)]
        stamps = np.array([int(m.clock.sec) * NS_PER_S + int(m.clock.nanosec) for m in msgs], np.int64)
    return DecodedArrays(stamps, CLOCK_NAMES, (stamps / NS_PER_S).reshape(-1, 1))
