"""Read a run's rosbag2 bag into arrays: one ``(n, channels)`` float64 matrix per loop topic.

This is the one place that maps topic names to arrays (ARCHITECTURE.md section 1). MCAP bags
(what :class:`iso_core.sim.bag_writer.BagWriter` and the recorder write) are read by a small
vectorised MCAP scanner: chunks are decompressed whole, message records are located once, and each
topic's messages are gathered into an ``(n, L)`` byte matrix that the fixed-layout decoders of
:mod:`iso_core.sim.cdr` turn into arrays without a Python loop per message. rosbags' own MCAP
reader works message by message (several microseconds each) and rejects a file without footer;
this scanner needs neither the summary nor the footer, so the readable prefix of a truncated
bag (crashed or killed writer, copy cut short) can be recovered with ``allow_truncated=True``.
Other storages (sqlite3) and file/message compression go through :class:`rosbags.rosbag2.Reader`.

MCAP layout used (https://mcap.dev/spec): magic ``\\x89MCAP0\\r\\n``, then records
``opcode (1 B) | length (uint64 LE) | payload``. Schema 0x03, Channel 0x04 and Message 0x05
records appear in the data section or inside Chunk 0x06 records (optionally zstd/lz4 compressed);
DataEnd 0x0F closes the data section, the summary and a 37-byte Footer 0x02 plus magic follow.
"""

from __future__ import annotations

import sqlite3
import struct
import sys
import zlib
from collections import defaultdict
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from iso_core.sim import cdr

if sys.version_info >= (3, 14):  # pragma: no cover
    from compression import zstd
else:
    from backports import zstd

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

__all__ = ["BagData", "BagError", "TopicData", "read_bag", "resolve_bag_dir"]


class BagError(ValueError):
    """A bag cannot be read as asked; the message names the file and the problem in one line."""


# --------------------------------------------------------------------------------------------------
# results
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TopicData:
    """One topic of a bag as arrays.

    Attributes
    ----------
    topic, msgtype
        Topic name and ROS 2 message type (``pkg/msg/Type``).
    stamps_ns
        int64 header stamps [ns] (the clock for ``Clock``; the log time for types without header).
    names
        Channel names: ``JointState.name``; field paths for geometry types (``'linear.x'`` ...);
        ``('clock',)`` for ``Clock``; empty for non-array types.
    values
        float64 ``(n, len(names))``, one row per message, in log-time order.
    log_times_ns
        int64 bag log times [ns] (equal to ``stamps_ns`` in our bags).
    messages
        Decoded messages of non-array types (``DiagnosticArrayRecord`` for diagnostics), else empty.
    """

    topic: str
    msgtype: str
    stamps_ns: np.ndarray
    names: tuple[str, ...]
    values: np.ndarray
    log_times_ns: np.ndarray
    messages: tuple[Any, ...] = ()

    def __len__(self) -> int:
        """Number of messages."""
        return int(self.stamps_ns.shape[0])

    def time(self) -> np.ndarray:
        """Header stamps in seconds (float64)."""
        return self.stamps_ns / cdr.NS_PER_S

    def index(self, name: str) -> int:
        """Column of channel ``name``; ``KeyError`` naming the channels otherwise."""
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(
                f"topic {self.topic} has no channel {name!r}; channels: {', '.join(self.names) or '(none)'}"
            ) from None

    def channel(self, name: str) -> np.ndarray:
        """Values of channel ``name`` (a view into :attr:`values`)."""
        return self.values[:, self.index(name)]


@dataclass(frozen=True)
class BagData:
    """All topics read from one bag.

    ``complete`` is False when the bag was truncated or corrupt and only its readable prefix was
    read (``read_bag(..., allow_truncated=True)``); ``problem`` then says what was wrong.
    ``skipped`` lists topics whose message type could not be decoded (not requested explicitly).
    """

    path: Path
    topics: dict[str, TopicData]
    complete: bool = True
    problem: str = ""
    skipped: tuple[str, ...] = ()

    def topic(self, name: str) -> TopicData:
        """Topic ``name``; :class:`BagError` naming the available topics otherwise."""
        try:
            return self.topics[name]
        except KeyError:
            raise BagError(
                f"{self.path}: no topic {name}; it has {', '.join(self.topics) or 'no topics'}"
            ) from None

    def channel(self, topic: str, name: str) -> np.ndarray:
        """Values of channel ``name`` of ``topic`` (one per message)."""
        data = self.topic(topic)
        try:
            return data.channel(name)
        except KeyError as err:
            raise BagError(f"{self.path}: {err.args[0]}") from None

    def time(self, topic: str) -> np.ndarray:
        """Header stamps of ``topic`` in seconds."""
        return self.topic(topic).time()

    @property
    def diagnostics(self) -> tuple[cdr.DiagnosticArrayRecord, ...]:
        """The decoded ``/diagnostics`` messages (empty if the bag has none)."""
        data = self.topics.get("/diagnostics")
        return () if data is None else tuple(data.messages)


