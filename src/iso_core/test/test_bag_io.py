"""Tests of BagWriter (iso_core.sim.bag_writer) and read_bag (iso_core.analysis.bag_reader)."""

from __future__ import annotations

import shutil
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from ruamel.yaml import YAML

from iso_core.analysis.bag_reader import BagError, read_bag, resolve_bag_dir
from iso_core.sim import cdr
from iso_core.sim._bench_bag import bench_bag_io
from iso_core.sim.bag_writer import BagWriter
from iso_core.topics import LOOP_TOPICS, TOPICS

TS = get_typestore(Stores.ROS2_JAZZY)
DT_NS = 500_000
JOINT_TOPICS = {
    "/table/sensors": ["ax", "ay"],
    "/plant/sensors": ["y0", "y1x", "y22", "sensor_333"],  # odd name lengths: padding paths
    "/plant/truth": [f"truth_{'z' * i}" for i in range(9)],
    "/actuators/command": ["x1", "x2", "y"],
    "/controller/command_computed": ["x1", "x2", "y"],
    "/estimator/state": [f"xhat_{i}" for i in range(12)],
}
WIDTH = max(len(names) for names in JOINT_TOPICS.values())


@dataclass
class Recorded:
    """What a test bag holds."""

    path: Path
    steps: int
    values: np.ndarray  # (steps, WIDTH): the source of every channel
    diag_steps: list[int]


def write_steps(bag: BagWriter, values: np.ndarray, *, start: int = 0, diag_every: int = 0,
                fail_at: int | None = None) -> list[int]:
    """Register all loop topics and write one message per topic per step; return diagnostic steps."""
    clock = bag.add_clock("/clock")
    accel = bag.add_accel("/table/acceleration", "table")
    drive = bag.add_vector3("/table/drive", "table")
    wrench = bag.add_wrench("/plant/base_reaction", "table")
    joints = [(bag.add_joint_state(name, names), len(names)) for name, names in JOINT_TOPICS.items()]
    diag_steps = []
    for k in range(start, values.shape[0]):
        if k == fail_at:
            raise RuntimeError("engine failed")
        stamp, row = k * DT_NS, values[k]
        clock(stamp)
        accel(stamp, row[0:3], row[3:6])
        drive(stamp, row[6:9])
        wrench(stamp, (row[1], row[2], row[3]), (row[4], row[5], row[6]))
        for write, n in joints:
            write(stamp, row[:n])
        if diag_every and k % diag_every == 0:
            bag.write_diagnostics(stamp, [{"level": k % 4, "name": "isolab/plant", "message": f"step {k}",
                                           "hardware_id": "sim", "values": {"k": str(k)}}])
            diag_steps.append(k)
    return diag_steps


def make_values(steps: int, seed: int = 0) -> np.ndarray:
    values = np.random.default_rng(seed).normal(size=(steps, WIDTH))
    values[0, :4] = [np.nan, np.inf, -0.0, 5e-324]  # bit exactness
    return values


def record(path: Path, steps: int, *, compression: Any = "zstd", diag_every: int = 100) -> Recorded:
    values = make_values(steps)
    with BagWriter(path, compression=compression) as bag:
        diag_steps = write_steps(bag, values, diag_every=diag_every)
    return Recorded(path, steps, values, diag_steps)


@pytest.fixture(scope="module")
def small_bag(tmp_path_factory: pytest.TempPathFactory) -> Recorded:
    return record(tmp_path_factory.mktemp("small") / "bag", 300)


@pytest.fixture(scope="module")
def big_bag(tmp_path_factory: pytest.TempPathFactory) -> Recorded:
    """Several MCAP chunks (rosbags closes a chunk at 1 MiB uncompressed)."""
    return record(tmp_path_factory.mktemp("big") / "bag", 9000, diag_every=1000)


def expected(rec: Recorded, topic: str) -> np.ndarray:
    v = rec.values
    if topic == "/table/acceleration":
        return v[:, 0:6]
    if topic == "/table/drive":
        return v[:, 6:9]
    if topic == "/plant/base_reaction":
        return v[:, 1:7]
    if topic == "/clock":
        return (np.arange(rec.steps) * DT_NS / 1e9).reshape(-1, 1)
    return v[:, : len(JOINT_TOPICS[topic])]


