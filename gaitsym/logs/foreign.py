"""Reading logs gaitsym did not write: any ROS 2 / ROS 1 / JSON message, by field path.

A *source* is one recording: an MCAP file, a rosbag2 folder (``metadata.yaml`` and its
split ``.mcap`` or sqlite3 ``.db3`` files, read in order as one log; rosbag2's zstd
compression undone, :mod:`gaitsym.logs.zstd`) or a ROS 1 ``.bag`` file (:func:`open_source`).
It lists its channels (:class:`SourceChannel`) and streams their raw payloads chunk by chunk
(:class:`RawBlock`); memory is bounded by a chunk.

A :class:`ChannelDecoder` turns a channel's payloads into numbers: the values at the
requested field paths (:class:`FieldRequest`: a quaternion, a number, an element of an array
or the entry of a ``JointState``-like message picked by joint name) and a time stamp per
message (``header.stamp`` when the message has one, else the log time; :data:`STAMPS`).

Decoding, fastest first:

- **CDR** (ROS 2): a chunk's payloads of one length whose structural bytes (string and
  sequence lengths, string contents such as ``frame_id`` or the joint names) agree are laid
  out identically, so every requested field is a strided view of the payload matrix
  (:class:`gaitsym.logs.cdr.PayloadLayout`; fixed-size messages are the case without
  structural bytes). The first such decode of every channel is checked against
  mcap-ros2-support's decoder on one message; payloads that do not share the layout go
  through mcap-ros2-support one by one.
- **ros1** (MCAP channels and ``.bag`` files): mcap-ros1-support's generated classes, one
  message at a time (``pip install 'gaitsym[ros1]'``; ``.bag`` files are read with rosbags).
- **json** (Foxglove SDKs): ``json.loads`` per message.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gaitsym.errors import InputError
from gaitsym.logs import schema as _schema, zstd as _zstd
from gaitsym.logs.cdr import PayloadLayout
from gaitsym.logs.decoding import ros2_decoder, schema_text
from gaitsym.logs.scanner import Damage, LogReader, SkippedChunk

PathT = tuple[str | int, ...]

ROS1_EXTRA = "pip install 'gaitsym[ros1]'"
"""The install command of the optional ROS 1 readers (docs/dependencies.md)."""

BAG_BLOCK = 8192
"""Messages of a ``.bag`` file grouped into one block (all topics flushed together)."""

STAMPS = ("auto", "header", "log_time")
"""Where a message's time comes from: ``auto`` = ``header.stamp`` when the message has a
``std_msgs/Header`` (or a top-level ``timestamp`` time, as Foxglove's schemas have) and it is
set, else the log time; ``header``; ``log_time``; or a field path to a time field."""


class FieldPathError(ValueError):
    """A field path that does not fit a message (the caller adds which key): ``request`` is
    the key of the :class:`FieldRequest` it concerns, ``part`` "field", "joint" or "stamp"."""

    def __init__(self, message: str, request: str | None = None, part: str = "field") -> None:
        super().__init__(message)
        self.request = request
        self.part = part


# ---------------------------------------------------------------------- field paths
_TOKEN = re.compile(r"\s*(?:([A-Za-z_]\w*)|\[\s*(\d+)\s*\]|(\.))")


def parse_field_path(text: str) -> PathT:
    """``"position[2]"`` -> ``("position", 2)``; ``"pose.orientation"`` -> ``("pose",
    "orientation")``. FieldPathError when malformed."""
    out: list[str | int] = []
    pos, dot = 0, True
    text = text.strip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None:
            raise FieldPathError(f"field path {text!r}: unexpected {text[pos:]!r}")
        name, index, period = m.groups()
        if period:
            if dot:
                raise FieldPathError(f"field path {text!r}: empty part")
            dot = True
        elif name:
            if not dot:
                raise FieldPathError(f"field path {text!r}: missing '.' before {name!r}")
            out.append(name)
            dot = False
        else:
            if dot or not out:
                raise FieldPathError(f"field path {text!r}: an index follows a field name")
            out.append(int(index))
        pos = m.end()
    if not out or dot:
        raise FieldPathError(f"field path {text!r} is empty or ends with '.'")
    return tuple(out)


def format_path(path: PathT) -> str:
    """The inverse of :func:`parse_field_path`."""
    text = ""
    for part in path:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else part)
    return text


_TIME_TYPES = ("builtin_interfaces/msg/Time", "builtin_interfaces/msg/Duration")
_NUMERIC = {k for k in _schema.PRIMITIVES}


@dataclass(frozen=True)
class Resolved:
    """What a field path points at: ``kind`` number | array (of numbers) | quaternion | time |
    message | string; ``type`` its primitive or message type."""

    kind: str
    type: str


def _is_quaternion(defs: Mapping[str, _schema.MessageDef], name: str) -> bool:
    d = defs.get(name)
    return (
        d is not None
        and sorted(f.name for f in d.fields) == ["w", "x", "y", "z"]
        and all(f.type in ("float64", "float32") and f.array is None for f in d.fields)
    )


def resolve_path(defs: Mapping[str, _schema.MessageDef], type_name: str, path: PathT) -> Resolved:
    """Follow ``path`` through the definitions; FieldPathError saying what is wrong."""
    current = type_name
    i = 0
    shown = _schema.normalize_name(type_name) if "/" in type_name else type_name
    while i < len(path):
        part = path[i]
        d = defs.get(current)
        if d is None:
            raise FieldPathError(f"the schema has no definition of {current}")
        if isinstance(part, int):
            raise FieldPathError(f"{format_path(path[:i])} is not an array")
        f = next((f for f in d.fields if f.name == part), None)
        if f is None:
            raise FieldPathError(
                f"{shown} has no field {format_path(path[: i + 1])!r} "
                f"(fields of {current}: {', '.join(x.name for x in d.fields)})"
            )
        i += 1
        indexed = False
        if f.array is not None:
            if i < len(path) and isinstance(path[i], int):
                if f.array == "fixed" and f.length is not None and int(path[i]) >= f.length:
                    raise FieldPathError(
                        f"{format_path(path[: i + 1])}: index out of range ({part} has {f.length} elements)"
                    )
                i += 1
                indexed = True
            elif i < len(path):
                raise FieldPathError(
                    f"{format_path(path[:i])} is an array: index it, e.g. {format_path(path[:i])}[0]"
                )
        if f.is_string:
            if i < len(path):
                raise FieldPathError(f"{format_path(path[:i])} is a string")
            return Resolved("string", f.type)
        if f.is_primitive:
            if i < len(path):
                raise FieldPathError(f"{format_path(path[:i])} is a number, it has no fields")
            return Resolved("array" if f.array is not None and not indexed else "number", f.type)
        if f.array is not None and not indexed:
            return Resolved("message-array", f.type)
        current = f.type
    if current in _TIME_TYPES:
        return Resolved("time", current)
    if _is_quaternion(defs, current):
        return Resolved("quaternion", current)
    return Resolved("message", current)


def quaternion_paths(defs: Mapping[str, _schema.MessageDef], type_name: str) -> list[PathT]:
    """Every path to a quaternion in a message (not inside arrays), e.g. ``orientation``."""
    found: list[PathT] = []

    def visit(name: str, prefix: PathT, depth: int) -> None:
        d = defs.get(name)
        if d is None or depth > 8:
            return
        for f in d.fields:
            if f.array is not None or f.is_primitive or f.is_string:
                continue
            path = (*prefix, f.name)
            if _is_quaternion(defs, f.type):
                found.append(path)
            else:
                visit(f.type, path, depth + 1)

    visit(type_name, (), 0)
    return found


def _get(obj: Any, path: PathT) -> Any:
    for part in path:
        if isinstance(part, int) or isinstance(obj, dict):
            obj = obj[part]
        else:
            obj = getattr(obj, part)
    return obj


def _field(obj: Any, *names: str) -> Any:
    for name in names:
        if isinstance(obj, dict):
            if name in obj:
                return obj[name]
        elif hasattr(obj, name):
            return getattr(obj, name)
    raise KeyError(names[0])


def time_ns(value: Any) -> int:
    """Integer ns of a time value: ROS 2 ``sec``/``nanosec``, ROS 1 ``secs``/``nsecs``,
    Foxglove JSON ``sec``/``nsec``."""
    if hasattr(value, "to_nsec"):  # genpy Time
        return int(value.to_nsec())
    sec = _field(value, "sec", "secs")
    nsec = _field(value, "nanosec", "nsecs", "nsec")
    return int(sec) * 1_000_000_000 + int(nsec)


# ---------------------------------------------------------------------- sources
@dataclass(frozen=True)
class SourceChannel:
    """One channel of a source (``key`` is unique within the source)."""

    key: tuple[int, int]
    topic: str
    schema_name: str
    schema_encoding: str
    schema_data: bytes
    message_encoding: str
    message_count: int | None = None

    @property
    def type_name(self) -> str:
        """The message type as ROS 2 spells it (``pkg/msg/Type``), or the schema name."""
        try:
            return _schema.normalize_name(self.schema_name)
        except InputError:
            return self.schema_name


@dataclass(frozen=True)
class RawBlock:
    """Consecutive messages of one channel: log times and payloads (a byte matrix when they
    share one length, else a tuple of bytes)."""

    channel: SourceChannel
    log_time_ns: np.ndarray
    payloads: np.ndarray | None
    raw: tuple[bytes, ...] | None

    def __len__(self) -> int:
        return int(self.log_time_ns.size)

    def payload(self, i: int) -> bytes:
        """Message ``i``'s payload."""
        if self.payloads is not None:
            return self.payloads[i].tobytes()
        assert self.raw is not None
        return bytes(self.raw[i])


class Source:
    """A recording read as one log (see the module docstring). Use as a context manager."""

    kind = "mcap"
    path: Path
    notes: list[str]
    _missing: list[str]
    # what gaitsym inspect says of a source it does not scan as MCAP (its Inspection fields)
    profile: str
    library: str
    compression: str
    time_range: tuple[int, int] | None = None
    channel_times: dict[tuple[int, int], tuple[int, int]] = {}
    """Per channel key, its first and last log time (ns) when the source knows them."""

    _channels: Mapping[Any, SourceChannel]
    bag_compression: str | None = None
    """rosbag2's compression of the recording (``zstd per file``, ``zstd per message``)."""
    _unpack: _zstd.MessageDecompressor | None = None
    _scratch: tempfile.TemporaryDirectory[str] | None = None

    @property
    def channels(self) -> list[SourceChannel]:
        """The recording's channels, in the order the source found them."""
        return list(self._channels.values())

    @property
    def total_bytes(self) -> int:
        raise NotImplementedError

    @property
    def position(self) -> int:
        """Bytes read so far (for progress)."""
        raise NotImplementedError

    @property
    def damage(self) -> Damage | None:
        """What was wrong with the file(s), after a complete iteration."""
        raise NotImplementedError

    def iter_blocks(self, topics: Iterable[str]) -> Iterator[list[RawBlock]]:
        """Per chunk, the blocks of the wanted topics."""
        raise NotImplementedError

    def session_info(self) -> dict[str, Any] | None:
        """A gaitsym SessionInfo, when the recording carries one."""
        return None

    def missing(self, names: list[str]) -> None:
        """Note split files that metadata.yaml lists and the folder lacks (damage)."""
        self._missing = [f"split {n} listed in metadata.yaml is missing" for n in names]

    def _rosbag2_compression(
        self, mode: str | None, scratch: tempfile.TemporaryDirectory[str] | None
    ) -> None:
        """Read as rosbag2 compressed it: ``file`` (the splits given are the decompressed
        copies in ``scratch``, removed on :meth:`close`) or ``message`` (each payload is
        decompressed as it is read)."""
        self._scratch = scratch
        if mode is not None:
            self.bag_compression = f"zstd per {mode}"
        if mode == "message":
            self._unpack = _zstd.MessageDecompressor(self.path)

    def close(self) -> None:
        """Release the files (and remove a decompressed copy)."""
        if self._scratch is not None:
            self._scratch.cleanup()
            self._scratch = None

    def __enter__(self) -> Source:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class McapSource(Source):
    """One MCAP file or the split files of a rosbag2 folder, read in order."""

    def __init__(self, path: Path, files: list[Path], notes: list[str] | None = None) -> None:
        self.path = path
        self.files = files
        self.kind = "rosbag2" if path.is_dir() else "mcap"
        self.notes = list(notes or [])
        self._sizes = [f.stat().st_size for f in files]
        self._done = 0
        self._reader: LogReader | None = None
        self._damages: list[tuple[str, Damage]] = []
        self._missing: list[str] = []
        self._channels: dict[tuple[int, int], SourceChannel] = {}
        self._info: dict[str, Any] | None = None
        for i, f in enumerate(files):
            with LogReader(f) as reader:
                if not reader.has_summary:
                    reader.scan()  # channels of a file without summary: from its records
                if i == 0 and any(
                    c.schema_name == "gaitsym_msgs/msg/SessionInfo"
                    for c in reader.channels.values()
                ):
                    self._info = reader.read_session_info()
                counts = reader.summary_counts or {}
                for cid, ch in sorted(reader.channels.items()):
                    sch = reader.schema(ch.schema_id) or ("", "", b"")
                    self._channels[(i, cid)] = SourceChannel(
                        (i, cid),
                        ch.topic,
                        ch.schema_name,
                        ch.schema_encoding,
                        sch[2],
                        ch.message_encoding,
                        counts.get(cid) if reader.has_summary else reader.counts.get(cid, 0),
                    )

    @property
    def total_bytes(self) -> int:
        return sum(self._sizes)

    @property
    def position(self) -> int:
        return self._done + (self._reader.position if self._reader is not None else 0)

    def session_info(self) -> dict[str, Any] | None:
        return self._info

    @property
    def damage(self) -> Damage | None:
        if not self._damages and not self._missing:
            return None
        if len(self.files) == 1 and not self._missing:
            return self._damages[0][1]
        reasons = [f"{name}: {d.reason}" for name, d in self._damages] + self._missing
        recovered = sum(d.recovered_messages for _, d in self._damages)
        expected = [d.expected_messages for _, d in self._damages]
        skipped: list[SkippedChunk] = [c for _, d in self._damages for c in d.skipped_chunks]
        return Damage(
            reason="; ".join(reasons),
            recovered_messages=recovered,
            expected_messages=None if None in expected else sum(e or 0 for e in expected),
            expected_is_estimate=any(d.expected_is_estimate for _, d in self._damages),
            bytes_read=sum(d.bytes_read for _, d in self._damages),
            file_bytes=sum(d.file_bytes for _, d in self._damages),
            skipped_chunks=tuple(skipped),
        )

    def iter_blocks(self, topics: Iterable[str]) -> Iterator[list[RawBlock]]:
        wanted = set(topics)
        self._damages, self._done = [], 0
        for i, f in enumerate(self.files):
            with LogReader(f) as reader:
                self._reader = reader
                group: list[RawBlock] = []
                chunk = None
                for b in reader.iter_payloads(wanted):
                    channel = self._channels.get((i, b.channel_id))
                    if channel is None:
                        continue
                    if group and b.chunk != chunk:
                        yield group
                        group = []
                    chunk = b.chunk
                    block = RawBlock(channel, b.log_time_ns, b.payloads, b.raw)
                    group.append(block if self._unpack is None else self._unpacked(block))
                if group:
                    yield group
                if reader.damage is not None:
                    self._damages.append((f.name, reader.damage))
                self._reader = None
            self._done += self._sizes[i]

    def _unpacked(self, block: RawBlock) -> RawBlock:
        assert self._unpack is not None
        times = block.log_time_ns.tolist()
        topic = block.channel.topic
        return _block(
            block.channel,
            times,
            [self._unpack(block.payload(i), topic, t) for i, t in enumerate(times)],
        )


def _block(channel: SourceChannel, times: list[int], payloads: list[bytes]) -> RawBlock:
    """A block of messages read one by one: a byte matrix when they share one length (what
    the CDR fast path decodes, as from an MCAP chunk), else the payloads as they are."""
    t = np.array(times, dtype=np.int64)
    width = len(payloads[0])
    if width and all(len(p) == width for p in payloads):
        matrix = np.frombuffer(b"".join(payloads), dtype=np.uint8).reshape(len(payloads), width)
        return RawBlock(channel, t, matrix, None)
    return RawBlock(channel, t, None, tuple(payloads))


def _in_blocks(messages: Iterable[tuple[SourceChannel, int, bytes]]) -> Iterator[list[RawBlock]]:
    """Messages in log order, ``BAG_BLOCK`` at a time: per block one :class:`RawBlock` per
    channel (for the sources read message by message: ROS 1 bags, sqlite3 rosbag2)."""
    groups: dict[tuple[int, int], tuple[SourceChannel, list[int], list[bytes]]] = {}

    def flush() -> list[RawBlock]:
        return [_block(channel, times, payloads) for channel, times, payloads in groups.values()]

    n = 0
    for channel, t, payload in messages:
        _, times, payloads = groups.setdefault(channel.key, (channel, [], []))
        times.append(int(t))
        payloads.append(bytes(payload))
        n += 1
        if n % BAG_BLOCK == 0:
            yield flush()
            groups.clear()
    if groups:
        yield flush()


class _Ros1Bag(Source):
    """What the two readers of ROS 1 ``.bag`` files share."""

    kind = "ros1-bag"
    profile = "ros1"
    library = "rosbag 2.0"
    compression = "bag"


class BagSource(_Ros1Bag):
    """A ROS 1 ``.bag`` file (read with rosbags; messages decoded by mcap-ros1-support)."""

    def __init__(self, path: Path) -> None:
        try:
            from rosbags.rosbag1 import Reader
        except ImportError:
            raise InputError(
                f"{path}: reading ROS 1 .bag files needs rosbags: {ROS1_EXTRA}"
            ) from None
        self.path = path
        self.notes = []
        self._reader = Reader(path)
        self._reader.open()
        self._pos = 0
        self._channels: dict[int, SourceChannel] = {}
        self._by_conn: dict[int, SourceChannel] = {}
        by_topic: dict[tuple[str, str], int] = {}
        for conn in self._reader.connections:
            msgdef = conn.msgdef
            text = getattr(msgdef, "data", msgdef)
            key = (conn.topic, conn.msgtype)
            if key not in by_topic:
                by_topic[key] = len(by_topic)
                self._channels[by_topic[key]] = SourceChannel(
                    (0, by_topic[key]),
                    conn.topic,
                    conn.msgtype,
                    "ros1msg",
                    str(text).encode("utf-8"),
                    "ros1",
                    0,
                )
            self._by_conn[conn.id] = self._channels[by_topic[key]]
        counts: dict[int, int] = {}
        for conn in self._reader.connections:
            k = self._by_conn[conn.id].key[1]
            counts[k] = counts.get(k, 0) + int(conn.msgcount)
        for k, ch in list(self._channels.items()):
            self._channels[k] = dataclasses.replace(ch, message_count=counts.get(k, 0))
        self._by_conn = {
            c.id: self._channels[by_topic[(c.topic, c.msgtype)]] for c in self._reader.connections
        }
        self.time_range: tuple[int, int] | None = (
            int(self._reader.start_time),
            int(self._reader.end_time),
        )

    @property
    def total_bytes(self) -> int:
        return self.path.stat().st_size

    @property
    def position(self) -> int:
        return self._pos

    @property
    def damage(self) -> Damage | None:
        return None

    def iter_blocks(self, topics: Iterable[str]) -> Iterator[list[RawBlock]]:
        wanted = set(topics)
        conns = [c for c in self._reader.connections if c.topic in wanted]
        if not conns:
            return
        total = sum(int(c.msgcount) for c in conns) or 1

        def messages() -> Iterator[tuple[SourceChannel, int, bytes]]:
            for n, (conn, timestamp, data) in enumerate(self._reader.messages(connections=conns)):
                if n % BAG_BLOCK == 0:
                    self._pos = int(self.total_bytes * n / total)
                yield self._by_conn[conn.id], timestamp, data

        yield from _in_blocks(messages())
        self._pos = self.total_bytes

    def close(self) -> None:
        self._reader.close()
        super().close()


class _CutBag(Exception):
    pass


class BagScanSource(_Ros1Bag):
    """A ROS 1 bag that rosbags cannot open (cut while recording: no index), read by
    scanning its records in order (what ``rosbag reindex`` does): every message before the
    first record cut short is kept and the rest is reported as damage."""

    _HEAD = b"#ROSBAG V2.0\n"

    def __init__(self, path: Path, why: str) -> None:
        self.path = path
        self.notes = [f"{path.name}: rosbags cannot open it ({why}): its records were scanned"]
        self._why = why
        self._pos = 0
        self._size = path.stat().st_size
        self._channels: dict[int, SourceChannel] = {}
        self._conn: dict[int, int] = {}  # bag connection id -> channel key
        self._damage: Damage | None = None
        counts: dict[int, int] = {}
        self.time_range: tuple[int, int] | None = None
        for conn, t, _ in self._messages(discover=True):
            key = self._conn[conn]
            counts[key] = counts.get(key, 0) + 1
            lo, hi = self.time_range or (t, t)
            self.time_range = (min(lo, t), max(hi, t))
        for k, ch in list(self._channels.items()):
            self._channels[k] = dataclasses.replace(ch, message_count=counts.get(k, 0))

    @staticmethod
    def _fields(buf: bytes) -> dict[str, bytes]:
        out, pos = {}, 0
        while pos + 4 <= len(buf):
            n = int.from_bytes(buf[pos : pos + 4], "little")
            item = buf[pos + 4 : pos + 4 + n]
            if len(item) < n or b"=" not in item:
                raise _CutBag("malformed record header")
            name, _, value = item.partition(b"=")
            out[name.decode("ascii", "replace")] = value
            pos += 4 + n
        return out

    def _records(
        self, data: bytes, pos: int, end: int
    ) -> Iterator[tuple[dict[str, bytes], bytes, int]]:
        while pos < end:
            if pos + 4 > end:
                raise _CutBag(f"cut inside a record header at byte {pos}")
            hlen = int.from_bytes(data[pos : pos + 4], "little")
            if pos + 4 + hlen + 4 > end:
                raise _CutBag(f"cut inside a record at byte {pos}")
            header = self._fields(data[pos + 4 : pos + 4 + hlen])
            dlen = int.from_bytes(data[pos + 4 + hlen : pos + 8 + hlen], "little")
            if pos + 8 + hlen + dlen > end:
                if header.get("op") == b"\x05" and header.get("compression", b"none") == b"none":
                    # an uncompressed chunk cut short: its records up to the cut are intact
                    yield header, data[pos + 8 + hlen : end], end
                raise _CutBag(f"cut inside a record at byte {pos}")
            yield header, data[pos + 8 + hlen : pos + 8 + hlen + dlen], pos + 8 + hlen + dlen
            pos += 8 + hlen + dlen

    def _connection(self, header: dict[str, bytes], data: bytes) -> None:
        conn = int.from_bytes(header["conn"], "little")
        if conn in self._conn:
            return
        info = self._fields(data)
        topic = header.get("topic", info.get("topic", b"")).decode()
        msgtype = info.get("type", b"").decode()
        key = next(
            (k for k, c in self._channels.items() if (c.topic, c.schema_name) == (topic, msgtype)),
            len(self._channels),
        )
        if key not in self._channels:
            self._channels[key] = SourceChannel(
                (0, key), topic, msgtype, "ros1msg", info.get("message_definition", b""), "ros1", 0
            )
        self._conn[conn] = key

    def _messages(self, discover: bool = False) -> Iterator[tuple[int, int, bytes]]:
        """(connection, log time ns, payload) of every intact message, in file order."""
        data = self.path.read_bytes()
        recovered, reason = 0, ""
        pos = good = len(self._HEAD)
        try:
            for header, body, after in self._records(data, pos, len(data)):
                op = header.get("op", b"\0")[0]
                if op == 0x07:
                    self._connection(header, body)
                elif op == 0x05:
                    chunk = self._chunk(header, body)
                    for h, b, _ in self._records(chunk, 0, len(chunk)):
                        o = h.get("op", b"\0")[0]
                        if o == 0x07:
                            self._connection(h, b)
                        elif o == 0x02:
                            recovered += 1
                            yield self._message(h, b)
                elif op == 0x02:
                    recovered += 1
                    yield self._message(header, body)
                self._pos = good = after
        except (_CutBag, KeyError, ValueError, OSError) as exc:
            reason = str(exc) or type(exc).__name__
        self._pos = self._size
        self._damage = Damage(
            reason=f"ROS 1 bag without a readable index ({self._why})"
            + (f"; {reason}" if reason else ""),
            recovered_messages=recovered,
            expected_messages=None,
            expected_is_estimate=True,
            bytes_read=good,
            file_bytes=self._size,
        )

    def _chunk(self, header: dict[str, bytes], body: bytes) -> bytes:
        compression = header.get("compression", b"none").decode()
        if compression == "none":
            return body
        if compression == "bz2":
            import bz2

            return bz2.decompress(body)
        if compression == "lz4":
            import lz4.frame

            return bytes(lz4.frame.decompress(body))
        raise _CutBag(f"unknown chunk compression {compression!r}")

    @staticmethod
    def _message(header: dict[str, bytes], body: bytes) -> tuple[int, int, bytes]:
        conn = int.from_bytes(header["conn"], "little")
        t = header["time"]
        return (
            conn,
            int.from_bytes(t[:4], "little") * 1_000_000_000 + int.from_bytes(t[4:8], "little"),
            body,
        )

    @property
    def total_bytes(self) -> int:
        return self._size

    @property
    def position(self) -> int:
        return self._pos

    @property
    def damage(self) -> Damage | None:
        return self._damage

    def iter_blocks(self, topics: Iterable[str]) -> Iterator[list[RawBlock]]:
        wanted = {k for k, c in self._channels.items() if c.topic in set(topics)}
        yield from _in_blocks(
            (self._channels[key], t, payload)
            for conn, t, payload in self._messages()
            if (key := self._conn.get(conn)) in wanted
        )


class Sqlite3Source(Source):
    """A rosbag2 folder in sqlite3 storage (ROS 2 Humble's default), its ``.db3`` splits read
    in order with Python's sqlite3 module, the messages of the wanted topics in log-time order.

    The message definitions are the bag's own (rosbag2 schema 4 and later: ROS 2 Iron on).
    An older bag stores none: the standard message types' definitions then come from
    rosbags' type store of the bag's ROS 2 distribution (``pip install 'gaitsym[ros1]'``), said
    in its ``notes``; a type it does not know (a lab's own message) cannot be decoded.
    """

    kind = "rosbag2-sqlite3"
    profile = "ros2"
    compression = "none"

    def __init__(self, path: Path, files: list[Path], notes: list[str] | None = None) -> None:
        import sqlite3

        self.path, self.files, self.notes = path, files, list(notes or [])
        self._sizes = [f.stat().st_size for f in files]
        self._pos = 0
        self._missing: list[str] = []
        self._dbs: list[Any] = []
        self._topic_ids: list[dict[int, SourceChannel]] = []
        self._file_counts: list[dict[int, int]] = []  # per split: topic id -> messages
        found: dict[tuple[str, str], SourceChannel] = {}
        stats: dict[tuple[str, str], tuple[int, int, int]] = {}  # count, first, last
        ids: list[dict[int, tuple[str, str]]] = []
        self.schema_version: int | None = None
        self.ros_distro: str | None = None
        for f in files:
            try:
                db = sqlite3.connect(f"{f.resolve().as_uri()}?mode=ro", uri=True)
                self._dbs.append(db)
                tables = {r[0] for r in db.execute("SELECT name FROM sqlite_master")}
                if not {"topics", "messages"} <= tables:
                    raise InputError(
                        f"{f}: not a rosbag2 sqlite3 split (no topics and messages tables)"
                    )
                if "schema" in tables:
                    row = db.execute("SELECT * FROM schema").fetchone()
                    if row:
                        self.schema_version, self.ros_distro = (
                            int(row[0]),
                            (str(row[1]) if len(row) > 1 else None),
                        )
                defs: dict[str, tuple[str, str]] = {}
                if "message_definitions" in tables:
                    for typ, enc, text in db.execute(
                        "SELECT topic_type, encoding, encoded_message_definition "
                        "FROM message_definitions"
                    ):
                        defs[typ] = (enc, text)
                counts = {
                    tid: (n, lo, hi)
                    for tid, n, lo, hi in db.execute(
                        "SELECT topic_id, COUNT(*), MIN(timestamp), MAX(timestamp) "
                        "FROM messages GROUP BY topic_id"
                    )
                }
                here: dict[int, tuple[str, str]] = {}
                for tid, name, typ, fmt in db.execute(
                    "SELECT id, name, type, serialization_format FROM topics ORDER BY id"
                ):
                    key = (name, typ)
                    if key not in found:
                        enc, text = defs.get(typ) or self._store_definition(typ)
                        found[key] = SourceChannel(
                            (0, len(found)), name, typ, enc, text.encode("utf-8"), fmt
                        )
                    here[tid] = key
                    if tid in counts:
                        n, lo, hi = counts[tid]
                        c0, lo0, hi0 = stats.get(key, (0, lo, hi))
                        stats[key] = (c0 + n, min(lo0, lo), max(hi0, hi))
                ids.append(here)
                self._file_counts.append({tid: c[0] for tid, c in counts.items()})
            except sqlite3.DatabaseError as exc:
                self.close()
                raise InputError(
                    f"{f}: not a readable sqlite3 database ({exc}); check the file (is the "
                    "bag complete?)"
                ) from None
            except BaseException:
                self.close()
                raise
        self._channels = {
            key: dataclasses.replace(ch, message_count=stats.get(key, (0,))[0])
            for key, ch in found.items()
        }
        distro = f", ROS 2 {self.ros_distro}" if self.ros_distro else ""
        self.library = f"rosbag2 sqlite3 (schema {self.schema_version}{distro})"
        self._topic_ids = [{tid: self._channels[k] for tid, k in m.items()} for m in ids]
        self.channel_times = {self._channels[k].key: (lo, hi) for k, (_, lo, hi) in stats.items()}
        times = list(self.channel_times.values())
        self.time_range: tuple[int, int] | None = (
            (min(t[0] for t in times), max(t[1] for t in times)) if times else None
        )

    def _store_definition(self, type_name: str) -> tuple[str, str]:
        """(encoding, text) of a type the bag has no definition of, from rosbags' type store."""
        try:
            from rosbags.typesys import Stores, get_typestore
        except ImportError:
            self.close()
            raise InputError(
                f"{self.path}: the bag stores no message definitions (recorded before ROS 2 "
                f"Iron); gaitsym takes the standard types' definitions from rosbags: {ROS1_EXTRA}"
            ) from None
        distro = (self.ros_distro or "humble").upper()
        store = get_typestore(getattr(Stores, f"ROS2_{distro}", Stores.LATEST))
        try:
            text, _ = store.generate_msgdef(type_name, ros_version=2)
        except Exception:  # not a standard type (rosbags raises its own TypesysError)
            self._note(
                f"{self.path}: no definition of {type_name} (the bag stores none, and it is "
                "not a standard ROS 2 type): its topics cannot be decoded"
            )
            return "ros2msg", ""
        self._note(
            f"{self.path}: the bag stores no message definitions (recorded before ROS 2 Iron): "
            f"the standard types' definitions were taken from rosbags' ROS 2 {distro.lower()} "
            "type store"
        )
        return "ros2msg", text

    def _note(self, text: str) -> None:
        if text not in self.notes:
            self.notes.append(text)

    @property
    def total_bytes(self) -> int:
        return sum(self._sizes)

    @property
    def position(self) -> int:
        return self._pos

    @property
    def damage(self) -> Damage | None:
        if not self._missing:
            return None
        read = sum(ch.message_count or 0 for ch in self._channels.values())
        return Damage(
            "; ".join(self._missing), read, None, False, self.total_bytes, self.total_bytes
        )

    def iter_blocks(self, topics: Iterable[str]) -> Iterator[list[RawBlock]]:
        wanted = set(topics)
        unpack = self._unpack

        def messages() -> Iterator[tuple[SourceChannel, int, bytes]]:
            done = 0
            for db, size, channel_of, counts in zip(
                self._dbs, self._sizes, self._topic_ids, self._file_counts
            ):
                tids = sorted(t for t, ch in channel_of.items() if ch.topic in wanted)
                total = sum(counts.get(t, 0) for t in tids) or 1
                if tids:
                    rows = db.execute(
                        "SELECT topic_id, timestamp, data FROM messages WHERE topic_id IN "
                        f"({','.join('?' * len(tids))}) ORDER BY timestamp, id",
                        tids,
                    )
                    for n, (tid, t, data) in enumerate(rows):
                        if n % BAG_BLOCK == 0:
                            self._pos = done + int(size * n / total)
                        channel = channel_of[tid]
                        if unpack is not None:
                            data = unpack(data, channel.topic, t)
                        yield channel, t, data
                done += size
                self._pos = done

        yield from _in_blocks(messages())

    def close(self) -> None:
        for db in self._dbs:
            db.close()
        self._dbs = []
        super().close()


@dataclass
class Rosbag2Folder:
    """What metadata.yaml (or, without it, the file names) says of a rosbag2 folder."""

    files: list[Path]
    """The split files in order (present ones)."""
    missing: list[str]
    """Split files listed in metadata.yaml that the folder lacks."""
    notes: list[str]
    storage: str
    """``mcap`` or ``sqlite3``."""
    compression: str | None = None
    """``file`` (split files compressed whole) or ``message`` (each payload), else None."""


def rosbag2_folder(folder: Path) -> Rosbag2Folder:
    """What a rosbag2 folder holds, from its metadata.yaml (or, without one, its file names);
    InputError for a storage or compression gaitsym does not read, or no split files."""
    meta = folder / "metadata.yaml"
    notes: list[str] = []
    if meta.is_file():
        import yaml

        try:
            info = yaml.safe_load(meta.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
        except Exception as exc:
            raise InputError(
                f"{meta}: not a rosbag2 metadata file ({type(exc).__name__}: {exc})"
            ) from None
        storage = str(info.get("storage_identifier", "mcap"))
        if storage not in ("mcap", "sqlite3"):
            raise InputError(
                f"{folder}: a rosbag2 folder stored as {storage!r}; gaitsym reads MCAP and "
                "sqlite3 storage: convert it with `ros2 bag convert` (storage_id: mcap)"
            )
        fmt = str(info.get("compression_format") or "")
        mode = str(info.get("compression_mode") or "").lower()
        compression = mode if fmt and mode in ("file", "message") else None
        if compression and fmt not in _zstd.FORMATS:
            raise InputError(
                f"{folder}: compressed with {fmt!r} (compression_mode {mode.upper()}); gaitsym "
                f"undoes rosbag2's {', '.join(_zstd.FORMATS)} compression: convert the bag "
                "without compression (`ros2 bag convert`)"
            )
        listed = [str(p) for p in info.get("relative_file_paths") or []]
        # rosbag2's compression writer of ROS 2 Foxy put the bag folder's name in front
        # (ros2/rosbag2#794): a listed path is looked for as it is, then by its name
        found = {
            p: next((f for f in (folder / p, folder / Path(p).name) if f.is_file()), None)
            for p in listed
        }
        files = [f for f in found.values() if f is not None]
        missing = [p for p, f in found.items() if f is None]
    else:
        storage = (
            "mcap" if any(folder.glob("*.mcap")) or any(folder.glob("*.mcap.zstd")) else "sqlite3"
        )
        suffix = ".mcap" if storage == "mcap" else ".db3"
        # with file compression, the splits closed before the recording stopped are .zstd
        # (a .zstd beside its uncompressed split is one whose compression was cut short)
        plain = list(folder.glob(f"*{suffix}"))
        packed = [f for f in folder.glob(f"*{suffix}.zstd") if f.with_suffix("") not in plain]
        files = sorted(plain + packed, key=_split_index)
        compression = "file" if any(f.suffix == ".zstd" for f in files) else None
        missing = []
        if files:
            notes.append(
                f"{folder} has no metadata.yaml (a recording that did not close?): its "
                f"{len(files)} {suffix} files were read in the order of their split index"
            )
    if not files:
        raise InputError(
            f"{folder}: no .mcap or .db3 split files found; give a rosbag2 folder "
            "(metadata.yaml and its split files), an .mcap file or a ROS 1 .bag"
        )
    return Rosbag2Folder(files, missing, notes, storage, compression)


def _decompressed(bag: Rosbag2Folder, folder: Path) -> tempfile.TemporaryDirectory[str]:
    """Decompress a bag's whole-file-compressed splits (``*.zstd``) into a temporary folder,
    which ``bag.files`` then points into; the folder (removed when it is cleaned up or
    garbage-collected)."""
    scratch = tempfile.TemporaryDirectory(prefix="gaitsym-rosbag2-")
    try:
        unpacked, total = [], 0
        for f in bag.files:
            if f.suffix != ".zstd":  # rosbag2 compresses a split once it is closed
                unpacked.append(f)
                continue
            dst = Path(scratch.name) / f.stem
            total += _zstd.decompress_file(f, dst)
            unpacked.append(dst)
    except BaseException:
        scratch.cleanup()
        raise
    n = sum(f.suffix == ".zstd" for f in bag.files)
    bag.files = unpacked
    bag.notes.append(
        f"{folder}: {n} of its {len(unpacked)} split files are compressed whole (zstd); they "
        f"were decompressed ({total / 1e6:.1f} MB) into a temporary folder, removed when the "
        "log is closed"
    )
    return scratch


def _split_index(p: Path) -> tuple[int, str]:
    m = re.search(r"_(\d+)\.(mcap|db3)(\.zstd)?$", p.name)
    return (int(m.group(1)) if m else -1, p.name)


def open_source(path: str | os.PathLike) -> Source:
    """The recording at ``path``: an MCAP file, a rosbag2 folder (MCAP or sqlite3 storage,
    uncompressed or compressed by rosbag2 with zstd, per file or per message) or a ROS 1
    ``.bag`` file. Close it (or use it as a context manager): a bag whose split files are
    compressed whole is read from a temporary decompressed copy, removed on closing."""
    p = Path(path)
    if p.is_dir():
        bag = rosbag2_folder(p)
        scratch = _decompressed(bag, p) if bag.compression == "file" else None
        try:
            kind = McapSource if bag.storage == "mcap" else Sqlite3Source
            source: McapSource | Sqlite3Source = kind(p, bag.files, bag.notes)
        except BaseException:
            if scratch is not None:
                scratch.cleanup()
            raise
        source._rosbag2_compression(bag.compression, scratch)
        if bag.missing:
            source.missing(bag.missing)
        return source
    if not p.exists():
        raise InputError(
            f"{p}: no such file or folder; give an MCAP log, a rosbag2 folder or a ROS 1 .bag"
        )
    with open(p, "rb") as f:
        head = f.read(13)
    if head.startswith(b"#ROSBAG V2.0"):
        try:
            return BagSource(p)
        except InputError:
            raise
        except Exception as exc:  # rosbags refuses a bag without its index (cut)
            return BagScanSource(p, str(exc) or type(exc).__name__)
    return McapSource(p, [p])


# ---------------------------------------------------------------------- decoding
@dataclass(frozen=True)
class FieldRequest:
    """A value wanted from every message of a topic: ``kind`` "quaternion" (x, y, z, w) or
    "number" at ``path``; ``joint`` picks the element of an array field by the message's
    ``name`` list (``sensor_msgs/JointState``). ``key`` names the request in errors."""

    key: str
    path: PathT
    kind: str
    joint: str | None = None


@dataclass
class TopicSamples:
    """Decoded values of one block: ``stamp_ns`` per message and ``values[key]`` per request
    (float64; (n, 4) x, y, z, w for a quaternion)."""

    topic: str
    log_time_ns: np.ndarray
    stamp_ns: np.ndarray
    values: dict[str, np.ndarray]


@dataclass
class DecodeStats:
    """How a channel was decoded (for the replay's report)."""

    fast: int = 0
    generic: int = 0
    stamp: str = ""
    notes: list[str] = field(default_factory=list)


def _ros1_decoder(name: str, text: str) -> Callable[[bytes], Any]:
    """mcap-ros1-support's decoder of ROS 1 message ``name`` (definition ``text``)."""
    try:
        from mcap.records import Schema
        from mcap_ros1.decoder import DecoderFactory
    except ImportError:
        raise InputError(
            f"ros1-encoded messages ({name}) need mcap-ros1-support: {ROS1_EXTRA}"
        ) from None
    try:
        schema = Schema(id=1, name=name, encoding="ros1msg", data=text.encode("utf-8"))
        decoder = DecoderFactory().decoder_for("ros1", schema)
    except Exception as exc:
        raise InputError(f"mcap-ros1-support cannot parse schema {name!r}: {exc}") from None
    if decoder is None:
        raise InputError(f"mcap-ros1-support cannot decode schema {name!r}")
    return decoder


def first_messages(source: Source, topics: Iterable[str]) -> dict[str, Any]:
    """The first message of each topic, decoded by the generic decoder (for suggestions)."""
    wanted = set(topics)
    out: dict[str, Any] = {}
    decoders: dict[tuple[int, int], Callable[[bytes], Any] | None] = {}
    for group in source.iter_blocks(wanted):
        for block in group:
            topic = block.channel.topic
            if topic in out or not len(block):
                continue
            key = block.channel.key
            if key not in decoders:
                try:
                    decoders[key] = ChannelDecoder(block.channel, []).generic
                except InputError:
                    decoders[key] = None
            fn = decoders[key]
            if fn is not None:
                try:
                    out[topic] = fn(block.payload(0))
                except Exception:
                    continue
        if set(out) >= wanted:
            break
    return out


class ChannelDecoder:
    """Decode one channel's blocks into :class:`TopicSamples` (see the module docstring).

    ``stamp``: one of :data:`STAMPS` or a field path to a time. Raises
    :class:`FieldPathError` (wrapped by the caller with its key) for a path that does not fit
    the message and InputError for a channel that cannot be decoded at all.
    """

    def __init__(
        self, channel: SourceChannel, requests: list[FieldRequest], stamp: str = "auto"
    ) -> None:
        self.channel = channel
        self.requests = requests
        self.stats = DecodeStats()
        enc = channel.message_encoding
        self._defs: dict[str, _schema.MessageDef] | None = None
        self._generic: Callable[[bytes], Any] | None = None
        self._generic_error: str | None = None
        self._layout: PayloadLayout | None = None
        self._verified = False
        self._fast_ok = True
        self._auto_stamp = stamp == "auto"
        self._stamp_checked = False
        self._joint_index: dict[tuple[str, ...], dict[str, int]] = {}
        name = channel.schema_name
        if enc == "cdr":
            if channel.schema_encoding != "ros2msg":
                raise InputError(
                    f"topic {channel.topic}: schema encoding {channel.schema_encoding!r} "
                    "(gaitsym decodes CDR with ros2msg schemas)"
                )
            text = schema_text(name, channel.schema_data)
            self._defs = _schema.parse_definition(_schema.normalize_name(name), text)
            try:
                self._generic = ros2_decoder(name, text)
            except InputError as exc:
                self._generic_error = str(exc)
        elif enc == "ros1":
            text = channel.schema_data.decode("utf-8", errors="replace")
            self._defs = _schema.parse_definition(_schema.normalize_name(name), text)
            self._generic = _ros1_decoder(name.replace("/msg/", "/"), text)
        elif enc == "json":
            self._generic = lambda data: json.loads(data)
        else:
            raise InputError(
                f"topic {channel.topic}: message encoding {enc!r}; gaitsym decodes cdr (ROS 2), "
                "ros1 and json"
            )
        self._type = _schema.normalize_name(name) if self._defs is not None else name
        for r in requests:
            try:
                self._check(r)
            except FieldPathError as exc:
                raise FieldPathError(str(exc), r.key, exc.part) from None
        try:
            self._stamp_path = self._stamp_spec(stamp)
        except FieldPathError as exc:
            raise FieldPathError(str(exc), requests[0].key if requests else None, "stamp") from None

    @property
    def generic(self) -> Callable[[bytes], Any] | None:
        """The per-message decoder (mcap-ros2-support, mcap-ros1-support or JSON)."""
        return self._generic

    # ------------------------------------------------------------ validation
    def _check(self, r: FieldRequest) -> None:
        if self._defs is None:
            return  # json: checked on the first message
        res = resolve_path(self._defs, self._type, r.path)
        if r.kind == "quaternion":
            if res.kind != "quaternion":
                found = quaternion_paths(self._defs, self._type)
                hint = (
                    f"; quaternion fields here: {', '.join(format_path(p) for p in found)}"
                    if found
                    else "; this message has no quaternion field"
                )
                raise FieldPathError(
                    f"{format_path(r.path)} of {self._type} is a {res.kind} ({res.type}), "
                    f"not a quaternion{hint}"
                )
            return
        if r.joint is not None:
            names = next((f for f in self._defs[self._type].fields if f.name == "name"), None)
            if names is None or not names.is_string or names.array is None:
                raise FieldPathError(
                    f"a joint is given but {self._type} has no 'name' list to pick it from",
                    part="joint",
                )
            if res.kind != "array" or len(r.path) != 1:
                raise FieldPathError(
                    f"with a joint, the field must be an array beside 'name' (e.g. position); "
                    f"{format_path(r.path)} is a {res.kind}"
                )
            return
        if res.kind == "array":
            raise FieldPathError(
                f"{format_path(r.path)} is an array: index it, e.g. {format_path(r.path)}[0]"
                + (", or give a joint" if self._type == "sensor_msgs/msg/JointState" else "")
            )
        if res.kind != "number":
            raise FieldPathError(
                f"{format_path(r.path)} of {self._type} is a {res.kind} ({res.type}), not a number"
            )

    def _stamp_spec(self, stamp: str) -> PathT | None:
        if stamp == "log_time":
            self.stats.stamp = "log_time"
            return None
        if stamp in ("auto", "header"):
            candidates: list[PathT] = [("header", "stamp"), ("timestamp",)]
            if self._defs is not None:
                for c in candidates:
                    try:
                        if resolve_path(self._defs, self._type, c).kind == "time":
                            self.stats.stamp = format_path(c)
                            return c
                    except FieldPathError:
                        continue
                if stamp == "header":
                    raise FieldPathError(f"{self._type} has no header.stamp")
                self.stats.stamp = "log_time"
                return None
            self.stats.stamp = "auto"  # json: decided on the first message
            return ("header", "stamp")
        path = parse_field_path(stamp)
        if self._defs is not None:
            res = resolve_path(self._defs, self._type, path)
            if res.kind != "time":
                raise FieldPathError(f"stamp {stamp!r} is a {res.kind}, not a time")
        self.stats.stamp = format_path(path)
        return path

    # ------------------------------------------------------------ decoding
    def decode(self, block: RawBlock) -> TopicSamples:
        """Decode one block (fast path where the layout allows, generic elsewhere)."""
        n = len(block)
        values = {
            r.key: np.full((n, 4) if r.kind == "quaternion" else n, np.nan) for r in self.requests
        }
        stamps = block.log_time_ns.copy()
        done = np.zeros(n, dtype=bool)
        if (
            self.channel.message_encoding == "cdr"
            and self._fast_ok
            and block.payloads is not None
            and n
        ):
            done = self._fast(block.payloads, values, stamps)
        rest = np.flatnonzero(~done)
        if rest.size:
            self._generic_rows(block, rest, values, stamps)
        if not self._stamp_checked and n:
            self._stamp_checked = True
            if self._auto_stamp and self._stamp_path is not None and not stamps.any():
                self.stats.notes.append(
                    f"{self.channel.topic}: {self.stats.stamp} is 0 (not set by the driver): "
                    "log times used"
                )
                self._stamp_path = None
                self.stats.stamp = "log_time"
                stamps = block.log_time_ns.copy()
        self.stats.fast += int(done.sum())
        self.stats.generic += int(rest.size)
        return TopicSamples(self.channel.topic, block.log_time_ns, stamps, values)

    def _fast(self, payloads: np.ndarray, values: dict[str, np.ndarray], stamps: np.ndarray):
        assert self._defs is not None
        layout = self._layout
        if layout is None or not layout.matching(payloads[:1]).all():
            layout = PayloadLayout.walk(self._defs, self._type, payloads[0])
            if layout is None:
                return np.zeros(len(payloads), dtype=bool)
            self._layout = layout
        rows = layout.matching(payloads)
        sel = payloads if rows.all() else np.ascontiguousarray(payloads[rows])
        if not len(sel):
            return rows
        columns: dict[str, np.ndarray] = {}
        for r in self.requests:
            columns[r.key] = self._columns(layout, sel, r)
        stamp = None
        if self._stamp_path is not None:
            sec = layout.column(sel, (*self._stamp_path, "sec")).astype(np.int64)
            nsec = layout.column(sel, (*self._stamp_path, "nanosec")).astype(np.int64)
            stamp = sec * 1_000_000_000 + nsec
        if not self._verified:
            self._verify(sel[0].tobytes(), columns, stamp)
            self._verified = True
            if self._layout is None:  # the check failed: generic from now on
                return np.zeros(len(payloads), dtype=bool)
        for key, col in columns.items():
            values[key][rows] = col
        if stamp is not None:
            stamps[rows] = stamp
        return rows

    def _columns(self, layout: PayloadLayout, sel: np.ndarray, r: FieldRequest) -> np.ndarray:
        if r.kind == "quaternion":
            return np.stack(
                [layout.column(sel, (*r.path, c)).astype(np.float64) for c in "xyzw"], axis=1
            )
        path, index = r.path, None
        if r.joint is not None:
            ordered: list[str] = []
            while ("name", len(ordered)) in layout.strings:
                ordered.append(layout.strings[("name", len(ordered))])
            if r.joint not in ordered:
                raise FieldPathError(
                    f"joint {r.joint!r} is not in the {self._type} names "
                    f"({', '.join(ordered) or 'none'})",
                    r.key,
                    "joint",
                )
            index = ordered.index(r.joint)
        elif path not in layout.leaves and isinstance(path[-1], int):
            path, index = path[:-1], int(path[-1])
        leaf = layout.leaves.get(path)
        if leaf is None:
            raise FieldPathError(f"{format_path(r.path)} is not in the message", r.key)
        if index is not None and index >= leaf.count:
            raise FieldPathError(
                f"{format_path(r.path)}: the message holds {leaf.count} element(s) in "
                f"{format_path(path)}" + (f" for joint {r.joint!r}" if r.joint else ""),
                r.key,
                "joint" if r.joint else "field",
            )
        return layout.column(sel, path, index).astype(np.float64)

    def _verify(self, payload: bytes, columns: dict[str, np.ndarray], stamp) -> None:
        """Check the first fast decode of the channel against the generic decoder."""
        if self._generic is None:
            return
        msg = self._generic(payload)
        values = {r.key: self._value(msg, r) for r in self.requests}
        same = all(
            np.array_equal(
                np.asarray(values[k], float), np.asarray(columns[k][0], float), equal_nan=True
            )
            for k in values
        )
        if stamp is not None and self._stamp_path is not None:
            same = same and time_ns(_get(msg, self._stamp_path)) == int(stamp[0])
        if not same:
            self._layout = None
            self.stats.notes.append(
                f"{self.channel.topic}: the fast decoder disagreed with mcap-ros2-support on the "
                "first message; decoded message by message"
            )
            self._fast_ok = False

    def _value(self, msg: Any, r: FieldRequest) -> Any:
        try:
            v = _get(msg, r.path)
        except (AttributeError, KeyError, IndexError, TypeError):
            raise FieldPathError(f"{format_path(r.path)} is not in the message", r.key) from None
        if r.kind == "quaternion":
            try:
                return [float(_field(v, c)) for c in "xyzw"]
            except (KeyError, TypeError, ValueError):
                raise FieldPathError(
                    f"{format_path(r.path)} is not a quaternion (x, y, z, w)", r.key
                ) from None
        if r.joint is not None:
            names = tuple(_get(msg, ("name",)))
            index = self._joint_index.setdefault(names, {n: i for i, n in enumerate(names)})
            if r.joint not in index:
                raise FieldPathError(
                    f"joint {r.joint!r} is not in the {self._type} names "
                    f"({', '.join(names) or 'none'})",
                    r.key,
                    "joint",
                )
            try:
                v = v[index[r.joint]]
            except (IndexError, TypeError):
                return float("nan")
        try:
            return float(v)
        except (TypeError, ValueError):
            raise FieldPathError(
                f"{format_path(r.path)} is not a number ({type(v).__name__})", r.key
            ) from None

    def _generic_rows(
        self, block: RawBlock, rows: np.ndarray, values: dict[str, np.ndarray], stamps: np.ndarray
    ) -> None:
        if self._generic is None:
            raise InputError(f"topic {self.channel.topic}: {self._generic_error}")
        decode = self._generic
        for i in rows.tolist():
            try:
                msg = decode(block.payload(i))
            except Exception as exc:
                raise InputError(
                    f"topic {self.channel.topic}: message {i} of a block cannot be decoded "
                    f"({type(exc).__name__}: {exc})"
                ) from None
            for r in self.requests:
                values[r.key][i] = self._value(msg, r)
            if self._stamp_path is not None:
                if self.stats.stamp == "auto":  # json, first message
                    self._stamp_path = self._json_stamp(msg)
                    if self._stamp_path is None:
                        continue
                stamps[i] = time_ns(_get(msg, self._stamp_path))

    def _json_stamp(self, msg: Any) -> PathT | None:
        for c in (("header", "stamp"), ("timestamp",)):
            try:
                time_ns(_get(msg, c))
            except (KeyError, TypeError, AttributeError, IndexError, ValueError):
                continue
            self.stats.stamp = format_path(c)
            return c
        self.stats.stamp = "log_time"
        return None
