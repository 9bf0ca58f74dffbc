"""Write gaitsym session logs: MCAP, ROS 2 CDR messages, zstd chunks, summary and CRCs.

:class:`Recorder` is the only writer. Messages are encoded with the vectorised fixed-layout
encoder of :mod:`gaitsym.logs.cdr` (byte-identical to mcap-ros2-support's serialiser; the
variable-size SessionInfo goes through mcap-ros2-support itself). The MCAP container is
written here rather than through ``mcap.writer.Writer`` because that writer builds every
message record in Python (several microseconds each); here a whole batch of message
records, their chunking and their message indexes are numpy operations. Every other
record (header, schema, channel, chunk, chunk index, statistics, summary offsets, footer)
is serialised by the ``mcap`` package's own record classes. The files are checked in the
tests with ``mcap``'s reader (CRCs validated), with mcap-ros2-support and with ``rosbags``.

Layout of a file::

    magic  Header(profile "ros2")  Schema*  Channel*        (outside chunks: a damaged
    [Chunk  MessageIndex*]*                                   first chunk loses no channel)
    DataEnd  Schema* Channel* Statistics ChunkIndex* SummaryOffset*  Footer  magic

Durability: a live recording writes directly to ``path``. A chunk is closed when it holds
``chunk_size`` bytes or spans ``chunk_duration_ns`` of log time (1 s by default); each closed
chunk is written and flushed (and fsync'ed with ``fsync=True``), so power loss costs at most
the open chunk and the tolerant reader recovers everything before it. Offline tools pass
``atomic=True``: the file is written as ``<path>.partial`` and renamed over ``path`` only
when complete, so an interrupted conversion never leaves a file that looks finished.

Determinism: no wall-clock value is written anywhere. log_time and publish_time are the
message's ``stamp_ns``; the MCAP sequence is the message's index on its channel; the
library string is ``gaitsym <version>``. The same calls give byte-identical files.
"""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from mcap.data_stream import RecordBuilder
from numpy.lib.stride_tricks import as_strided

from gaitsym.errors import InputError
from gaitsym.logs import schema as _schema, topics as _topics
from gaitsym.logs.cdr import CDR_LE_HEADER, FixedLayout, TemplateLayout
from gaitsym.logs.records import MAGIC, OP_MESSAGE, OP_MESSAGE_INDEX, RECORD_HEAD

_OP_MESSAGE, _OP_MESSAGE_INDEX = OP_MESSAGE, OP_MESSAGE_INDEX
_HEAD = RECORD_HEAD.itemsize
_MAX_TIME = np.iinfo(np.uint64).max

#: SessionInfo fields a recorder requires (the rest default to "" / 0).
REQUIRED_SESSION_FIELDS = (
    "subject",
    "condition",
    "protocol_phase",
    "impaired_side",
    "controller_config_toml",
)


@dataclass(frozen=True)
class RecordingStats:
    """What a recorder wrote (after close): the ``path``, ``message_counts`` per topic, the
    ``chunk_count`` and the ``file_bytes``."""

    path: str
    message_counts: dict[str, int]
    chunk_count: int
    file_bytes: int


class _Channel:
    def __init__(self, channel_id: int, topic: str, type_name: str, text: str) -> None:
        self.id = channel_id
        self.topic = topic
        self.type_name = type_name
        defs = _schema.parse_definition(type_name, text)
        self.layout = FixedLayout.from_definitions(defs, type_name)
        self.struct = self.layout.struct() if self.layout is not None else None
        # mcap-ros2-support encoder for variable-size messages, built on first use
        self.encoder: Callable[[Any], bytes] | None = None
        self.text = text
        self.count = 0


_INT32_SECONDS_NS = (-(2**31) * 1_000_000_000, 2**31 * 1_000_000_000)
"""The stamps builtin_interfaces/Time (int32 seconds) can hold: [1901-12-13, 2038-01-19)."""


def _check_joint_stamps(stamps_ns: np.ndarray) -> None:
    """InputError when a stamp cannot be a /joint_states header stamp (int32 seconds)."""
    low, high = _INT32_SECONDS_NS
    bad = (stamps_ns < low) | (stamps_ns >= high)
    if bad.any():
        raise InputError(
            f"stamp_ns {int(stamps_ns[bad][0])} is outside the int32 seconds of the "
            "/joint_states header (1901-12-13 to 2038-01-19); record with joint_state_every=0 "
            "to leave /joint_states out"
        )