# --------------------------------------------------------------------------------------------------
# entry point
# --------------------------------------------------------------------------------------------------


def resolve_bag_dir(path: Path | str) -> Path:
    """Return the bag directory of ``path``: a bag directory itself, or a run directory's ``bag/``."""
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such bag or run directory")
    if not path.is_dir():
        raise BagError(f"{path}: not a directory (a bag is a directory with metadata.yaml)")
    if (path / "run.json").is_file() and (path / "bag").is_dir():
        return path / "bag"
    return path


def read_bag(
    path: Path | str,
    *,
    topics: Iterable[str] | None = None,
    allow_truncated: bool = False,
) -> BagData:
    """Read a bag (or a run directory's ``bag/``) into :class:`BagData`.

    Parameters
    ----------
    path
        Bag directory (with ``metadata.yaml``) or run directory (with ``run.json`` and ``bag/``).
    topics
        Topics to read (default: all); a requested topic missing from the bag is a :class:`BagError`.
    allow_truncated
        Read the readable prefix of a truncated or corrupt MCAP bag (also without
        ``metadata.yaml``) instead of raising; the result then has ``complete=False``.

    Raises
    ------
    BagError
        Missing directory, no ``metadata.yaml``, truncated or corrupt file (unless
        ``allow_truncated``), missing requested topics, undecodable messages.
    """
    bag_dir = resolve_bag_dir(path)
    wanted = None if topics is None else tuple(dict.fromkeys(topics))
    source = _load(bag_dir, wanted, allow_truncated)
    if wanted is not None:
        missing = [name for name in wanted if name not in source.topics]
        if missing:
            raise BagError(
                f"{bag_dir}: missing topics {', '.join(missing)}; "
                f"it has {', '.join(source.topics) or 'no topics'}"
            )
    typestore = _typestore()
    result: dict[str, TopicData] = {}
    skipped: list[str] = []
    for name, raw in source.topics.items():
        decoded = _decode_topic(bag_dir, raw, typestore)
        if decoded is None:
            if wanted is not None:
                raise BagError(f"{bag_dir}: topic {name} has type {raw.msgtype}, which cannot be decoded")
            skipped.append(name)
        else:
            result[name] = decoded
    return BagData(bag_dir, result, source.complete, source.problem, tuple(skipped))


# --------------------------------------------------------------------------------------------------
# raw collection (storage level)
# --------------------------------------------------------------------------------------------------


_Piece = cdr.DecodedArrays | np.ndarray | list[bytes]
"""Messages of one topic from one chunk: decoded (array types) or serialized (rows or buffers)."""


@dataclass
class _RawTopic:
    """The messages of one topic, as pieces in file order with their log times."""

    topic: str
    msgtype: str
    pieces: list[_Piece] = field(default_factory=list)
    log_times: list[np.ndarray] = field(default_factory=list)

    @property
    def count(self) -> int:
        """Number of messages collected."""
        return sum(len(times) for times in self.log_times)

    def times(self) -> np.ndarray:
        """All log times [ns] in collection order."""
        return np.concatenate(self.log_times) if self.log_times else np.zeros(0, np.int64)

    def buffers(self) -> list[bytes]:
        """All serialized messages in collection order (non-array types)."""
        out: list[bytes] = []
        for piece in self.pieces:
            if isinstance(piece, cdr.DecodedArrays):
                raise TypeError("decoded piece where serialized messages were expected")
            if isinstance(piece, np.ndarray):
                out.extend(row.tobytes() for row in piece)
            else:
                out.extend(piece)
        return out


@dataclass
class _Source:
    """What the storage layer found: raw topics plus completeness."""

    topics: dict[str, _RawTopic]
    complete: bool = True
    problem: str = ""


