"""rosbag2 writer for the in-process engine: MCAP storage, metadata version 9, chunk compression.

A thin wrapper around :class:`rosbags.rosbag2.Writer` that

* takes topic names and types from :mod:`iso_core.topics` (a typo or a wrong type is an error),
* records the RELIABLE offered QoS profile the ROS nodes publish with (the same YAML rosbag2 writes),
* hands out one pre-built writer function per topic that encodes with the fast encoders of
  :mod:`iso_core.sim.cdr` and writes with log time = header stamp,
* always finalises the bag (summary, index, ``metadata.yaml``), also when the ``with`` block
  raises, so every message written so far stays readable.

Compression is MCAP chunk compression (rosbags ``CompressionMode.STORAGE``): the MCAP file stays a
plain ``.mcap`` whose chunks (about 1 MiB of records each) are zstd (or lz4) frames with content
checksum, readable by any MCAP tool, and ``metadata.yaml`` lists no file/message compression, as
rosbag2 does for the MCAP plugin's own chunk compression.

Examples
--------
>>> with BagWriter(run_dir / "bag") as bag:                      # doctest: +SKIP
...     clock = bag.add_clock("/clock")
...     truth = bag.add_joint_state("/plant/truth", ["base_x", "base_y"])
...     for k in range(n):
...         clock(k * dt_ns)
...         truth(k * dt_ns, x[k])
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any, Literal

from iso_core.sim import cdr
from iso_core.topics import topic

if sys.version_info >= (3, 14):  # pragma: no cover
    from compression import zstd
else:
    from backports import zstd

if TYPE_CHECKING:
    from rosbags.interfaces import Connection, Qos
    from rosbags.rosbag2 import Writer
    from rosbags.typesys.store import Typestore

__all__ = [
    "COMPRESSIONS",
    "DIAGNOSTICS_TOPIC",
    "BagWriter",
    "Compression",
    "reliable_qos",
]

Compression = Literal["zstd", "lz4", "none"]
COMPRESSIONS: tuple[str, ...] = ("zstd", "lz4", "none")
DIAGNOSTICS_TOPIC = "/diagnostics"

_DURATION_INFINITE = (9223372036, 854775807)
"""RMW_DURATION_INFINITE as rosbag2 writes it into metadata.yaml (sec, nsec)."""


def reliable_qos() -> Qos:
    """The offered QoS profile of the loop publishers as rosbag2 (Jazzy) records it.

    RELIABLE, VOLATILE, liveliness AUTOMATIC, infinite deadline/lifespan/lease; history and depth
    are not part of DDS discovery, so rosbag2 records them as ``unknown`` / ``0``.
    """
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    infinite = QosTime(*_DURATION_INFINITE)
    return Qos(
        history=QosHistory.UNKNOWN,
        depth=0,
        reliability=QosReliability.RELIABLE,
        durability=QosDurability.VOLATILE,
        deadline=infinite,
        lifespan=infinite,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=infinite,
        avoid_ros_namespace_conventions=False,
    )


def _log_time(stamp_ns: cdr.Stamp) -> int:
    """Check a stamp usable as MCAP log time (uint64) and return it as a Python int."""
    value = int(stamp_ns)
    if value < 0:
        raise ValueError(f"stamp {value} ns is negative; bag log times are unsigned")
    return value


class BagWriter:
    """Write one run's rosbag2 bag (MCAP, version 9) with pre-built per-topic writer functions.

    Parameters
    ----------
    bag_dir
        Bag directory to create; it must not exist (the bag is never overwritten).
    compression
        MCAP chunk compression: ``'zstd'`` (default), ``'lz4'`` or ``'none'``.
    custom_data
        Optional string key/value pairs stored in ``metadata.yaml`` ``custom_data``.

    Raises
    ------
    FileExistsError
        ``bag_dir`` exists already.
    ValueError
        Unknown compression.

    Notes
    -----
    Use as a context manager; on leaving the block the bag is closed and finalised even if the
    block raised. Writer functions must not be called after closing. rosbags' ``abort()`` is not
    offered: it drops the pending chunk (up to 1 MiB of messages) and the index, so closing is
    always the better way out.
    """

    def __init__(
        self,
        bag_dir: Path | str,
        *,
        compression: Compression = "zstd",
        custom_data: Mapping[str, str] | None = None,
    ) -> None:
        self.path = Path(bag_dir)
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression must be one of {', '.join(COMPRESSIONS)}, got {compression!r}")
        _refuse_existing(self.path)
        self.compression: Compression = compression
        self._custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self._writer: Writer | None = None
        self._typestore: Typestore | None = None
        self._connections: dict[str, Connection] = {}
        self._closed = False

    # ------------------------------------------------------------------------------------------
    # lifecycle
    # ------------------------------------------------------------------------------------------

    def open(self) -> None:
        """Create the bag directory and the MCAP file; register ``/diagnostics``."""
        from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer, WriterError
        from rosbags.typesys import Stores, get_typestore

        if self._writer is not None or self._closed:
            raise RuntimeError(f"bag {self.path} was opened already")
        _refuse_existing(self.path)
        writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        if self.compression != "none":
            writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        for key, value in self._custom_data.items():
            writer.set_custom_data(key, value)
        try:
            writer.open()
        except WriterError:  # the directory appeared in the meantime
            raise FileExistsError(f"{self.path} exists already; refusing to overwrite a bag") from None
        self._writer = writer
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        try:
            if self.compression != "none":
                _checksummed_chunks(writer, self.compression)
            self._connect(DIAGNOSTICS_TOPIC, cdr.DIAGNOSTIC_ARRAY)
        except BaseException:
            self.close()  # leave a valid (empty) bag, not a half-open file
            raise

    def close(self) -> None:
        """Finalise the bag (last chunk, summary, footer, ``metadata.yaml``); idempotent."""
        writer, self._writer = self._writer, None
        self._closed = True
        if writer is not None:
            writer.close()

    def __enter__(self) -> BagWriter:
        """Open the bag."""
        self.open()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc_val: BaseException | None,
        exc_tb: TracebackType | None,
    ) -> None:
        """Close and finalise the bag, also when the block raised (the exception propagates)."""
        self.close()

    @property
    def is_open(self) -> bool:
        """True between :meth:`open` and :meth:`close`."""
        return self._writer is not None

    @property
    def topics(self) -> tuple[str, ...]:
        """Topics registered so far (``/diagnostics`` first)."""
        return tuple(self._connections)

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        writer = self._writer
        return 0 if writer is None else sum(writer.counts.values())

    # ------------------------------------------------------------------------------------------
    # topics
    # ------------------------------------------------------------------------------------------

    def raw_writer(self, name: str) -> Callable[[int, bytes], None]:
        """``write(log_time_ns, cdr_bytes)`` for already-serialised messages of topic ``name``
        (registered with its type from the topic table on first use; e.g. the ROS recorder)."""
        connection = self._connections.get(name) or self._connect(name, topic(name).msgtype)
        write = self._require_open().write
        return lambda stamp_ns, data: write(connection, stamp_ns, data)

    def _connect(self, name: str, msgtype: str) -> Connection:
        """Register topic ``name`` (which must be in the topic table with type ``msgtype``)."""
        writer = self._require_open()
        spec = topic(name)
        if spec.msgtype != msgtype:
            raise ValueError(f"topic {name} has type {spec.msgtype} in iso_core.topics, not {msgtype}")
        if name in self._connections:
            raise ValueError(f"topic {name} is registered already in bag {self.path}")
        connection = writer.add_connection(
            name, msgtype, typestore=self._typestore, offered_qos_profiles=[reliable_qos()]
        )
        self._connections[name] = connection
        return connection

    def _require_open(self) -> Writer:
        if self._writer is None:
            state = "closed" if self._closed else "not open (use it as a context manager)"
            raise RuntimeError(f"bag {self.path} is {state}")
        return self._writer

    def add_joint_state(
        self, topic_name: str, names: Sequence[str], *, frame_id: str = ""
    ) -> Callable[[cdr.Stamp, cdr.Values], None]:
        """Register a ``sensor_msgs/JointState`` topic; return ``write(stamp_ns, values)``.

        ``values`` (length ``len(names)``) goes into ``position``; velocity and effort stay empty.
        """
        connection = self._connect(topic_name, cdr.JOINT_STATE)
        encode = cdr.JointStateEncoder(names, frame_id)
        write = self._require_open().write

        def write_joint_state(stamp_ns: cdr.Stamp, values: cdr.Values) -> None:
            data = encode(stamp_ns, values)
            write(connection, _log_time(stamp_ns), data)

        return write_joint_state

    def add_clock(self, topic_name: str = "/clock") -> Callable[[cdr.Stamp], None]:
        """Register a ``rosgraph_msgs/Clock`` topic; return ``write(stamp_ns)``."""
        connection = self._connect(topic_name, cdr.CLOCK)
        write = self._require_open().write
        encode = cdr.encode_clock

        def write_clock(stamp_ns: cdr.Stamp) -> None:
            data = encode(stamp_ns)
            write(connection, _log_time(stamp_ns), data)

        return write_clock

    def add_accel(
        self, topic_name: str, frame_id: str = ""
    ) -> Callable[[cdr.Stamp, cdr.Values, cdr.Values], None]:
        """Register a ``geometry_msgs/AccelStamped`` topic; return ``write(stamp_ns, linear, angular)``."""
        connection = self._connect(topic_name, cdr.ACCEL_STAMPED)
        encode = cdr.AccelStampedEncoder(frame_id)
        write = self._require_open().write

        def write_accel(stamp_ns: cdr.Stamp, linear: cdr.Values, angular: cdr.Values) -> None:
            data = encode(stamp_ns, linear, angular)
            write(connection, _log_time(stamp_ns), data)

        return write_accel

    def add_vector3(self, topic_name: str, frame_id: str = "") -> Callable[[cdr.Stamp, cdr.Values], None]:
        """Register a ``geometry_msgs/Vector3Stamped`` topic; return ``write(stamp_ns, xyz)``."""
        connection = self._connect(topic_name, cdr.VECTOR3_STAMPED)
        encode = cdr.Vector3StampedEncoder(frame_id)
        write = self._require_open().write

        def write_vector3(stamp_ns: cdr.Stamp, xyz: cdr.Values) -> None:
            data = encode(stamp_ns, xyz)
            write(connection, _log_time(stamp_ns), data)

        return write_vector3

    def add_wrench(
        self, topic_name: str, frame_id: str = ""
    ) -> Callable[[cdr.Stamp, cdr.Values, cdr.Values], None]:
        """Register a ``geometry_msgs/WrenchStamped`` topic; return ``write(stamp_ns, force, torque)``."""
        connection = self._connect(topic_name, cdr.WRENCH_STAMPED)
        encode = cdr.WrenchStampedEncoder(frame_id)
        write = self._require_open().write

        def write_wrench(stamp_ns: cdr.Stamp, force: cdr.Values, torque: cdr.Values) -> None:
            data = encode(stamp_ns, force, torque)
            write(connection, _log_time(stamp_ns), data)

        return write_wrench

    def write_diagnostics(
        self,
        stamp_ns: cdr.Stamp,
        statuses: Sequence[cdr.DiagnosticStatus | Mapping[str, Any]],
        *,
        frame_id: str = "",
    ) -> None:
        """Write one ``diagnostic_msgs/DiagnosticArray`` on ``/diagnostics``.

        ``statuses`` are :class:`iso_core.sim.cdr.DiagnosticStatus` or dicts with the keys
        ``level`` (0..3), ``name``, ``message``, ``hardware_id``, ``values`` (dict[str, str]).
        """
        writer = self._require_open()
        data = cdr.encode_diagnostic_array(stamp_ns, statuses, frame_id=frame_id, typestore=self._typestore)
        writer.write(self._connections[DIAGNOSTICS_TOPIC], _log_time(stamp_ns), data)


def _refuse_existing(path: Path) -> None:
    """Raise ``FileExistsError`` if ``path`` exists (bags are never overwritten)."""
    if path.exists() or path.is_symlink():
        raise FileExistsError(f"{path} exists already; refusing to overwrite a bag")


def _checksummed_chunks(writer: Writer, compression: Compression) -> None:
    """Make the open rosbags MCAP storage write checksummed zstd or lz4 chunks.

    rosbags 0.11 compresses MCAP chunks with plain ``zstd.compress`` and writes chunk CRC 0, so a
    flipped payload bit would go unnoticed; a zstd frame with content checksum (or an lz4 frame
    with content checksum) makes every reader's decompressor detect it. rosbags writes only zstd
    chunks (its reader accepts lz4 too), so this sets the two attributes its ``McapWriter`` uses;
    for lz4 it fails loudly if they are missing, for zstd it keeps rosbags' default.
    """
    storage: Any = writer.storage
    usable = getattr(storage, "compression", None) == "zstd" and callable(getattr(storage, "compressor", None))
    if compression == "zstd":
        if usable:
            options: dict[int, int] = {zstd.CompressionParameter.checksum_flag: 1}
            storage.compressor = functools.partial(zstd.compress, options=options)
        return
    if not usable:
        raise RuntimeError("this rosbags version does not expose MCAP chunk compression; use 'zstd'")
    import lz4.frame  # a rosbags dependency

    storage.compression = "lz4"
    storage.compressor = functools.partial(lz4.frame.compress, content_checksum=True)