def bits(values: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(values).view(np.uint64)


def mcap_file(bag_dir: Path) -> Path:
    (file,) = bag_dir.glob("*.mcap")
    return file


def copy_bag(rec: Recorded, dst: Path) -> Path:
    shutil.copytree(rec.path, dst)
    return dst


# ------------------------------------------------------------------------------------------------
# writer -> rosbags
# ------------------------------------------------------------------------------------------------


def test_anyreader_round_trip(small_bag: Recorded) -> None:
    with AnyReader([small_bag.path], default_typestore=TS) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts == {**{t: small_bag.steps for t in LOOP_TOPICS}, "/diagnostics": len(small_bag.diag_steps)}
        for conn in reader.connections:
            assert conn.msgtype == TOPICS[conn.topic].msgtype
        rows: dict[str, list[Any]] = {}
        for conn, log_time, raw in reader.messages():
            msg: Any = reader.deserialize(raw, conn.msgtype)
            stamp = msg.clock if conn.topic == "/clock" else msg.header.stamp
            assert stamp.sec * 10**9 + stamp.nanosec == log_time
            rows.setdefault(conn.topic, []).append(msg)
    for topic, names in JOINT_TOPICS.items():
        msgs = rows[topic]
        assert [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in msgs] == [
            k * DT_NS for k in range(small_bag.steps)]
        assert all(list(m.name) == names for m in msgs)
        assert np.array_equal(bits(np.array([m.position for m in msgs])), bits(expected(small_bag, topic)))
        assert all(len(m.velocity) == 0 and len(m.effort) == 0 for m in msgs)
    accel = np.array([[m.accel.linear.x, m.accel.linear.y, m.accel.linear.z, m.accel.angular.x,
                       m.accel.angular.y, m.accel.angular.z] for m in rows["/table/acceleration"]])
    assert np.array_equal(bits(accel), bits(expected(small_bag, "/table/acceleration")))
    assert {m.header.frame_id for m in rows["/table/acceleration"]} == {"table"}
    diag = rows["/diagnostics"]
    assert [m.status[0].message for m in diag] == [f"step {k}" for k in small_bag.diag_steps]


def test_metadata_yaml(small_bag: Recorded) -> None:
    info = YAML(typ="safe").load((small_bag.path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["compression_mode"] == "" and info["relative_file_paths"] == ["bag.mcap"]
    assert info["message_count"] == small_bag.steps * len(LOOP_TOPICS) + len(small_bag.diag_steps)
    assert info["starting_time"]["nanoseconds_since_epoch"] == 0
    assert info["duration"]["nanoseconds"] == (small_bag.steps - 1) * DT_NS
    for item in info["topics_with_message_count"]:
        meta = item["topic_metadata"]
        (qos,) = meta["offered_qos_profiles"]
        assert qos["reliability"] == "reliable" and qos["durability"] == "volatile"
        assert meta["type_description_hash"].startswith("RIHS01_")
        assert meta["type"] == TOPICS[meta["name"]].msgtype


def chunk_compressions(path: Path) -> list[str]:
    """Compression field of every top-level Chunk record of an MCAP file."""
    data = path.read_bytes()
    pos, found = 8, []
    while pos < len(data) - 9:
        op, size = struct.unpack_from("<BQ", data, pos)
        if op == 0x06:
            (length,) = struct.unpack_from("<I", data, pos + 9 + 28)
            found.append(data[pos + 9 + 32 : pos + 9 + 32 + length].decode())
        if op == 0x0F:
            break
        pos += 9 + size
    return found


@pytest.mark.parametrize(("compression", "field"), [("zstd", "zstd"), ("lz4", "lz4"), ("none", "")])
def test_chunk_compression(tmp_path: Path, compression: str, field: str) -> None:
    rec = record(tmp_path / "bag", 200, compression=compression)
    assert set(chunk_compressions(mcap_file(rec.path))) == {field}
    with AnyReader([rec.path], default_typestore=TS) as reader:
        assert sum(1 for _ in reader.messages()) == 200 * len(LOOP_TOPICS) + len(rec.diag_steps)
    data = read_bag(rec.path)
    assert np.array_equal(bits(data.topics["/plant/truth"].values), bits(expected(rec, "/plant/truth")))


def test_exception_inside_with_leaves_readable_bag(tmp_path: Path) -> None:
    values = make_values(500)
    with pytest.raises(RuntimeError, match="engine failed"), BagWriter(tmp_path / "bag") as bag:
        write_steps(bag, values, fail_at=123)
    assert (tmp_path / "bag" / "metadata.yaml").is_file()
    with AnyReader([tmp_path / "bag"], default_typestore=TS) as reader:
        assert {c.topic: c.msgcount for c in reader.connections if c.topic != "/diagnostics"} == {
            t: 123 for t in LOOP_TOPICS}
    data = read_bag(tmp_path / "bag")
    assert data.complete
    assert np.array_equal(bits(data.topics["/estimator/state"].values), bits(values[:123, :12]))


def test_refuses_to_overwrite(tmp_path: Path) -> None:
    (tmp_path / "bag").mkdir()
    with pytest.raises(FileExistsError, match="refusing to overwrite") as info:
        BagWriter(tmp_path / "bag")
    assert "\n" not in str(info.value) and str(tmp_path / "bag") in str(info.value)
    writer = BagWriter(tmp_path / "later")
    (tmp_path / "later").mkdir()  # appeared between construction and open
    with pytest.raises(FileExistsError):
        writer.open()


def test_writer_checks(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="compression"):
        BagWriter(tmp_path / "x", compression="gzip")  # type: ignore[arg-type]
    writer = BagWriter(tmp_path / "bag")
    with pytest.raises(RuntimeError, match="not open"):
        writer.add_clock()
    with writer as bag:
        with pytest.raises(KeyError, match="unknown topic '/plant/truht'"):
            bag.add_joint_state("/plant/truht", ["a"])
        with pytest.raises(ValueError, match="has type sensor_msgs/msg/JointState"):
            bag.add_vector3("/plant/truth")
        truth = bag.add_joint_state("/plant/truth", ["a", "b"])
        with pytest.raises(ValueError, match="registered already"):
            bag.add_joint_state("/plant/truth", ["a", "b"])
        with pytest.raises(ValueError, match="expected \\(2,\\)"):
            truth(0, [1.0])
        with pytest.raises(ValueError, match="negative"):
            truth(-1, [1.0, 2.0])
        truth(0, [1.0, 2.0])
        assert bag.message_count == 1 and bag.topics == ("/diagnostics", "/plant/truth")
    assert not writer.is_open
    writer.close()  # idempotent
    with pytest.raises(RuntimeError, match="closed"):
        writer.write_diagnostics(0, [])
    assert read_bag(tmp_path / "bag").channel("/plant/truth", "b").tolist() == [2.0]


# ------------------------------------------------------------------------------------------------
# writer -> read_bag
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("which", ["small_bag", "big_bag"])
def test_read_bag_round_trip(which: str, request: pytest.FixtureRequest) -> None:
    rec: Recorded = request.getfixturevalue(which)
    data = read_bag(rec.path)
    assert data.complete and data.problem == "" and data.skipped == ()
    assert set(data.topics) == {*LOOP_TOPICS, "/diagnostics"}
    stamps = np.arange(rec.steps, dtype=np.int64) * DT_NS
    for topic in LOOP_TOPICS:
        td = data.topics[topic]
        assert td.msgtype == TOPICS[topic].msgtype
        assert td.stamps_ns.dtype == np.int64 and np.array_equal(td.stamps_ns, stamps)
        assert np.array_equal(td.log_times_ns, stamps)
        assert td.values.dtype == np.float64
        assert np.array_equal(bits(td.values), bits(expected(rec, topic))), topic
    assert data.topics["/plant/sensors"].names == tuple(JOINT_TOPICS["/plant/sensors"])
    assert data.topics["/table/acceleration"].names == cdr.ACCEL_NAMES
    assert data.topics["/plant/base_reaction"].names == cdr.WRENCH_NAMES
    assert data.topics["/table/drive"].names == cdr.VECTOR3_NAMES
    assert data.topics["/clock"].names == ("clock",)
    assert [d.stamp_ns for d in data.diagnostics] == [k * DT_NS for k in rec.diag_steps]
    assert data.diagnostics[1].statuses[0].values == {"k": str(rec.diag_steps[1])}
    assert np.array_equal(data.time("/clock"), stamps / 1e9)
    assert np.array_equal(bits(data.channel("/estimator/state", "xhat_3")), bits(rec.values[:, 3]))
    assert np.array_equal(bits(data.channel("/table/acceleration", "angular.x")), bits(rec.values[:, 3]))


def test_read_bag_topic_selection_and_run_dir(small_bag: Recorded, tmp_path: Path) -> None:
    run = tmp_path / "run"
    run.mkdir()
    (run / "run.json").write_text("{}")
    copy_bag(small_bag, run / "bag")
    assert resolve_bag_dir(run) == run / "bag"
    data = read_bag(run, topics=["/plant/truth", "/clock"])
    assert set(data.topics) == {"/plant/truth", "/clock"}
    assert np.array_equal(bits(data.topics["/plant/truth"].values), bits(expected(small_bag, "/plant/truth")))


def test_lookup_errors(small_bag: Recorded) -> None:
    data = read_bag(small_bag.path, topics=["/plant/truth"])
    with pytest.raises(BagError, match="no topic /clock"):
        data.time("/clock")
    with pytest.raises(BagError, match=r"no channel 'nope'.*truth_z"):
        data.channel("/plant/truth", "nope")


# ------------------------------------------------------------------------------------------------
# damaged and foreign bags
# ------------------------------------------------------------------------------------------------


def test_missing_directory_and_metadata(tmp_path: Path, small_bag: Recorded) -> None:
    with pytest.raises(BagError, match="no such bag or run directory"):
        read_bag(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match=r"metadata\.yaml: missing"):
        read_bag(tmp_path / "empty")
    bag = copy_bag(small_bag, tmp_path / "nometa")
    (bag / "metadata.yaml").unlink()
    with pytest.raises(BagError, match="allow_truncated=True reads the MCAP file"):
        read_bag(bag)
    data = read_bag(bag, allow_truncated=True)
    assert not data.complete and "metadata.yaml missing" in data.problem
    assert np.array_equal(bits(data.topics["/plant/truth"].values), bits(expected(small_bag, "/plant/truth")))


@pytest.mark.parametrize("cut", ["footer", "index", "half", "first_chunk"])
def test_truncated_bag(big_bag: Recorded, tmp_path: Path, cut: str) -> None:
    bag = copy_bag(big_bag, tmp_path / "bag")
    file = mcap_file(bag)
    data = file.read_bytes()
    chunks = [m for m in _chunk_offsets(data)]
    assert len(chunks) >= 3
    keep = {"footer": len(data) - 20,
            "index": chunks[-1][1] + 30,  # just after the last chunk, inside its message index
            "half": len(data) // 2,
            "first_chunk": chunks[0][0] + (chunks[0][1] - chunks[0][0]) // 2}[cut]
    file.write_bytes(data[:keep])
    with pytest.raises(BagError, match="truncated or corrupt") as info:
        read_bag(bag)
    assert str(file) in str(info.value) and "\n" not in str(info.value)
    with pytest.raises(AnyReaderError):  # rosbags itself rejects an MCAP file without footer
        AnyReader([bag], default_typestore=TS).open()
    part = read_bag(bag, allow_truncated=True)
    assert not part.complete and "cut" in part.problem
    lengths = {topic: len(part.topics[topic]) for topic in LOOP_TOPICS}
    if cut in ("footer", "index"):
        assert lengths == {topic: big_bag.steps for topic in LOOP_TOPICS}
    else:
        assert 0 < min(lengths.values()) <= max(lengths.values()) < big_bag.steps
    for topic, n in lengths.items():  # the recovered prefix is exact
        assert np.array_equal(bits(part.topics[topic].values), bits(expected(big_bag, topic)[:n]))
        assert np.array_equal(part.topics[topic].stamps_ns, np.arange(n) * DT_NS)


def _chunk_offsets(data: bytes) -> list[tuple[int, int]]:
    """(start, end) of every top-level Chunk record."""
    pos, found = 8, []
    while pos < len(data) - 9:
        op, size = struct.unpack_from("<BQ", data, pos)
        if op == 0x06:
            found.append((pos, pos + 9 + size))
        if op == 0x0F:
            break
        pos += 9 + size
    return found


@pytest.mark.parametrize("damage", ["zstd_magic", "compression_name", "record_length"])
def test_corrupt_chunk(big_bag: Recorded, tmp_path: Path, damage: str) -> None:
    bag = copy_bag(big_bag, tmp_path / "bag")
    file = mcap_file(bag)
    data = bytearray(file.read_bytes())
    start, _end = _chunk_offsets(bytes(data))[1]
    if damage == "zstd_magic":  # first bytes of the compressed payload (after the chunk header)
        data[start + 53 : start + 57] = bytes(4)
    elif damage == "compression_name":
        data[start + 9 + 32 : start + 9 + 36] = b"zstx"
    else:  # the uncompressed size field
        data[start + 9 + 16 : start + 9 + 24] = struct.pack("<Q", 12345)
    file.write_bytes(bytes(data))
    with pytest.raises(BagError, match=r"truncated or corrupt.*Chunk record at byte"):
        read_bag(bag)
    part = read_bag(bag, allow_truncated=True)
    assert not part.complete and f"Chunk record at byte {start}" in part.problem
    n = len(part.topics["/plant/truth"])
    assert 0 < n < big_bag.steps
    assert np.array_equal(bits(part.topics["/plant/truth"].values), bits(expected(big_bag, "/plant/truth")[:n]))


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
def test_payload_bit_flip_detected(tmp_path: Path, compression: str) -> None:
    """Chunks are frames with content checksum, so even one flipped payload bit is caught."""
    rec = record(tmp_path / "bag", 200, compression=compression)
    file = mcap_file(rec.path)
    data = bytearray(file.read_bytes())
    start, end = _chunk_offsets(bytes(data))[0]
    data[(start + end) // 2] ^= 0x10
    file.write_bytes(bytes(data))
    with pytest.raises(BagError, match=r"Chunk record at byte \d+: (zstd|lz4) data corrupt"):
        read_bag(rec.path)


def test_metadata_count_mismatch(small_bag: Recorded, tmp_path: Path) -> None:
    bag = copy_bag(small_bag, tmp_path / "bag")
    meta = bag / "metadata.yaml"
    meta.write_text(meta.read_text().replace(f"message_count: {small_bag.steps}\n",
                                             f"message_count: {small_bag.steps + 5}\n", 1))
    with pytest.raises(BagError, match="corrupt: message counts differ"):
        read_bag(bag)
    assert not read_bag(bag, allow_truncated=True).complete


def write_foreign(path: Path, storage: StoragePlugin) -> None:
    """A bag of someone else's robot: /chatter (String) and /joint_states (JointState with velocity)."""
    T: Any = TS.types
    with Writer(path, version=9, storage_plugin=storage) as writer:
        chatter = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=TS)
        joints = writer.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=TS)
        for k in range(5):
            writer.write(chatter, k, TS.serialize_cdr(T["std_msgs/msg/String"](data=f"hello {k}"),
                                                      "std_msgs/msg/String"))
            msg = T["sensor_msgs/msg/JointState"](
                header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=k, nanosec=0),
                                                frame_id=""),
                name=["j1", "j2"], position=np.array([k, -k], float), velocity=np.ones(2), effort=np.zeros(0))
            writer.write(joints, k, TS.serialize_cdr(msg, "sensor_msgs/msg/JointState"))


@pytest.mark.parametrize("storage", [StoragePlugin.MCAP, StoragePlugin.SQLITE3])
def test_foreign_bag(tmp_path: Path, storage: StoragePlugin) -> None:
    write_foreign(tmp_path / "bag", storage)
    with pytest.raises(BagError, match="missing topics /plant/truth, /clock; it has") as info:
        read_bag(tmp_path / "bag", topics=["/plant/truth", "/clock", "/chatter"])
    assert "/chatter" in str(info.value).split("it has")[1]
    data = read_bag(tmp_path / "bag")
    assert [m.data for m in data.topics["/chatter"].messages] == [f"hello {k}" for k in range(5)]
    joints = data.topics["/joint_states"]
    assert joints.names == ("j1", "j2")
    assert np.array_equal(joints.values, [[k, -k] for k in range(5)])
    assert np.array_equal(joints.stamps_ns, np.arange(5) * 10**9)


def test_channel_names_change_across_chunks(tmp_path: Path) -> None:
    """A foreign JointState topic whose names change: columns are the union, NaN where absent."""
    T: Any = TS.types
    first, second = [f"c{i}" for i in range(20000)], [f"c{i}" for i in range(5000, 25000)]
    with Writer(tmp_path / "bag", version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=TS)
        for k in range(8):
            names = first if k < 4 else second
            msg = T["sensor_msgs/msg/JointState"](
                header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=k, nanosec=0),
                                                frame_id=""),
                name=names, position=np.full(len(names), float(k)), velocity=np.zeros(0), effort=np.zeros(0))
            writer.write(conn, k * 10**9, TS.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
    assert len(chunk_compressions(mcap_file(tmp_path / "bag"))) >= 2
    data = read_bag(tmp_path / "bag").topics["/joint_states"]
    assert data.names == tuple(f"c{i}" for i in range(25000))
    assert data.values.shape == (8, 25000)
    assert np.array_equal(data.values[:, 0], [0, 1, 2, 3, np.nan, np.nan, np.nan, np.nan], equal_nan=True)
    assert np.array_equal(data.values[:, 24999], [np.nan] * 4 + [4, 5, 6, 7], equal_nan=True)
    assert np.array_equal(data.values[:, 10000], np.arange(8.0))


def test_not_an_mcap_file(small_bag: Recorded, tmp_path: Path) -> None:
    bag = copy_bag(small_bag, tmp_path / "bag")
    mcap_file(bag).write_bytes(b"this is not a bag at all")
    with pytest.raises(BagError, match="not an MCAP file"):
        read_bag(bag, allow_truncated=True)


# ------------------------------------------------------------------------------------------------
# benchmark (figures only, never timings asserted)
# ------------------------------------------------------------------------------------------------


def test_bench_bag_io_figures(tmp_path: Path) -> None:
    figures = bench_bag_io(n_steps=50, directory=tmp_path)
    assert figures["messages"] == 50 * len(LOOP_TOPICS) + 1
    for key in ("write_us_per_msg", "encode_us_per_msg", "bytes_per_msg", "read_s", "messages_per_s"):
        assert figures[key] > 0
    assert list(tmp_path.iterdir()) == []


def test_raw_writer_stores_serialised_messages_unchanged(tmp_path: Path) -> None:
    """What the ROS recorder writes: received CDR bytes, log time = header stamp, type from the topic table."""
    typed, raw = tmp_path / "typed", tmp_path / "raw"
    with BagWriter(typed) as bag:
        clock = bag.add_clock()
        for k in (1, 2, 3):
            clock(k * 500_000)
    with BagWriter(raw) as bag:
        write = bag.raw_writer("/clock")
        for k in (1, 2, 3):
            write(k * 500_000, cdr.encode_clock(k * 500_000))
        assert callable(bag.raw_writer("/clock"))  # a second raw writer reuses the registration
        with pytest.raises(ValueError, match="registered already"):
            bag.add_clock()

    def messages(path: Path) -> list[tuple[str, int, bytes]]:
        with AnyReader([path]) as reader:
            return [(c.msgtype, t, bytes(d)) for c, t, d in reader.messages()]

    assert messages(raw) == messages(typed) and len(messages(raw)) == 3