def _load(bag_dir: Path, wanted: Sequence[str] | None, allow_truncated: bool) -> _Source:
    """Collect the raw messages of ``bag_dir`` (MCAP scanner, or rosbags for other storages)."""
    meta_path = bag_dir / "metadata.yaml"
    if not meta_path.is_file():
        files = sorted(bag_dir.glob("*.mcap"))
        if allow_truncated and files:
            source = _scan_files(files, wanted, {}, allow_truncated=True)
            note = f"{meta_path.name} missing (writer did not finish)"
            return _Source(source.topics, False, f"{note}; {source.problem}" if source.problem else note)
        hint = "; allow_truncated=True reads the MCAP file" if files else ""
        raise BagError(f"{meta_path}: missing, {bag_dir} is not a finished rosbag2 bag{hint}")
    info = _read_metadata(meta_path)
    storage = str(info.get("storage_identifier", ""))
    compression_mode = str(info.get("compression_mode", "") or "")
    if storage != "mcap" or compression_mode:
        return _load_with_rosbags(bag_dir, wanted)
    rel_paths = info.get("relative_file_paths") or []
    files = [bag_dir / str(rel) for rel in rel_paths]
    for file in files:
        if not file.is_file():
            raise BagError(f"{file}: listed in {meta_path.name} but missing")
    counts, types = _topic_table(info, meta_path)
    source = _scan_files(files, wanted, types, allow_truncated=allow_truncated)
    mismatch = [
        f"{name} {source.topics[name].count if name in source.topics else 0}/{count}"
        for name, count in counts.items()
        if (wanted is None or name in wanted)
        and (source.topics[name].count if name in source.topics else 0) != count
    ]
    if mismatch and source.complete:
        source.complete = False
        source.problem = f"message counts differ from {meta_path.name} (read/listed): {', '.join(mismatch)}"
        if not allow_truncated:
            raise BagError(f"{files[0] if len(files) == 1 else bag_dir}: corrupt: {source.problem}")
    for name, msgtype in types.items():  # topics without messages are still topics of the bag
        if (wanted is None or name in wanted) and name not in source.topics:
            source.topics[name] = _RawTopic(name, msgtype)
    return source


def _read_metadata(meta_path: Path) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of ``metadata.yaml``."""
    from ruamel.yaml import YAML, YAMLError

    try:
        doc = YAML(typ="safe").load(meta_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, YAMLError) as err:
        raise BagError(f"{meta_path}: cannot be read as YAML ({type(err).__name__})") from None
    info = doc.get("rosbag2_bagfile_information") if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        raise BagError(f"{meta_path}: no rosbag2_bagfile_information; not a rosbag2 metadata file")
    return info


def _topic_table(info: dict[str, Any], meta_path: Path) -> tuple[dict[str, int], dict[str, str]]:
    """Message count and type per topic from ``topics_with_message_count``."""
    counts: dict[str, int] = {}
    types: dict[str, str] = {}
    try:
        for item in info.get("topics_with_message_count") or []:
            name = str(item["topic_metadata"]["name"])
            types[name] = str(item["topic_metadata"]["type"])
            counts[name] = int(item.get("message_count", 0))
    except (KeyError, TypeError, ValueError, AttributeError):
        raise BagError(f"{meta_path}: malformed topics_with_message_count") from None
    return counts, types


def _load_with_rosbags(bag_dir: Path, wanted: Sequence[str] | None) -> _Source:
    """Collect raw messages through rosbags' generic reader (sqlite3, file/message compression)."""
    from rosbags.rosbag2 import Reader, ReaderError

    topics: dict[str, _RawTopic] = {}
    lists: dict[str, tuple[list[bytes], list[int]]] = defaultdict(lambda: ([], []))
    try:
        with Reader(bag_dir) as reader:
            connections = [c for c in reader.connections if wanted is None or c.topic in wanted]
            for conn in connections:
                topics.setdefault(conn.topic, _RawTopic(conn.topic, conn.msgtype))
            for conn, timestamp, data in reader.messages(connections=connections):
                raw_list, times = lists[conn.topic]
                raw_list.append(bytes(data))
                times.append(timestamp)
    except (ReaderError, sqlite3.Error) as err:
        raise BagError(f"{bag_dir}: truncated or corrupt bag: {err}") from None
    for name, (raw_list, times) in lists.items():
        topics[name].pieces.append(raw_list)
        topics[name].log_times.append(np.asarray(times, np.int64))
    return _Source(topics)


# --------------------------------------------------------------------------------------------------
# MCAP scanner
# --------------------------------------------------------------------------------------------------

MCAP_MAGIC = b"\x89MCAP0\r\n"
_OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK, _OP_INDEX, _OP_DATA_END = (
    0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x0F
)
_OP_NAMES = {
    0x01: "Header", 0x02: "Footer", 0x03: "Schema", 0x04: "Channel", 0x05: "Message", 0x06: "Chunk",
    0x07: "MessageIndex", 0x08: "ChunkIndex", 0x09: "Attachment", 0x0A: "AttachmentIndex",
    0x0B: "Statistics", 0x0C: "Metadata", 0x0D: "MetadataIndex", 0x0E: "SummaryOffset", 0x0F: "DataEnd",
}  # fmt: skip
_FOOTER_SIZE = 1 + 8 + 20 + len(MCAP_MAGIC)
_MESSAGE_HEAD = 2 + 4 + 8 + 8  # channel id, sequence, log time, publish time
_REC = struct.Struct("<BQ")
_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_CHUNK_HEAD = struct.Struct("<QQQI")
_GATHER_ELEMENTS = 2**21
"""Largest gather index (rows x bytes) built at once: keeps memory at a few MB per step."""