def _joint_state_template() -> TemplateLayout:
    """/joint_states: header (stamp slots, frame ""), fixed names, positions, no vel/effort."""
    tpl = TemplateLayout("sensor_msgs/msg/JointState")
    tpl.slot("sec", "int32").slot("nanosec", "uint32").string("")
    tpl.const("uint32", len(_topics.JOINT_NAMES))
    for name in _topics.JOINT_NAMES:
        tpl.string(name)
    tpl.const("uint32", 2).slot("left_rad", "float64").slot("right_rad", "float64")
    tpl.const("uint32", 0).const("uint32", 0)
    return tpl


class Recorder:
    """Write one session log (context manager; ``close()`` writes the summary).

    Parameters
    ----------
    path:
        Output ``.mcap`` file (overwritten).
    session_info:
        SessionInfo fields (see ``gaitsym/logs/msg/SessionInfo.msg``). Required:
        ``subject, condition, protocol_phase, impaired_side, controller_config_toml``;
        ``software_version`` defaults to gaitsym's version, ``stamp_ns`` (the session start,
        sample clock) to 0, the others to "" / 0. Written as the first message.
    chunk_size, chunk_duration_ns:
        A chunk closes when its uncompressed records reach ``chunk_size`` bytes or its log
        times span ``chunk_duration_ns``.
    compression, compression_level:
        ``"zstd"`` (default, level 3 like mcap's writer; 1 is faster) or ``"none"``.
    joint_state_every:
        Also write a ``sensor_msgs/JointState`` on ``/joint_states`` for every n-th
        hip-angle message (8 -> 50 Hz at 400 Hz; 1 = every sample; 0 = none).
    extra_topics:
        More channels, ``{topic: bundled message type}``, e.g. replayed outputs on
        ``/gaitsym/replay/controller_tick``.
    fsync:
        fsync the file after every chunk (live recording on hardware).
    atomic:
        Write ``<path>.partial`` and rename it to ``path`` at a successful close (offline
        tools); on an exception the partial file is removed.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        session_info: Mapping[str, object],
        *,
        chunk_size: int = 1 << 20,
        chunk_duration_ns: int = 1_000_000_000,
        compression: str = "zstd",
        compression_level: int = 3,
        joint_state_every: int = 8,
        extra_topics: Mapping[str, str] | None = None,
        fsync: bool = False,
        atomic: bool = False,
    ) -> None:
        if compression not in ("zstd", "none"):
            raise InputError(f"compression {compression!r}: expected 'zstd' or 'none'")
        if not 1 <= compression_level <= 22:
            raise InputError(f"compression_level={compression_level}: zstd levels are 1..22")
        if chunk_size < 1 or chunk_duration_ns < 1:
            raise InputError(
                f"chunk_size={chunk_size}, chunk_duration_ns={chunk_duration_ns}: both must be >= 1"
            )
        if joint_state_every < 0:
            raise InputError(f"joint_state_every={joint_state_every}: expected >= 0")
        self.path = Path(path)
        self._atomic = atomic
        self._write_path = self.path.with_name(self.path.name + ".partial") if atomic else self.path
        self._chunk_size = int(chunk_size)
        self._chunk_duration_ns = int(chunk_duration_ns)
        self._compression = compression
        self._level = int(compression_level)
        self._joint_every = int(joint_state_every)
        self._fsync = fsync
        self._joint_template = _joint_state_template() if self._joint_every else None

        topic_types = dict(_topics.TOPICS)
        if not self._joint_every:
            topic_types.pop(_topics.TOPIC_JOINT_STATES)
        for topic, type_name in (extra_topics or {}).items():
            if topic in topic_types:
                raise InputError(f"extra topic {topic!r} is already a standard gaitsym topic")
            topic_types[topic] = _schema.normalize_name(type_name)

        from mcap.records import Channel, Header, Schema

        self._schemas: dict[str, Schema] = {}
        self._channels: dict[str, _Channel] = {}
        self._channel_records: list[Channel] = []
        head = self._builder()
        Header(profile="ros2", library=f"gaitsym {_version()}").write(head)
        for channel_id, (topic, type_name) in enumerate(topic_types.items(), start=1):
            text = _schema.full_definition(type_name)
            if type_name not in self._schemas:
                record = Schema(
                    id=len(self._schemas) + 1,
                    name=type_name,
                    encoding="ros2msg",
                    data=text.encode("utf-8"),
                )
                self._schemas[type_name] = record
                record.write(head)
            channel = _Channel(channel_id, topic, type_name, text)
            self._channels[topic] = channel
            channel_record = Channel(
                id=channel_id,
                topic=topic,
                message_encoding="cdr",
                schema_id=self._schemas[type_name].id,
                metadata={},
            )
            self._channel_records.append(channel_record)
            channel_record.write(head)

        session = self._session_message(session_info)  # validate before creating the file
        self._stats: RecordingStats | None = None  # set by close()
        self._closed = True
        self._file = open(self._write_path, "wb")
        self._closed = False
        self._data_crc = 0  # CRC-32 of the data section (magic included), stored in DataEnd
        self._write_data(MAGIC + head.end())
        self._chunk_indexes: list = []
        self._reset_chunk()
        self._start_time: int | None = None
        self._end_time = 0
        self._append_one(self._channels[_topics.TOPIC_SESSION_INFO], *session)

    # ------------------------------------------------------------------ public API
    def write(self, topic: str, **fields: Any) -> None:
        """Write one message on ``topic`` (fields by name; ``stamp_ns`` is the log time).

        For the high-rate topics this packs with a precompiled struct (~1-2 us); for many
        messages prefer :meth:`write_batch`.
        """
        channel = self._channel(topic)
        layout = channel.layout
        if channel.struct is None or layout is None:
            self._write_variable(channel, fields)
            return
        if set(fields) != set(layout.fields):
            raise InputError(
                f"{topic}: fields missing {sorted(set(layout.fields) - set(fields))} / "
                f"unknown {sorted(set(fields) - set(layout.fields))}"
            )
        try:
            body = channel.struct.pack(*(fields[name] for name in layout.fields))
        except struct.error as exc:
            raise InputError(f"{topic}: cannot encode {fields}: {exc}") from None
        stamp = int(fields["stamp_ns"])
        self._append_one(channel, stamp, CDR_LE_HEADER + body)
        if (
            self._joint_template is not None
            and topic == _topics.TOPIC_HIP_ANGLES
            and (channel.count - 1) % self._joint_every == 0
        ):
            joint = self._channels[_topics.TOPIC_JOINT_STATES]
            _check_joint_stamps(np.array([stamp]))
            payload = self._joint_template.pack(
                {
                    "sec": [stamp // 1_000_000_000],
                    "nanosec": [stamp % 1_000_000_000],
                    "left_rad": [fields["left_rad"]],
                    "right_rad": [fields["right_rad"]],
                },
                1,
            )
            self._append_one(joint, stamp, payload.tobytes())

    def write_batch(self, batches: Mapping[str, Mapping[str, Any]]) -> None:
        """Write blocks of messages: ``{topic: {field: 1-D array}}`` (every field given).

        Messages of all topics in one call are merged by ``stamp_ns`` (stable: equal stamps
        keep topic order, then array order) before they are chunked, so a file written in
        batches is ordered like one written message by message.
        """
        parts: list[tuple[_Channel, np.ndarray, np.ndarray, float]] = []
        for order, (topic, fields) in enumerate(batches.items()):
            channel = self._channel(topic)
            if channel.layout is None:
                raise InputError(f"{topic}: {channel.type_name} is variable-size; use write()")
            lengths = {
                name: np.shape(value)[0] if np.ndim(value) else None
                for name, value in fields.items()
            }
            sizes = {n for n in lengths.values() if n is not None}
            if len(sizes) > 1:
                raise InputError(f"{topic}: field arrays of different lengths {lengths}")
            n = sizes.pop() if sizes else 1
            if n == 0:
                continue
            payloads = channel.layout.pack(fields, n)
            stamps = np.asarray(fields["stamp_ns"], dtype=np.int64).reshape(-1)
            stamps = np.broadcast_to(stamps, (n,))
            parts.append((channel, stamps, payloads, order))
            if self._joint_template is not None and topic == _topics.TOPIC_HIP_ANGLES:
                # every n-th hip-angle message by its index on the channel, as in write()
                pick = np.arange((-channel.count) % self._joint_every, n, self._joint_every)
                if pick.size:
                    s = stamps[pick]
                    _check_joint_stamps(s)
                    joint = self._joint_template.pack(
                        {
                            "sec": s // 1_000_000_000,
                            "nanosec": s % 1_000_000_000,
                            "left_rad": np.broadcast_to(fields["left_rad"], (n,))[pick],
                            "right_rad": np.broadcast_to(fields["right_rad"], (n,))[pick],
                        },
                        pick.size,
                    )
                    parts.append(
                        (self._channels[_topics.TOPIC_JOINT_STATES], s, joint, order + 0.5)
                    )
        if not parts:
            return
        self._append_many(parts)

    def flush(self) -> None:
        """Close the open chunk, write it and flush the file (fsync if configured)."""
        self._finish_chunk()
        self._file.flush()
        if self._fsync:
            os.fsync(self._file.fileno())

    def close(self) -> RecordingStats:
        """Write the last chunk, the summary and the footer; rename if ``atomic``."""
        if self._closed:
            if self._stats is None:
                raise InputError(f"{self.path}: the recording was aborted; nothing to close")
            return self._stats
        self._finish_chunk()
        self._write_summary()
        self._file.flush()
        if self._fsync:
            os.fsync(self._file.fileno())
        self._file.close()
        self._closed = True
        if self._atomic:
            os.replace(self._write_path, self.path)
        self._stats = RecordingStats(
            path=str(self.path),
            message_counts={t: c.count for t, c in self._channels.items()},
            chunk_count=len(self._chunk_indexes),
            file_bytes=self.path.stat().st_size,
        )
        return self._stats

    def abort(self) -> None:
        """Stop without a summary (an ``atomic`` recorder removes its partial file)."""
        if self._closed:
            return
        self._file.close()
        self._closed = True
        if self._atomic:
            self._write_path.unlink(missing_ok=True)

    @property
    def message_counts(self) -> dict[str, int]:
        """Messages written so far per topic."""
        return {t: c.count for t, c in self._channels.items()}

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None and self._atomic:
            self.abort()
        else:
            # A live session stopped by an exception is still a true record of what ran:
            # close it properly so the summary describes it.
            self.close()

    # ------------------------------------------------------------------ internals
    @staticmethod
    def _builder() -> RecordBuilder:
        return RecordBuilder()

    def _channel(self, topic: str) -> _Channel:
        if self._closed:
            raise InputError(f"recorder for {self.path} is closed")
        try:
            return self._channels[topic]
        except KeyError:
            raise InputError(
                f"unknown topic {topic!r}; this recorder writes {sorted(self._channels)}"
            ) from None

    def _session_message(self, info: Mapping[str, Any]) -> tuple[int, bytes]:
        missing = [key for key in REQUIRED_SESSION_FIELDS if key not in info]
        if missing:
            raise InputError(
                f"session_info lacks {missing}; required: {list(REQUIRED_SESSION_FIELDS)}"
            )
        channel = self._channels[_topics.TOPIC_SESSION_INFO]
        defs = _schema.parse_definition(channel.type_name, channel.text)
        fields = defs[channel.type_name].fields
        unknown = sorted(set(info) - {f.name for f in fields})
        if unknown:
            raise InputError(
                f"session_info has unknown keys {unknown}; SessionInfo fields: "
                f"{[f.name for f in fields]}"
            )
        message: dict[str, Any] = {f.name: ("" if f.is_string else 0) for f in fields}
        message["software_version"] = _version()
        message.update(info)
        return self._encode_variable(channel, message)

    def _write_variable(self, channel: _Channel, fields: Mapping[str, Any]) -> None:
        self._append_one(channel, *self._encode_variable(channel, fields))

    def _encode_variable(self, channel: _Channel, fields: Mapping[str, Any]) -> tuple[int, bytes]:
        if channel.encoder is None:
            from mcap_ros2._dynamic import serialize_dynamic

            channel.encoder = serialize_dynamic(channel.type_name, channel.text)[channel.type_name]
        encoder = channel.encoder
        try:
            payload = encoder(dict(fields))
        except Exception as exc:
            raise InputError(f"{channel.topic}: cannot encode {dict(fields)}: {exc}") from None
        return int(fields.get("stamp_ns", 0) or 0), payload

    def _reset_chunk(self) -> None:
        self._buf = bytearray()
        self._idx_parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._idx_channel: list[int] = []
        self._idx_time: list[int] = []
        self._idx_offset: list[int] = []
        self._chunk_start: int | None = None
        self._chunk_has = False
        self._chunk_min = 0
        self._chunk_max = 0

    def _note_times(self, low: int, high: int) -> None:
        if self._start_time is None:
            self._start_time, self._end_time = low, high
        else:
            self._start_time = min(self._start_time, low)
            self._end_time = max(self._end_time, high)
        if not self._chunk_has:
            self._chunk_min, self._chunk_max = low, high
            self._chunk_has = True
        else:
            self._chunk_min = min(self._chunk_min, low)
            self._chunk_max = max(self._chunk_max, high)

    def _append_one(self, channel: _Channel, stamp: int, payload: bytes) -> None:
        if stamp < 0:
            raise InputError(f"{channel.topic}: stamp_ns {stamp} < 0; MCAP log times are unsigned")
        if self._chunk_start is not None and stamp - self._chunk_start >= self._chunk_duration_ns:
            self._finish_chunk()
        offset = len(self._buf)
        self._buf += struct.pack(
            "<BQHIQQ",
            _OP_MESSAGE,
            22 + len(payload),
            channel.id,
            channel.count & 0xFFFFFFFF,
            stamp,
            stamp,
        )
        self._buf += payload
        channel.count += 1
        self._idx_channel.append(channel.id)
        self._idx_time.append(stamp)
        self._idx_offset.append(offset)
        self._note_times(stamp, stamp)
        if self._chunk_start is None:
            self._chunk_start = stamp
        if len(self._buf) >= self._chunk_size:
            self._finish_chunk()

    def _flush_scalar_index(self) -> None:
        if self._idx_channel:
            self._idx_parts.append(
                (
                    np.array(self._idx_channel, dtype=np.uint16),
                    np.array(self._idx_time, dtype=np.uint64),
                    np.array(self._idx_offset, dtype=np.uint64),
                )
            )
            self._idx_channel, self._idx_time, self._idx_offset = [], [], []

    def _append_many(self, parts: list[tuple[_Channel, np.ndarray, np.ndarray, float]]) -> None:
        for channel, stamps, _, _ in parts:
            if stamps.size and stamps.min() < 0:
                raise InputError(f"{channel.topic}: stamp_ns < 0; MCAP log times are unsigned")
        parts = sorted(parts, key=lambda p: p[3])
        times = np.concatenate([p[1] for p in parts])
        which = np.concatenate([np.full(p[1].size, k, dtype=np.int32) for k, p in enumerate(parts)])
        order = np.argsort(times, kind="stable")
        times = times[order].astype(np.uint64)
        which = which[order]
        record_sizes = np.array([_HEAD + p[2].shape[1] for p in parts], dtype=np.int64)
        sizes = record_sizes[which]
        starts = np.zeros(sizes.size + 1, dtype=np.int64)
        np.cumsum(sizes, out=starts[1:])
        blob = np.empty(int(starts[-1]), dtype=np.uint8)
        channel_ids = np.empty(times.size, dtype=np.uint16)
        for k, (channel, stamps, payloads, _) in enumerate(parts):
            rows = np.flatnonzero(which == k)
            n = rows.size
            head = np.zeros(n, dtype=RECORD_HEAD)
            head["op"] = _OP_MESSAGE
            head["length"] = 22 + payloads.shape[1]
            head["channel"] = channel.id
            head["sequence"] = (channel.count + np.arange(n, dtype=np.uint64)) & 0xFFFFFFFF
            head["log_time"] = stamps
            head["publish_time"] = stamps
            records = np.concatenate([head.view(np.uint8).reshape(n, _HEAD), payloads], axis=1)
            width = records.shape[1]
            rows_view = as_strided(blob, shape=(blob.size - width + 1, width), strides=(1, 1))
            rows_view[starts[rows]] = records  # disjoint rows: a row copy per record
            channel_ids[rows] = channel.id
            channel.count += n
        self._flush_scalar_index()
        # Cut into chunks with the same two rules as _append_one.
        k = 0
        total = times.size
        while k < total:
            if self._chunk_start is None:
                self._chunk_start = int(times[k])
            limit_time = self._chunk_start + self._chunk_duration_ns
            end_time = k + int(
                np.searchsorted(times[k:], np.uint64(min(limit_time, _MAX_TIME)), side="left")
            )
            if end_time == k:
                self._finish_chunk()
                continue
            room = self._chunk_size - len(self._buf)
            filled = starts[k + 1 : end_time + 1] - starts[k]
            hit = int(np.searchsorted(filled, room, side="left"))
            end = min(end_time, k + hit + 1)
            base = len(self._buf)
            self._buf += blob[starts[k] : starts[end]].tobytes()
            self._idx_parts.append(
                (
                    channel_ids[k:end],
                    times[k:end],
                    (starts[k:end] - starts[k] + base).astype(np.uint64),
                )
            )
            self._note_times(int(times[k:end].min()), int(times[k:end].max()))
            k = end
            if len(self._buf) >= self._chunk_size or end == end_time and end < total:
                self._finish_chunk()

    def _finish_chunk(self) -> None:
        self._flush_scalar_index()
        if not self._idx_parts:
            self._reset_chunk()
            return
        from mcap.records import Chunk, ChunkIndex

        data = bytes(self._buf)
        if self._compression == "zstd":
            import zstandard

            compressed = zstandard.ZstdCompressor(level=self._level).compress(data)
            compression = "zstd"
        else:
            compressed, compression = data, ""
        chunk = Chunk(
            compression=compression,
            data=compressed,
            message_start_time=self._chunk_min,
            message_end_time=self._chunk_max,
            uncompressed_crc=zlib.crc32(data),
            uncompressed_size=len(data),
        )
        builder = self._builder()
        chunk.write(builder)
        chunk_bytes = builder.end()
        chunk_offset = self._file.tell()
        channels = np.concatenate([p[0] for p in self._idx_parts])
        times = np.concatenate([p[1] for p in self._idx_parts])
        offsets = np.concatenate([p[2] for p in self._idx_parts])
        index_offsets: dict[int, int] = {}
        pieces = []
        position = chunk_offset + len(chunk_bytes)
        for channel_id in np.unique(channels):
            pick = channels == channel_id
            pairs = np.empty((int(pick.sum()), 2), dtype="<u8")
            pairs[:, 0] = times[pick]
            pairs[:, 1] = offsets[pick]
            body = pairs.tobytes()
            record = (
                struct.pack("<BQHI", _OP_MESSAGE_INDEX, 6 + len(body), int(channel_id), len(body))
                + body
            )
            index_offsets[int(channel_id)] = position
            position += len(record)
            pieces.append(record)
        index_bytes = b"".join(pieces)
        self._chunk_indexes.append(
            ChunkIndex(
                message_start_time=self._chunk_min,
                message_end_time=self._chunk_max,
                chunk_start_offset=chunk_offset,
                chunk_length=len(chunk_bytes),
                message_index_offsets=index_offsets,
                message_index_length=len(index_bytes),
                compression=compression,
                compressed_size=len(compressed),
                uncompressed_size=len(data),
            )
        )
        self._write_data(chunk_bytes)
        self._write_data(index_bytes)
        self._file.flush()
        if self._fsync:
            os.fsync(self._file.fileno())
        self._reset_chunk()

    def _write_data(self, data: bytes) -> None:
        """Write bytes of the data section, keeping its CRC (the reader checks it: the records
        outside chunks, schemas and channels among them, have no other checksum)."""
        self._data_crc = zlib.crc32(data, self._data_crc)
        self._file.write(data)

    def _write_summary(self) -> None:
        from mcap.opcode import Opcode
        from mcap.records import DataEnd, Footer, Statistics, SummaryOffset

        builder = self._builder()
        DataEnd(data_section_crc=self._data_crc).write(builder)
        self._file.write(builder.end())
        summary_start = self._file.tell()
        summary = self._builder()
        groups = []

        def group(opcode, records) -> None:
            start = summary.count
            for record in records:
                record.write(summary)
            if records:
                groups.append(
                    SummaryOffset(
                        group_opcode=opcode,
                        group_start=summary_start + start,
                        group_length=summary.count - start,
                    )
                )

        group(Opcode.SCHEMA, list(self._schemas.values()))
        group(Opcode.CHANNEL, self._channel_records)
        counts = {c.id: c.count for c in self._channels.values() if c.count}
        group(
            Opcode.STATISTICS,
            [
                Statistics(
                    message_count=sum(counts.values()),
                    schema_count=len(self._schemas),
                    channel_count=len(self._channels),
                    attachment_count=0,
                    metadata_count=0,
                    chunk_count=len(self._chunk_indexes),
                    message_start_time=self._start_time or 0,
                    message_end_time=self._end_time,
                    channel_message_counts=counts,
                )
            ],
        )
        group(Opcode.CHUNK_INDEX, self._chunk_indexes)
        offsets_start = summary_start + summary.count
        for offset in groups:
            offset.write(summary)
        data = summary.end()
        crc = zlib.crc32(data)
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offsets_start), crc)
        footer = self._builder()
        Footer(
            summary_start=summary_start, summary_offset_start=offsets_start, summary_crc=crc
        ).write(footer)
        self._file.write(data + footer.end() + MAGIC)


def _version() -> str:
    from gaitsym._version import __version__

    return __version__
