"""Tests of iso_core.sim.cdr: byte identity with rosbags' serializer, decoder round trips."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from iso_core.sim import cdr

TS = get_typestore(Stores.ROS2_JAZZY)
T: Any = TS.types

NAME_SETS = [
    [],
    ["x"],
    ["ab"],
    ["abc"],
    ["abcd"],
    ["ab", "c"],
    ["x1", "x2", "y"],
    ["abc", "de", "f", "ghij", "klmno", "p"],
    [f"xhat_{i}" for i in range(14)],
    ["base_disp_x", "floor_1_abs_acc_x", "bearing_force_4_y", "ä_unicode"],
]
FRAME_IDS = ["", "a", "ab", "abc", "abcd", "table", "base_link", "frame_with_17_chr"]
STAMPS = [0, 1, 999_999_999, 1_000_000_000, 1_500_000_000, 123_456_789_012, 2**31 * 10**9 - 1]


def header(stamp_ns: int, frame_id: str) -> Any:
    sec, nanosec = divmod(stamp_ns, 10**9)
    return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec),
                                    frame_id=frame_id)


def ref_joint_state(stamp_ns: int, names: list[str], position: np.ndarray, frame_id: str = "",
                    velocity: np.ndarray | None = None) -> bytes:
    msg = T["sensor_msgs/msg/JointState"](
        header=header(stamp_ns, frame_id), name=names, position=np.ascontiguousarray(position, float),
        velocity=np.zeros(0) if velocity is None else velocity, effort=np.zeros(0))
    return bytes(TS.serialize_cdr(msg, "sensor_msgs/msg/JointState"))


def vec3(xyz: Any) -> Any:
    return T["geometry_msgs/msg/Vector3"](x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2]))


def ref_accel(stamp_ns: int, frame_id: str, lin: Any, ang: Any) -> bytes:
    msg = T["geometry_msgs/msg/AccelStamped"](
        header=header(stamp_ns, frame_id), accel=T["geometry_msgs/msg/Accel"](linear=vec3(lin), angular=vec3(ang)))
    return bytes(TS.serialize_cdr(msg, "geometry_msgs/msg/AccelStamped"))


def ref_wrench(stamp_ns: int, frame_id: str, force: Any, torque: Any) -> bytes:
    msg = T["geometry_msgs/msg/WrenchStamped"](
        header=header(stamp_ns, frame_id), wrench=T["geometry_msgs/msg/Wrench"](force=vec3(force), torque=vec3(torque)))
    return bytes(TS.serialize_cdr(msg, "geometry_msgs/msg/WrenchStamped"))


def ref_vector3(stamp_ns: int, frame_id: str, xyz: Any) -> bytes:
    msg = T["geometry_msgs/msg/Vector3Stamped"](header=header(stamp_ns, frame_id), vector=vec3(xyz))
    return bytes(TS.serialize_cdr(msg, "geometry_msgs/msg/Vector3Stamped"))


# ------------------------------------------------------------------------------------------------
# encoders: byte identity
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("names", NAME_SETS, ids=lambda n: f"{len(n)}names-{sum(map(len, n))}chars")
@pytest.mark.parametrize("frame_id", FRAME_IDS)
def test_joint_state_byte_identical(names: list[str], frame_id: str) -> None:
    rng = np.random.default_rng(len(names) * 31 + len(frame_id))
    encode = cdr.JointStateEncoder(names, frame_id)
    for stamp in STAMPS:
        position = rng.normal(size=len(names))
        assert encode(stamp, position) == ref_joint_state(stamp, names, position, frame_id)
        assert encode(stamp, list(position)) == ref_joint_state(stamp, names, position, frame_id)


def test_joint_state_accepts_non_contiguous_and_integer_values() -> None:
    matrix = np.arange(12.0).reshape(3, 4)
    encode = cdr.JointStateEncoder(["a", "b", "c"])
    assert encode(5, matrix[:, 1]) == ref_joint_state(5, ["a", "b", "c"], matrix[:, 1])
    assert encode(5, [1, 2, 3]) == ref_joint_state(5, ["a", "b", "c"], np.array([1.0, 2.0, 3.0]))
    assert encode(np.int64(7), matrix[0, :3]) == ref_joint_state(7, ["a", "b", "c"], matrix[0, :3])


def test_joint_state_bad_input() -> None:
    encode = cdr.JointStateEncoder(["a", "b"])
    with pytest.raises(ValueError, match="expected \\(2,\\)"):
        encode(0, [1.0])
    with pytest.raises(ValueError, match="expected \\(2,\\)"):
        encode(0, np.zeros((2, 1)))
    with pytest.raises(TypeError, match="not a string"):
        cdr.JointStateEncoder("ab")
    with pytest.raises(ValueError, match="NUL"):
        cdr.JointStateEncoder(["a\x00b"])
    with pytest.raises(ValueError, match="int32"):
        encode(2**31 * 10**9, [0.0, 0.0])


@pytest.mark.parametrize("frame_id", FRAME_IDS)
def test_geometry_byte_identical(frame_id: str) -> None:
    rng = np.random.default_rng(len(frame_id))
    accel = cdr.AccelStampedEncoder(frame_id)
    wrench = cdr.WrenchStampedEncoder(frame_id)
    vector = cdr.Vector3StampedEncoder(frame_id)
    for stamp in STAMPS:
        a, b = rng.normal(size=3), rng.normal(size=3)
        assert accel(stamp, a, b) == ref_accel(stamp, frame_id, a, b)
        assert cdr.encode_accel_stamped(stamp, frame_id, tuple(a), list(b)) == ref_accel(stamp, frame_id, a, b)
        assert wrench(stamp, a, b) == ref_wrench(stamp, frame_id, a, b)
        assert cdr.encode_wrench_stamped(stamp, frame_id, a, b) == ref_wrench(stamp, frame_id, a, b)
        assert vector(stamp, a) == ref_vector3(stamp, frame_id, a)
        assert cdr.encode_vector3_stamped(stamp, frame_id, a) == ref_vector3(stamp, frame_id, a)


def test_geometry_bad_input() -> None:
    with pytest.raises(ValueError, match="linear must have 3"):
        cdr.encode_accel_stamped(0, "", (1.0, 2.0), (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="vector must have 3"):
        cdr.encode_vector3_stamped(0, "", (1.0, 2.0, 3.0, 4.0))


@pytest.mark.parametrize("stamp", STAMPS)
def test_clock_byte_identical(stamp: int) -> None:
    sec, nanosec = divmod(stamp, 10**9)
    msg = T["rosgraph_msgs/msg/Clock"](clock=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec))
    assert cdr.encode_clock(stamp) == bytes(TS.serialize_cdr(msg, "rosgraph_msgs/msg/Clock"))


def test_split_stamp() -> None:
    assert cdr.split_stamp(1_500_000_001) == (1, 500_000_001)
    assert cdr.split_stamp(-1) == (-1, 999_999_999)
    with pytest.raises(ValueError, match="int32"):
        cdr.split_stamp(-(2**31) * 10**9 - 1)


def test_diagnostics_round_trip() -> None:
    statuses: list[cdr.DiagnosticStatus | dict[str, Any]] = [
        cdr.DiagnosticStatus(level=2, name="isolab/plant", message="aborted", hardware_id="sim",
                             values={"stroke_hits": "3", "state": "aborted"}),
        {"level": 0, "name": "odd", "message": "", "hardware_id": "h", "values": {}},
    ]
    raw = cdr.encode_diagnostic_array(1_250_000_000, statuses, frame_id="f")
    msg: Any = TS.deserialize_cdr(raw, "diagnostic_msgs/msg/DiagnosticArray")
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id) == (1, 250_000_000, "f")
    assert [s.level for s in msg.status] == [2, 0]
    assert bytes(TS.serialize_cdr(msg, "diagnostic_msgs/msg/DiagnosticArray")) == raw
    (record,) = cdr.decode_diagnostic_arrays([raw])
    assert record.stamp_ns == 1_250_000_000 and record.frame_id == "f"
    assert record.statuses[0] == statuses[0]
    assert record.statuses[1] == cdr.DiagnosticStatus(level=0, name="odd", hardware_id="h")


def test_diagnostic_status_checks() -> None:
    with pytest.raises(ValueError, match=r"level must be 0\.\.3"):
        cdr.DiagnosticStatus(level=4, name="x")
    with pytest.raises(ValueError, match="bad diagnostic status"):
        cdr.DiagnosticStatus.coerce({"level": 0, "name": "x", "colour": "red"})
    with pytest.raises(TypeError):
        cdr.DiagnosticStatus.coerce(3)  # type: ignore[arg-type]


# ------------------------------------------------------------------------------------------------
# decoders
# ------------------------------------------------------------------------------------------------


def special_values(rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    """Random values with NaN, infinities, -0.0 and subnormals, to check bit exactness."""
    values = rng.normal(size=shape)
    flat = values.reshape(-1)
    specials = [np.nan, np.inf, -np.inf, -0.0, 5e-324]
    flat[: min(len(specials), flat.size)] = specials[: flat.size]
    return values


def bits(values: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(values).view(np.uint64)


@pytest.mark.parametrize("names", NAME_SETS[1:], ids=lambda n: f"{len(n)}names")
@pytest.mark.parametrize("frame_id", ["", "abc", "table"])
def test_joint_state_decode_round_trip(names: list[str], frame_id: str) -> None:
    rng = np.random.default_rng(3)
    stamps = np.array([0, 500_000, 1_000_000_000, 1_999_999_999, 2**40], np.int64)
    values = special_values(rng, (stamps.size, len(names)))
    encode = cdr.JointStateEncoder(names, frame_id)
    raw = [encode(int(s), v) for s, v in zip(stamps, values, strict=True)]
    for source in (raw, cdr.stack_raw(raw)):
        assert source is not None
        decoded = cdr.decode_joint_state_positions(source)
        assert decoded.names == tuple(names)
        assert np.array_equal(decoded.stamps_ns, stamps)
        assert decoded.values.dtype == np.float64 and decoded.values.shape == values.shape
        assert np.array_equal(bits(decoded.values), bits(values))


def test_joint_state_decode_generic_paths() -> None:
    # different names (and lengths) across messages: union of names, NaN where absent
    first = cdr.JointStateEncoder(["a", "b"])(1, [1.0, 2.0])
    second = cdr.JointStateEncoder(["b", "c"])(2, [3.0, 4.0])
    third = cdr.JointStateEncoder(["b", "a"])(3, [5.0, 6.0])  # same length as first, other order
    decoded = cdr.decode_joint_state_positions([first, second, third])
    assert decoded.names == ("a", "b", "c")
    assert np.array_equal(decoded.stamps_ns, [1, 2, 3])
    assert np.array_equal(decoded.values, [[1, 2, np.nan], [np.nan, 3, 4], [6, 5, np.nan]], equal_nan=True)
    decoded = cdr.decode_joint_state_positions([first, third])  # equal lengths, names differ
    assert np.array_equal(decoded.values, [[1, 2], [6, 5]])


def test_joint_state_decode_foreign_messages() -> None:
    # velocity filled (rclpy robot_state style) and big-endian CDR both decode correctly
    names = ["j1", "j2", "j3"]
    raw = [ref_joint_state(k, names, np.array([k, 2.0 * k, 3.0]), "base", velocity=np.ones(3)) for k in range(4)]
    decoded = cdr.decode_joint_state_positions(raw)
    assert np.array_equal(decoded.values[:, 1], [0.0, 2.0, 4.0, 6.0])
    msg = T["sensor_msgs/msg/JointState"](header=header(7, ""), name=names, position=np.array([1.0, 2.0, 3.0]),
                                          velocity=np.zeros(0), effort=np.zeros(0))
    big = bytes(TS.serialize_cdr(msg, "sensor_msgs/msg/JointState", little_endian=False))
    decoded = cdr.decode_joint_state_positions([big, big])
    assert np.array_equal(decoded.values, [[1, 2, 3], [1, 2, 3]]) and list(decoded.stamps_ns) == [7, 7]


def test_decode_empty() -> None:
    decoded = cdr.decode_joint_state_positions([])
    assert decoded.values.shape == (0, 0) and decoded.stamps_ns.dtype == np.int64
    assert cdr.decode_accel_stamped([]).values.shape == (0, 6)
    assert cdr.decode_clock([]).values.shape == (0, 1)


@pytest.mark.parametrize(
    ("encoder", "decoder", "names"),
    [
        (cdr.AccelStampedEncoder, cdr.decode_accel_stamped, cdr.ACCEL_NAMES),
        (cdr.WrenchStampedEncoder, cdr.decode_wrench_stamped, cdr.WRENCH_NAMES),
        (cdr.Vector3StampedEncoder, cdr.decode_vector3_stamped, cdr.VECTOR3_NAMES),
    ],
)
def test_geometry_decode_round_trip(encoder: Any, decoder: Any, names: tuple[str, ...]) -> None:
    rng = np.random.default_rng(5)
    stamps = np.arange(6, dtype=np.int64) * 500_000 + 3 * 10**9
    values = special_values(rng, (stamps.size, len(names)))

    def encode(frame_id: str, stamp: int, row: np.ndarray) -> bytes:
        parts = (row,) if len(names) == 3 else (row[:3], row[3:])
        return encoder(frame_id)(stamp, *parts)

    for frame_ids in (["table"] * 6, ["", "a", "abcdefgh", "table", "x", "base_link_long"]):
        raw = [encode(f, int(s), v) for f, s, v in zip(frame_ids, stamps, values, strict=True)]
        decoded = decoder(raw)
        assert decoded.names == names
        assert np.array_equal(decoded.stamps_ns, stamps)
        assert np.array_equal(bits(decoded.values), bits(values))


def test_geometry_decode_rejects_wrong_type() -> None:
    raw = [cdr.encode_vector3_stamped(0, "table", (1.0, 2.0, 3.0))] * 2
    with pytest.raises(ValueError, match="too short"):
        cdr.decode_accel_stamped(raw)
    raw = [cdr.encode_accel_stamped(0, "table", (1.0, 2.0, 3.0), (4.0, 5.0, 6.0))] * 2
    with pytest.raises(ValueError, match="does not match"):
        cdr.decode_vector3_stamped(raw)
    with pytest.raises(ValueError, match="not a valid"):  # differing lengths: rosbags path
        cdr.decode_wrench_stamped([raw[0], raw[0][:-9]])


def test_clock_decode_round_trip() -> None:
    stamps = np.array([0, 500_000, 10**9, 180 * 10**9 + 1], np.int64)
    decoded = cdr.decode_clock([cdr.encode_clock(int(s)) for s in stamps])
    assert decoded.names == ("clock",)
    assert np.array_equal(decoded.stamps_ns, stamps)
    assert np.array_equal(decoded.values[:, 0], stamps / 1e9)


def test_stack_raw() -> None:
    assert cdr.stack_raw([b"ab", b"cd"]).tolist() == [[97, 98], [99, 100]]  # type: ignore[union-attr]
    assert cdr.stack_raw([b"ab", b"c"]) is None
    with pytest.raises(ValueError, match="2-D uint8"):
        cdr.stack_raw(np.zeros(3))