class _CorruptError(Exception):
    """Internal: the file is unreadable from here on (the message says why and where)."""


@dataclass
class _Scan:
    """State of one MCAP file scan; array-type messages are decoded chunk by chunk as collected."""

    path: Path
    wanted: Sequence[str] | None
    types: dict[str, str]
    typestore: Typestore
    schemas: dict[int, str] = field(default_factory=dict)
    channels: dict[int, tuple[str, int]] = field(default_factory=dict)
    blocks: dict[int, list[tuple[_Piece, np.ndarray]]] = field(default_factory=lambda: defaultdict(list))
    compressions: set[str] = field(default_factory=set)

    def msgtype(self, channel_id: int) -> str:
        """Message type of a known channel (schema name, else the type in metadata.yaml)."""
        name, schema_id = self.channels[channel_id]
        return self.schemas.get(schema_id) or self.types.get(name, "")

    def piece(self, channel_id: int, raw: np.ndarray | list[bytes]) -> _Piece:
        """Decode a block of messages of ``channel_id`` if its type is an array type."""
        msgtype = self.msgtype(channel_id)
        decoder = _ARRAY_DECODERS.get(msgtype)
        if decoder is None:
            return raw
        try:
            return decoder(raw, typestore=self.typestore)
        except ValueError as err:
            name = self.channels[channel_id][0]
            raise BagError(f"{self.path}: topic {name} ({msgtype}): cannot decode messages ({err})") from None

    def wants(self, channel_id: int) -> bool:
        """True if messages of ``channel_id`` are to be read (its Channel record must come first)."""
        known = self.channels.get(channel_id)
        if known is None:
            raise _CorruptError(f"Message on channel {channel_id}, which has no preceding Channel record")
        return self.wanted is None or known[0] in self.wanted

    def mark(self) -> dict[int, int]:
        """Block counts per channel, to undo a chunk that turns out corrupt (see :meth:`undo`)."""
        return {channel_id: len(blocks) for channel_id, blocks in self.blocks.items()}

    def undo(self, mark: dict[int, int]) -> None:
        """Drop every block collected after :meth:`mark`."""
        for channel_id in list(self.blocks):
            if channel_id in mark:
                del self.blocks[channel_id][mark[channel_id] :]
            else:
                del self.blocks[channel_id]


@dataclass
class _PendingChunk:
    """A complete Chunk record and the MessageIndex records (body, end) that follow it."""

    record: int
    body: int
    end: int
    index: list[tuple[int, int]] = field(default_factory=list)


def _scan_files(
    files: Sequence[Path], wanted: Sequence[str] | None, types: dict[str, str], *, allow_truncated: bool
) -> _Source:
    """Scan MCAP files in order and merge their topics; stop at the first damaged file."""
    topics: dict[str, _RawTopic] = {}
    problems: list[str] = []
    typestore = _typestore()
    for file in files:
        scan = _Scan(file, wanted, types, typestore)
        problem = _scan_mcap(scan)
        if problem and not allow_truncated:
            raise BagError(
                f"{file}: truncated or corrupt MCAP file ({problem}); "
                "read_bag(..., allow_truncated=True) reads the readable prefix"
            )
        _merge(scan, topics)
        if problem:
            problems.append(f"{file.name}: {problem}")
            break
    return _Source(topics, not problems, "; ".join(problems))


def _merge(scan: _Scan, topics: dict[str, _RawTopic]) -> None:
    """Move the scanned channels of one file into per-topic collections."""
    for channel_id, blocks in scan.blocks.items():
        name = scan.channels[channel_id][0]
        if scan.wanted is not None and name not in scan.wanted:
            continue
        msgtype = scan.msgtype(channel_id)
        raw = topics.setdefault(name, _RawTopic(name, msgtype))
        if raw.msgtype != msgtype:
            raise BagError(f"{scan.path}: topic {name} has two types, {raw.msgtype} and {msgtype}")
        for piece, times in blocks:
            raw.pieces.append(piece)
            raw.log_times.append(times)
    for channel_id, (name, _schema_id) in scan.channels.items():
        if (scan.wanted is None or name in scan.wanted) and channel_id not in scan.blocks:
            topics.setdefault(name, _RawTopic(name, scan.msgtype(channel_id)))


def _scan_mcap(scan: _Scan) -> str:
    """Scan the data section of one MCAP file; return '' if it is complete, else what is wrong."""
    try:
        data = scan.path.read_bytes()
    except OSError as err:
        raise BagError(f"{scan.path}: cannot be read ({err.strerror})") from None
    if data[: len(MCAP_MAGIC)] != MCAP_MAGIC:
        raise BagError(f"{scan.path}: not an MCAP file (bad magic)")
    try:
        _scan_data_section(scan, data)
    except _CorruptError as err:
        return str(err)
    if not _has_footer(data):
        return f"no MCAP footer, file cut at {len(data)} bytes"
    return ""


def _has_footer(data: bytes) -> bool:
    """True if ``data`` ends in a Footer record plus the closing magic."""
    return (
        len(data) >= len(MCAP_MAGIC) + _FOOTER_SIZE
        and data.endswith(MCAP_MAGIC)
        and data[-_FOOTER_SIZE] == _OP_FOOTER
    )


def _op_name(op: int) -> str:
    return _OP_NAMES.get(op, f"opcode 0x{op:02x}")


def _scan_data_section(scan: _Scan, data: bytes) -> None:
    """Walk the top-level records up to DataEnd, collecting everything readable.

    Raises :class:`_CorruptError` at the first cut or unreadable record, after collecting every
    message before it (including the complete start of a cut-off chunk).
    """
    messages: dict[int, list[int]] = defaultdict(list)
    pending: _PendingChunk | None = None
    pos, stop = len(MCAP_MAGIC), len(data)
    try:
        while pos < stop:
            if pos + 9 > stop:
                raise _CorruptError(f"file cut at {stop} bytes inside a record header")
            op, size = _REC.unpack_from(data, pos)
            body, end = pos + 9, pos + 9 + size
            if end > stop:
                if pending is not None:
                    _finish_chunk(scan, data, pending)
                    pending = None
                if op == _OP_CHUNK:
                    _partial_chunk(scan, data, body, stop)
                raise _CorruptError(
                    f"file cut at {stop} bytes inside a {_op_name(op)} record "
                    f"(starts at byte {pos}, {size} bytes announced)"
                )
            if op == _OP_INDEX and pending is not None:
                pending.index.append((body, end))
                pos = end
                continue
            if pending is not None:
                _finish_chunk(scan, data, pending)
                pending = None
            if op == _OP_CHUNK:
                pending = _PendingChunk(pos, body, end)
            elif op == _OP_MESSAGE:
                messages[_U16.unpack_from(data, body)[0]].append(pos)
            elif op == _OP_SCHEMA:
                _schema(scan, data, body)
            elif op == _OP_CHANNEL:
                _channel(scan, data, body)
            elif op == _OP_DATA_END:
                return
            pos = end
        if pending is not None:
            _finish_chunk(scan, data, pending)
        raise _CorruptError(f"no DataEnd record, file cut at {stop} bytes")
    finally:
        _collect(scan, data, messages)


def _walk(scan: _Scan, data: bytes, pos: int, stop: int) -> None:
    """Walk the records of ``data[pos:stop]`` inside a chunk (messages, schemas, channels)."""
    messages: dict[int, list[int]] = defaultdict(list)
    unpack_rec = _REC.unpack_from
    try:
        while pos < stop:
            if pos + 9 > stop:
                raise _CorruptError(f"record header cut at byte {pos}")
            op, size = unpack_rec(data, pos)
            body = pos + 9
            if body + size > stop:
                raise _CorruptError(f"{_op_name(op)} record at byte {pos} overruns its chunk")
            if op == _OP_MESSAGE:
                messages[_U16.unpack_from(data, body)[0]].append(pos)
            elif op == _OP_SCHEMA:
                _schema(scan, data, body)
            elif op == _OP_CHANNEL:
                _channel(scan, data, body)
            elif op == _OP_CHUNK:
                raise _CorruptError(f"nested chunk at byte {pos}")
            pos = body + size
    finally:
        _collect(scan, data, messages)


def _string(data: bytes, pos: int) -> tuple[str, int]:
    """MCAP string (uint32 length + UTF-8) at ``pos``; return (text, next offset)."""
    (size,) = _U32.unpack_from(data, pos)
    if pos + 4 + size > len(data):
        raise struct.error("string overruns its record")
    return bytes(data[pos + 4 : pos + 4 + size]).decode("utf-8"), pos + 4 + size


def _schema(scan: _Scan, data: bytes, pos: int) -> None:
    """Record a Schema record (id -> message type name)."""
    try:
        (schema_id,) = _U16.unpack_from(data, pos)
        name, _ = _string(data, pos + 2)
    except (struct.error, UnicodeDecodeError) as err:
        raise _CorruptError(f"bad Schema record at byte {pos - 9}: {err}") from None
    scan.schemas[schema_id] = name


def _channel(scan: _Scan, data: bytes, pos: int) -> None:
    """Record a Channel record (id -> topic, schema id)."""
    try:
        channel_id, schema_id = struct.unpack_from("<HH", data, pos)
        name, _ = _string(data, pos + 4)
    except (struct.error, UnicodeDecodeError) as err:
        raise _CorruptError(f"bad Channel record at byte {pos - 9}: {err}") from None
    scan.channels[channel_id] = (name, schema_id)


def _chunk_head(data: bytes, body: int) -> tuple[int, int, str, int, int]:
    """Parse a Chunk header: (uncompressed size, crc, compression, payload start, payload size)."""
    _start, _end, size, crc = _CHUNK_HEAD.unpack_from(data, body)
    compression, pos = _string(data, body + _CHUNK_HEAD.size)
    (payload_size,) = _U64.unpack_from(data, pos)
    return size, crc, compression, pos + 8, payload_size


def _decompress(compression: str, payload: bytes, size: int) -> bytes:
    """Decompress one chunk's records; raise :class:`_CorruptError` on any mismatch."""
    if compression not in ("", "zstd", "lz4"):
        raise _CorruptError(f"unsupported chunk compression {compression!r}")
    try:
        if compression == "zstd":
            raw = zstd.decompress(payload)
        elif compression == "lz4":
            import lz4.frame

            raw = lz4.frame.decompress(payload)
        else:
            raw = bytes(payload)
    except Exception as err:  # the decompressors raise their own error types
        raise _CorruptError(f"{compression} data corrupt ({err})") from None
    if len(raw) != size:
        raise _CorruptError(f"{len(raw)} bytes decompressed, {size} announced")
    return raw


def _finish_chunk(scan: _Scan, data: bytes, chunk: _PendingChunk) -> None:
    """Decompress one complete Chunk record and collect its messages.

    With a MessageIndex for the chunk, message records are located from the index (validated:
    each entry must point at a Message record of its channel, records must not overlap) and only
    the bytes the index does not cover are walked (schemas, channels, unindexed messages). Without
    a usable index the whole chunk is walked.
    """
    where = f"Chunk record at byte {chunk.record}"
    mark = scan.mark()
    try:
        size, crc, compression, start, payload_size = _chunk_head(data, chunk.body)
    except (struct.error, UnicodeDecodeError) as err:
        raise _CorruptError(f"{where}: bad header ({err})") from None
    if start + payload_size > chunk.end:
        raise _CorruptError(f"{where}: compressed size exceeds the record")
    try:  # all or nothing: a chunk found corrupt contributes no messages
        raw = _decompress(compression, data[start : start + payload_size], size)
        if crc and zlib.crc32(raw) != crc:
            raise _CorruptError("CRC mismatch")
        scan.compressions.add(compression)
        located = _locate_indexed(raw, _message_index(data, chunk.index))
        if located is None:
            _walk(scan, raw, 0, len(raw))
            return
        records, gaps = located
        for gap_start, gap_end in gaps:
            _walk(scan, raw, gap_start, gap_end)
        _collect_located(scan, raw, records)
    except _CorruptError as err:
        scan.undo(mark)
        raise _CorruptError(f"{where}: {err}") from None


def _message_index(data: bytes, records: Sequence[tuple[int, int]]) -> dict[int, np.ndarray]:
    """Message record offsets per channel from MessageIndex records (empty if unusable)."""
    index: dict[int, np.ndarray] = {}
    for body, end in records:
        if end - body < 6:
            return {}
        channel_id, length = struct.unpack_from("<HI", data, body)
        if length % 16 or body + 6 + length != end or channel_id in index:
            return {}
        pairs = np.frombuffer(data, "<u8", count=length // 8, offset=body + 6).reshape(-1, 2)
        index[channel_id] = pairs[:, 1]
    return index


_Located = dict[int, tuple[np.ndarray, np.ndarray]]
"""Per channel: Message record offsets and record lengths (payload + 22) in one buffer."""


def _locate_indexed(raw: bytes, index: dict[int, np.ndarray]) -> tuple[_Located, list[tuple[int, int]]] | None:
    """Validate the index against the chunk; return (records per channel, uncovered byte ranges)."""
    if not index:
        return None
    size = len(raw)
    starts_u = np.concatenate(list(index.values()))
    if starts_u.size == 0 or int(starts_u.max()) > size - 9 - _MESSAGE_HEAD:
        return None
    starts = starts_u.astype(np.int64)
    channels = np.concatenate([np.full(v.size, k, np.int64) for k, v in index.items()])
    order = np.argsort(starts, kind="stable")
    starts, channels = starts[order], channels[order]
    buf = np.frombuffer(raw, np.uint8)
    sizes = _gather_u64(buf, starts + 1)
    if (
        bool(np.any(buf[starts] != _OP_MESSAGE))
        or bool(np.any(_gather_u16(buf, starts + 9) != channels))
        or bool(np.any(sizes > size))
    ):
        return None
    sizes = sizes.astype(np.int64)
    ends = starts + 9 + sizes
    if int(ends[-1]) > size or bool(np.any(ends[:-1] > starts[1:])):
        return None
    holes = np.flatnonzero(ends[:-1] != starts[1:])
    gaps = [(int(ends[i]), int(starts[i + 1])) for i in holes]
    if starts[0] > 0:
        gaps.insert(0, (0, int(starts[0])))
    if ends[-1] < size:
        gaps.append((int(ends[-1]), size))
    located: _Located = {}
    for channel_id in index:
        mine = channels == channel_id
        located[channel_id] = (starts[mine], sizes[mine])
    return located, gaps


def _partial_chunk(scan: _Scan, data: bytes, body: int, stop: int) -> None:
    """Collect the complete records at the start of a cut-off chunk (best effort, streaming)."""
    try:
        _size, _crc, compression, start, _payload = _chunk_head(data, body)
        payload = data[start:stop]
        if compression == "zstd":
            raw = zstd.ZstdDecompressor().decompress(payload)
        elif compression == "lz4":
            import lz4.frame

            raw = lz4.frame.LZ4FrameDecompressor().decompress(payload)
        elif compression == "":
            raw = bytes(payload)
        else:
            return
    except Exception:  # nothing recoverable in this chunk
        return
    mark = scan.mark()
    try:
        _walk(scan, raw, 0, _complete_prefix(raw))
    except _CorruptError:
        scan.undo(mark)


def _complete_prefix(raw: bytes) -> int:
    """Length of the run of complete records at the start of ``raw``."""
    pos = 0
    while pos + 9 <= len(raw):
        _op, size = _REC.unpack_from(raw, pos)
        if pos + 9 + size > len(raw):
            break
        pos += 9 + size
    return pos


def _gather_u64(buf: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """uint64 LE values at byte ``offsets`` of ``buf``."""
    return buf[offsets[:, None] + np.arange(8)].view("<u8")[:, 0]


def _gather_u16(buf: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """uint16 LE values at byte ``offsets`` of ``buf``."""
    return buf[offsets[:, None] + np.arange(2)].view("<u2")[:, 0]


def _collect(scan: _Scan, data: bytes, messages: Mapping[int, Sequence[int]]) -> None:
    """Gather the Message records starting at the given offsets of ``data`` (walked, not indexed)."""
    if not messages:
        return
    buf = np.frombuffer(data, np.uint8)
    located: _Located = {}
    for channel_id, offsets in messages.items():
        records = np.asarray(offsets, np.int64)
        located[channel_id] = (records, _gather_u64(buf, records + 1).astype(np.int64))
    _collect_located(scan, data, located)


def _collect_located(scan: _Scan, data: bytes, located: _Located) -> None:
    """Gather located Message records per channel into decoded (or serialized) blocks.

    A block is at most :data:`_GATHER_ELEMENTS` bytes of records, so memory stays small; blocks
    of array types are decoded right away (see :meth:`_Scan.piece`).
    """
    buf = np.frombuffer(data, np.uint8)
    for channel_id, (records, sizes) in located.items():
        if not records.size or not scan.wants(channel_id):
            continue
        if bool(np.any(sizes < _MESSAGE_HEAD)):
            raise _CorruptError(f"Message record shorter than {_MESSAGE_HEAD} bytes on channel {channel_id}")
        batch = max(1, _GATHER_ELEMENTS // (9 + int(sizes.max())))
        for first in range(0, records.size, batch):
            part = slice(first, first + batch)
            raw, times = _payloads(data, buf, records[part], sizes[part])
            scan.blocks[channel_id].append((scan.piece(channel_id, raw), times))


def _payloads(
    data: bytes, buf: np.ndarray, records: np.ndarray, sizes: np.ndarray
) -> tuple[np.ndarray | list[bytes], np.ndarray]:
    """Payloads and log times of Message records: an ``(n, L)`` matrix if all have length L."""
    head = 9 + _MESSAGE_HEAD  # opcode, length, channel id, sequence, log time, publish time
    if bool(np.all(sizes == sizes[0])):
        rows = _record_rows(buf, records, 9 + int(sizes[0]))
        times = np.ascontiguousarray(rows[:, 15:23]).view("<u8")[:, 0].astype(np.int64)
        return rows[:, head:], times
    times = _gather_u64(buf, records + 15).astype(np.int64)
    starts, ends = (records + head).tolist(), (records + 9 + sizes).tolist()
    return [data[s:e] for s, e in zip(starts, ends, strict=True)], times


def _record_rows(buf: np.ndarray, starts: np.ndarray, width: int) -> np.ndarray:
    """``(n, width)`` copy of the bytes at ``starts``.

    Records of one topic are mostly equally spaced (one message per topic per step), so the
    matrix is copied as a few strided runs; irregular layouts use a fancy-index gather.
    """
    count = starts.size
    steps = np.diff(starts)
    # run k covers records firsts[k] .. firsts[k + 1] - 1, equally spaced by steps[firsts[k]]
    firsts = np.concatenate(([0], np.flatnonzero(steps[1:] != steps[:-1]) + 1, [count]))
    if firsts.size > _MAX_RUNS:
        return buf[starts[:, None] + np.arange(width)]
    out = np.empty((count, width), np.uint8)
    for first, stop in zip(firsts[:-1].tolist(), firsts[1:].tolist(), strict=True):
        stride = int(steps[first]) if first < count - 1 else width
        out[first:stop] = np.lib.stride_tricks.as_strided(
            buf[int(starts[first]) :], shape=(stop - first, width), strides=(stride, 1), writeable=False
        )
    return out


_MAX_RUNS = 64
"""More strided runs than this in one block: gather with a fancy index instead."""


# --------------------------------------------------------------------------------------------------
# decoding
# --------------------------------------------------------------------------------------------------

_ARRAY_DECODERS: dict[str, Callable[..., cdr.DecodedArrays]] = {
    cdr.JOINT_STATE: cdr.decode_joint_state_positions,
    cdr.ACCEL_STAMPED: cdr.decode_accel_stamped,
    cdr.VECTOR3_STAMPED: cdr.decode_vector3_stamped,
    cdr.WRENCH_STAMPED: cdr.decode_wrench_stamped,
    cdr.CLOCK: cdr.decode_clock,
}


def _typestore() -> Typestore:
    """The rosbags ROS 2 Jazzy typestore (cached by rosbags)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def _decode_topic(bag_dir: Path, raw_topic: _RawTopic, typestore: Typestore) -> TopicData | None:
    """Assemble one topic; None if its type is neither an array type nor known to the typestore."""
    name, msgtype = raw_topic.topic, raw_topic.msgtype
    times = raw_topic.times()
    order = np.argsort(times, kind="stable") if bool(np.any(np.diff(times) < 0)) else None
    decoder = _ARRAY_DECODERS.get(msgtype)
    try:
        if decoder is not None:
            pieces = [
                p if isinstance(p, cdr.DecodedArrays) else decoder(p, typestore=typestore)
                for p in raw_topic.pieces
            ] or [decoder([], typestore=typestore)]
            stamps, names, values = _concatenate(pieces)
            if order is not None:
                stamps, values, times = stamps[order], values[order], times[order]
            return TopicData(name, msgtype, stamps, names, values, times)
        buffers = raw_topic.buffers()
        if order is not None:
            buffers, times = [buffers[i] for i in order], times[order]
        if msgtype == cdr.DIAGNOSTIC_ARRAY:
            records = cdr.decode_diagnostic_arrays(buffers, typestore=typestore)
            stamps = np.array([r.stamp_ns for r in records], np.int64)
            return TopicData(name, msgtype, stamps, (), np.zeros((len(records), 0)), times, tuple(records))
        if msgtype not in typestore.fielddefs:
            return None
        msgs = tuple(typestore.deserialize_cdr(item, msgtype) for item in buffers)
        return TopicData(name, msgtype, _header_stamps(msgs, times), (), np.zeros((len(msgs), 0)), times, msgs)
    except Exception as err:  # rosbags raises its own SerdeError for malformed messages
        raise BagError(f"{bag_dir}: topic {name} ({msgtype}): cannot decode messages ({err})") from None


def _concatenate(pieces: Sequence[cdr.DecodedArrays]) -> cdr.DecodedArrays:
    """Join decoded pieces; if channel names differ, columns are their ordered union (NaN-filled)."""
    names = pieces[0].names
    stamps = np.concatenate([p.stamps_ns for p in pieces])
    if all(p.names == names for p in pieces):
        return cdr.DecodedArrays(stamps, names, np.concatenate([p.values for p in pieces]))
    column = {n: i for i, n in enumerate(dict.fromkeys(n for p in pieces for n in p.names))}
    values = np.full((stamps.size, len(column)), np.nan)
    row = 0
    for p in pieces:
        values[row : row + len(p.stamps_ns), [column[n] for n in p.names]] = p.values
        row += len(p.stamps_ns)
    return cdr.DecodedArrays(stamps, tuple(column), values)


def _header_stamps(msgs: Sequence[Any], times: np.ndarray) -> np.ndarray:
    """Header stamps of messages that have a ``header``; the log times otherwise."""
    if msgs and all(hasattr(m, "header") for m in msgs):
        return np.array(
            [int(m.header.stamp.sec) * cdr.NS_PER_S + int(m.header.stamp.nanosec) for m in msgs], np.int64
        )
    return times.copy()
