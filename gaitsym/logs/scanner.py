"""Read MCAP session logs without ROS: a tolerant record scanner and block decoding.

The python ``mcap`` reader fails on every truncated file (a session cut by power loss is the
normal case here), so this module scans the records itself, in file order:

- the summary (schemas, channels, statistics) is used when the footer and the summary CRC
  are intact; channels and schemas found in the data section are used either way;
- every chunk's CRC is checked; a chunk that fails (or cannot be decompressed) is skipped
  and reported with its byte offset, log-time range and message count (from the message
  index records that follow it, when they are readable);
- scanning stops at the first record cut short; the messages before it are kept;
- the data-section CRC is checked when the writer stored one.

Decoding uses the schema embedded in the file (the bundled ``.msg`` definitions only when a
ROS 2 schema is empty). Fixed-size messages (every gaitsym high-rate message) are decoded by
:class:`gaitsym.logs.cdr.FixedLayout` into numpy structured arrays, a whole chunk at a time;
other ROS 2 messages by mcap-ros2-support, one message at a time.

Memory stays bounded by one chunk: :meth:`LogReader.iter_blocks` yields per-topic
:class:`Block` objects chunk by chunk. :func:`gaitsym.logs.read_log` concatenates them for convenience.
"""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gaitsym.errors import InputError
from gaitsym.logs import topics as _topics
from gaitsym.logs.cdr import HEADER_SIZE
from gaitsym.logs.decoding import (
    Decoder,
    make_decoder,
    matrix_from_payloads,
    message_to_dict,
    rows_at,
)
from gaitsym.logs.records import (
    FOOTER_BYTES,
    MAGIC,
    OPCODE_NAMES,
    OPCODES,
    RECORD_HEAD,
    RecordBody,
    ShortRecord,
    decompress,
    parse_channel,
    parse_chunk_header,
    parse_schema,
    unpack_head,
)

UNCHUNKED_BATCH = 4096
"""Messages outside chunks (unchunked files) are decoded in blocks of this many."""


# ---------------------------------------------------------------------- result types
@dataclass(frozen=True)
class ChannelInfo:
    """One channel: its topic, encodings and schema (``schema_name`` "" when schemaless)."""

    id: int
    topic: str
    message_encoding: str
    schema_id: int
    schema_name: str
    schema_encoding: str
    metadata: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class SkippedChunk:
    """A chunk that could not be used (CRC mismatch, bad compression...)."""

    offset: int
    start_time_ns: int
    end_time_ns: int
    messages: int | None  # from the message index records after it; None if unknown
    reason: str


@dataclass(frozen=True)
class Damage:
    """What was wrong with a file and how much of it was recovered.

    ``expected_messages`` is exact when the summary statistics were readable, an estimate
    (``expected_is_estimate``) otherwise, or None when nothing allows an estimate.
    ``bytes_read`` counts the bytes read as complete records (a skipped corrupt chunk was
    read); ``file_bytes`` is the file size.
    """

    reason: str
    recovered_messages: int
    expected_messages: int | None
    expected_is_estimate: bool
    bytes_read: int
    file_bytes: int
    skipped_chunks: tuple[SkippedChunk, ...] = ()

    def describe(self) -> str:
        """One line, e.g. ``file ends without footer: recovered 19309 of ~20000 messages
        (425683 of 425683 bytes)``."""
        if self.expected_messages is None:
            of = ""
        else:
            of = f" of {'~' if self.expected_is_estimate else ''}{self.expected_messages}"
        return (
            f"{self.reason}: recovered {self.recovered_messages}{of} messages "
            f"({self.bytes_read} of {self.file_bytes} bytes)"
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "reason": self.reason,
            "recovered_messages": self.recovered_messages,
            "expected_messages": self.expected_messages,
            "expected_is_estimate": self.expected_is_estimate,
            "bytes_read": self.bytes_read,
            "file_bytes": self.file_bytes,
            "skipped_chunks": [vars(chunk).copy() for chunk in self.skipped_chunks],
        }


@dataclass(frozen=True)
class Block:
    """Consecutive messages of one topic from one chunk (or one run of unchunked messages).

    ``data`` is a structured array (one field per message field) for fixed-size messages;
    ``messages`` holds mcap-ros2-support objects for other ROS 2 messages; ``raw`` holds
    the undecoded payloads when the channel cannot be decoded (``error`` says why) or
    decoding was not requested. Times are integer nanoseconds (uint64 in MCAP, int64 here).
    """

    topic: str
    channel_id: int
    schema_name: str
    chunk: int
    log_time_ns: np.ndarray
    publish_time_ns: np.ndarray
    sequence: np.ndarray
    data: np.ndarray | None = None
    messages: tuple | None = None
    raw: tuple[bytes, ...] | None = None
    error: str | None = None
    payloads: np.ndarray | None = None
    """(n, width) C-contiguous byte matrix of the payloads when they all have one length
    (:meth:`LogReader.iter_payloads`); ``raw`` holds them otherwise."""

    def __len__(self) -> int:
        return int(self.log_time_ns.size)


@dataclass(frozen=True)
class ScanResult:
    """What a file holds: header, channels, counts and times actually present, damage."""

    path: str
    file_bytes: int
    profile: str
    library: str
    has_summary: bool
    channels: tuple[ChannelInfo, ...]
    message_counts: dict[int, int]
    start_time_ns: dict[int, int]
    end_time_ns: dict[int, int]
    summary_message_counts: dict[int, int] | None
    compression: tuple[str, ...]
    chunk_count: int
    metadata: dict[str, dict[str, str]]
    attachment_count: int
    damage: Damage | None


class LogReader:
    """Scan and decode one MCAP file (context manager).

    Opening reads the magic, the header and (if intact) the summary; InputError if the file
    is not MCAP. :meth:`iter_blocks` then scans the data section once; after it is
    exhausted, :attr:`damage` says what was wrong (None for an intact file).
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        try:
            self._file = open(self.path, "rb")
        except OSError as exc:
            raise InputError(f"cannot open {self.path}: {exc.strerror or exc}") from None
        self.file_bytes = os.fstat(self._file.fileno()).st_size
        head = self._file.read(8)
        if head != MAGIC:
            self._file.close()
            if head[:5] == MAGIC[:5]:
                raise InputError(
                    f"{self.path}: MCAP version {head[5:6]!r} is not supported (expected '0')"
                )
            raise InputError(
                f"{self.path}: not an MCAP file (starts with {head[:8].hex() or 'nothing'}, "
                f"expected {MAGIC.hex()}); give a .mcap session log"
            )
        self.profile = ""
        self.library = ""
        self._schemas: dict[int, tuple[str, str, bytes]] = {}
        self._channels: dict[int, ChannelInfo] = {}
        self._decoders: dict[int, Decoder] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.attachment_count = 0
        self.has_summary = False
        self._summary_schemas: dict[int, tuple[str, str, bytes]] = {}
        self._summary_channels: dict[int, tuple[int, int, str, str, dict[str, str]]] = {}
        self._conflicts: list[str] = []  # data-section definitions the summary contradicts
        self.summary_error: str | None = None
        self.summary_counts: dict[int, int] | None = None
        self.summary_message_count: int | None = None
        self._data_end = self.file_bytes
        self._footer_ok = False
        self._chunk_offsets = np.zeros(0, dtype=np.int64)  # from the summary's chunk indexes
        self._read_footer_and_summary()
        self.damage: Damage | None = None
        self.position = 0
        """Byte offset the scan has reached (for progress reports)."""
        self.counts: dict[int, int] = {}
        self.first_time: dict[int, int] = {}
        self.last_time: dict[int, int] = {}
        self.compressions: set[str] = set()
        self.chunk_count = 0

    # -------------------------------------------------------------- public
    @property
    def channels(self) -> dict[int, ChannelInfo]:
        """Channels known so far (summary, then data-section records as they are scanned)."""
        return dict(self._channels)

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> LogReader:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def iter_blocks(
        self, topics: Iterable[str] | None = None, decode: bool = True
    ) -> Iterator[Block]:
        """Yield :class:`Block` s chunk by chunk, in file order.

        Blocks of one chunk come together, in channel-id order; within a block messages keep
        file order (log-time order for gaitsym logs). ``topics`` limits which topics are
        yielded (all messages are still counted); ``decode=False`` yields raw payloads
        (``Block.raw``) without decoding. For counts only, use :meth:`scan`.
        """
        wanted = None if topics is None else set(topics)
        yield from self._scan(wanted, decode)

    def iter_payloads(self, topics: Iterable[str] | None = None) -> Iterator[Block]:
        """Like :meth:`iter_blocks` without decoding: each block's payloads as one byte
        matrix (``Block.payloads``) when they have one length, else as ``Block.raw``. For
        decoders of other messages than gaitsym's (:mod:`gaitsym.logs.foreign`)."""
        wanted = None if topics is None else set(topics)
        yield from self._scan(wanted, "payloads")

    def schema(self, schema_id: int) -> tuple[str, str, bytes] | None:
        """(name, encoding, data) of a schema known so far, or None."""
        return self._schemas.get(schema_id)

    def iter_chunks(self, topics: Iterable[str] | None = None) -> Iterator[dict[str, Block]]:
        """Like :meth:`iter_blocks`, grouped: one ``{topic: Block}`` per chunk that holds any
        of ``topics``. Memory is bounded by one chunk. A topic carried on several channels
        (a foreign file) has one block per channel in a chunk; each such block starts a new
        group, so no block is ever dropped."""
        group: dict[str, Block] = {}
        current = None
        for block in self.iter_blocks(topics):
            if group and (block.chunk != current or block.topic in group):
                yield group
                group = {}
            current = block.chunk
            group[block.topic] = block
        if group:
            yield group

    def scan(self) -> ScanResult:
        """Scan the whole file without decoding messages: counts, times, damage."""
        for _ in self._scan(set(), False):
            pass
        return ScanResult(
            path=str(self.path),
            file_bytes=self.file_bytes,
            profile=self.profile,
            library=self.library,
            has_summary=self.has_summary,
            channels=tuple(self._channels[k] for k in sorted(self._channels)),
            message_counts=dict(self.counts),
            start_time_ns=dict(self.first_time),
            end_time_ns=dict(self.last_time),
            summary_message_counts=self.summary_counts,
            compression=tuple(sorted(self.compressions)),
            chunk_count=self.chunk_count,
            metadata=dict(self.metadata),
            attachment_count=self.attachment_count,
            damage=self.damage,
        )

    def decoder_error(self, channel_id: int) -> str | None:
        """Why a channel cannot be decoded (None if it can)."""
        return self._decoder(channel_id).error

    def read_session_info(self) -> dict[str, Any] | None:
        """The first SessionInfo message as a dict (scans only until it is found)."""
        topics = [
            c.topic
            for c in self._channels.values()
            if c.schema_name == _topics.TOPICS[_topics.TOPIC_SESSION_INFO]
        ]
        topics = topics or [_topics.TOPIC_SESSION_INFO]
        saved = self.damage, dict(self.counts), dict(self.first_time), dict(self.last_time)
        try:
            for block in self._scan(set(topics), True):
                if block.messages:
                    return message_to_dict(block.messages[0])
            return None
        finally:
            self.damage, self.counts, self.first_time, self.last_time = saved

    # -------------------------------------------------------------- summary
    def _read_footer_and_summary(self) -> None:
        size = self.file_bytes
        if size < 8 + FOOTER_BYTES + 8:
            return
        self._file.seek(size - 8 - FOOTER_BYTES)
        tail = self._file.read(FOOTER_BYTES + 8)
        if tail[-8:] != MAGIC or tail[0] != OPCODES["footer"] or unpack_head(tail, 0)[1] != 20:
            return
        summary_start, offsets_start, crc = struct.unpack_from("<QQI", tail, 9)
        footer_at = size - 8 - FOOTER_BYTES
        self._footer_ok = True
        self._data_end = footer_at
        if summary_start == 0:
            return
        if not 8 <= summary_start <= footer_at:
            self.summary_error = (
                f"footer points to a summary at byte {summary_start}, outside the file"
            )
            return
        # Record by record (CRC computed on the way): memory does not grow with the number
        # of chunk index records, which grows with the log's length.
        self._file.seek(summary_start)
        check = 0
        schemas, channels, counts, total = {}, {}, None, None
        chunk_offsets: list[int] = []
        problem = None
        pos = summary_start
        try:
            while pos < footer_at:
                head = self._file.read(9)
                if pos + 9 > footer_at or len(head) < 9:
                    raise ShortRecord("summary ends inside a record header")
                op, length = unpack_head(head, 0)
                if length > footer_at - pos - 9:
                    raise ShortRecord("summary ends inside a record")
                body = self._file.read(length)
                check = zlib.crc32(body, zlib.crc32(head, check))
                pos += 9 + length
                if problem is not None:
                    continue
                try:
                    if op == OPCODES["schema"]:
                        sid, name, enc, data = parse_schema(body)
                        schemas[sid] = (name, enc, data)
                    elif op == OPCODES["channel"]:
                        channel = parse_channel(body)
                        channels[channel[0]] = channel
                    elif op == OPCODES["chunk_index"] and length >= 24:
                        chunk_offsets.append(struct.unpack_from("<Q", body, 16)[0])
                    elif op == OPCODES["statistics"]:
                        b = RecordBody(body)
                        total = b.u("Q")
                        b.take(2 + 4 + 4 + 4 + 4 + 8 + 8)
                        map_length = b.u("I")
                        end = b.pos + map_length
                        counts = {}
                        while b.pos < end:
                            cid = b.u("H")
                            counts[cid] = b.u("Q")
                except (struct.error, ShortRecord, UnicodeDecodeError) as exc:
                    problem = exc
        except ShortRecord as exc:
            self.summary_error = f"summary unreadable ({exc}); channels taken from the data section"
            return
        if crc:
            check = zlib.crc32(tail[: 1 + 8 + 16], check)
            if check != crc:
                self.summary_error = (
                    f"summary CRC mismatch (stored {crc:#010x}, computed "
                    f"{check:#010x}); channels taken from the data section"
                )
                return
        if problem is not None:
            self.summary_error = (
                f"summary unreadable ({problem}); channels taken from the data section"
            )
            return
        self._schemas.update(schemas)
        self._summary_schemas = dict(schemas)
        self._summary_channels = {c[0]: c for c in channels.values()}
        for cid, schema_id, topic, enc, meta in channels.values():
            self._add_channel(cid, schema_id, topic, enc, meta)
        self.summary_counts = counts
        self.summary_message_count = total
        self.has_summary = True
        # a data section stops at DataEnd; without one, at the summary
        self._data_end = summary_start
        self._chunk_offsets = np.unique(np.array(chunk_offsets, dtype=np.int64))

    def _define_schema(self, sid: int, name: str, encoding: str, data: bytes, at: int) -> None:
        """A Schema record of the data section. When the CRC-checked summary defines the same
        id differently, the summary's copy is kept and the difference reported as damage
        (records outside chunks have no checksum of their own)."""
        listed = self._summary_schemas.get(sid)
        if listed is not None and listed != (name, encoding, data):
            self._conflicts.append(
                f"schema {sid} at byte {at} differs from the summary's copy: the summary's used"
            )
            return
        self._schemas[sid] = (name, encoding, data)

    def _define_channel(self, record: tuple[int, int, str, str, dict[str, str]], at: int) -> None:
        """A Channel record of the data section (the summary's copy wins, as for schemas)."""
        listed = self._summary_channels.get(record[0])
        if listed is not None and listed != record:
            self._conflicts.append(
                f"channel {record[0]} at byte {at} differs from the summary's copy: the "
                "summary's used"
            )
            return
        self._add_channel(*record)

    def _add_channel(self, cid: int, schema_id: int, topic: str, encoding: str, meta: dict) -> None:
        name, schema_encoding, _ = self._schemas.get(schema_id, ("", "", b""))
        info = ChannelInfo(cid, topic, encoding, schema_id, name, schema_encoding, meta)
        if self._channels.get(cid) != info:
            self._channels[cid] = info
            self._decoders.pop(cid, None)

    # -------------------------------------------------------------- decoding
    def _decoder(self, cid: int) -> Decoder:
        decoder = self._decoders.get(cid)
        if decoder is not None:
            return decoder
        channel = self._channels.get(cid)
        if channel is None:
            decoder = Decoder("none", error=f"channel id {cid} was never defined")
        elif channel.message_encoding != "cdr":
            decoder = Decoder(
                "none", error=f"message encoding {channel.message_encoding!r} is not 'cdr'"
            )
        elif channel.schema_id == 0 or channel.schema_id not in self._schemas:
            decoder = Decoder("none", error="channel has no schema")
        else:
            name, encoding, data = self._schemas[channel.schema_id]
            decoder = make_decoder(name, encoding, data)
        self._decoders[cid] = decoder
        return decoder

    # -------------------------------------------------------------- scanning
    def _scan(self, wanted: set[str] | None, decode: bool | str) -> Iterator[Block]:
        self.counts, self.first_time, self.last_time = {}, {}, {}
        self.compressions, self.chunk_count = set(), 0
        self.metadata, self.attachment_count = {}, 0
        f = self._file
        f.seek(8)
        pos = 8
        end = self._data_end
        reasons: list[str] = []
        skipped: list[SkippedChunk] = []
        ok_bytes = 0  # uncompressed bytes of the intact chunks
        ok_messages = 0  # messages in them
        partial_estimate = 0  # messages estimated in a chunk cut short
        data_crc = zlib.crc32(MAGIC)
        saw_data_end = False
        unchunked: list[tuple] = []
        pending: list = []  # [chunk body, offset, message index bodies] awaiting its indexes
        chunk_no = 0

        def flush_unchunked() -> Iterator[Block]:
            nonlocal chunk_no
            if unchunked:
                records = list(unchunked)
                unchunked.clear()
                chunk_no += 1
                yield from self._blocks_from_records(records, chunk_no - 1, wanted, decode)

        def flush_chunk() -> Iterator[Block]:
            nonlocal chunk_no, ok_bytes, ok_messages
            if not pending:
                return
            body, offset, indexes = pending
            pending.clear()
            blocks, error, info = self._read_chunk(body, offset, chunk_no, wanted, decode, indexes)
            chunk_no += 1
            if error is None:
                ok_bytes += info[2]
                ok_messages += info[3]
                yield from blocks
            else:
                listed = sum(
                    struct.unpack_from("<I", ix, 2)[0] // 16 for ix in indexes if len(ix) >= 6
                )
                skipped.append(
                    SkippedChunk(offset, info[0], info[1], listed if indexes else None, error)
                )

        while pos < end:
            self.position = pos
            if pos + 9 > end:
                reasons.append(f"cut inside a record header at byte {pos}")
                break
            head = f.read(9)
            op, length = unpack_head(head, 0)
            early_end = (
                op in (OPCODES["data_end"], OPCODES["footer"])
                and self._next_listed_chunk(pos) is not None
            )
            if op == 0 or length > end - pos - 9 or early_end:
                what = OPCODE_NAMES.get(op, f"opcode {op:#04x}")
                resume = self._next_listed_chunk(pos)
                if self._footer_ok and resume is not None:
                    # the footer is intact, so this is corruption, not truncation: continue at
                    # the next chunk the summary lists
                    yield from flush_chunk()
                    reasons.append(
                        f"corrupt {what} record header at byte {pos}: resumed at the "
                        f"next chunk listed in the summary (byte {resume})"
                    )
                    f.seek(resume)
                    pos = resume
                    continue
                if op == OPCODES["chunk"]:
                    try:
                        usize = parse_chunk_header(f.read(min(length, end - pos - 9, 64)))[2]
                        if ok_bytes:
                            partial_estimate = round(ok_messages * usize / ok_bytes)
                    except (struct.error, ShortRecord, UnicodeDecodeError):
                        pass
                reasons.append(f"cut inside a {what} record at byte {pos}")
                break
            body = f.read(length)
            if pos == 8 and op != OPCODES["header"]:
                reasons.append("file has no header record")
            if op == OPCODES["data_end"]:
                saw_data_end = True
                stored = struct.unpack_from("<I", body, 0)[0] if length >= 4 else 0
                if stored and stored != data_crc:
                    reasons.append(
                        f"data section CRC mismatch (stored {stored:#010x}, "
                        f"computed {data_crc:#010x})"
                    )
                pos += 9 + length
                break
            data_crc = zlib.crc32(body, zlib.crc32(head, data_crc))
            pos += 9 + length
            if op == OPCODES["message_index"] and pending:
                pending[2].append(body)
                continue
            failed_before = len(skipped)
            yield from flush_chunk()
            if len(skipped) > failed_before:
                # a chunk whose length field was damaged may have swallowed the chunks after
                # it: go back to the next chunk the summary lists, if we passed it
                resume = self._next_listed_chunk(skipped[-1].offset)
                if resume is not None and resume < pos - 9 - length:
                    f.seek(resume)
                    pos = resume
                    continue
            if op == OPCODES["footer"]:
                break
            try:
                if op == OPCODES["message"]:
                    if length < 22:
                        raise ShortRecord("message record shorter than its 22-byte header")
                    cid, seq, log_time, pub_time = struct.unpack_from("<HIQQ", body, 0)
                    unchunked.append((cid, seq, log_time, pub_time, body[22:]))
                    if len(unchunked) >= UNCHUNKED_BATCH:
                        yield from flush_unchunked()
                    continue
                yield from flush_unchunked()
                if op == OPCODES["header"]:
                    b = RecordBody(body)
                    self.profile, self.library = b.string(), b.string()
                elif op == OPCODES["schema"]:
                    self._define_schema(*parse_schema(body), at=pos - 9 - length)
                elif op == OPCODES["channel"]:
                    self._define_channel(parse_channel(body), at=pos - 9 - length)
                elif op == OPCODES["chunk"]:
                    pending.extend([body, pos - 9 - length, []])
                elif op == OPCODES["metadata"]:
                    b = RecordBody(body)
                    name = b.string()
                    self.metadata[name] = b.str_map()
                elif op == OPCODES["attachment"]:
                    self.attachment_count += 1
            except (struct.error, ShortRecord, UnicodeDecodeError) as exc:
                what = OPCODE_NAMES.get(op, f"opcode {op:#04x}")
                reasons.append(
                    f"unreadable {what} record at byte {pos - 9 - length} ({exc}): skipped"
                )
        yield from flush_chunk()
        yield from flush_unchunked()
        self._finish_damage(pos, reasons, skipped, saw_data_end, partial_estimate)

    def _next_listed_chunk(self, pos: int) -> int | None:
        later = self._chunk_offsets[self._chunk_offsets > pos]
        return int(later[0]) if later.size else None

    def _finish_damage(self, pos, reasons, skipped, saw_data_end, partial_estimate) -> None:
        recovered = sum(self.counts.values())
        if not self._footer_ok:
            reasons.insert(
                0,
                "file ends without footer"
                + (" (" + reasons.pop(0) + ")" if reasons and reasons[0].startswith("cut") else ""),
            )
        elif not saw_data_end and not reasons and pos < self._data_end:
            reasons.append(f"data section ends early at byte {pos}")
        if self.summary_error:
            reasons.append(self.summary_error)
        reasons.extend(dict.fromkeys(self._conflicts))
        for chunk in skipped:
            count = "" if chunk.messages is None else f", {chunk.messages} messages"
            reasons.append(
                f"chunk at byte {chunk.offset} (log time {chunk.start_time_ns}.."
                f"{chunk.end_time_ns} ns{count}) {chunk.reason}: skipped"
            )
        unknown = sorted(cid for cid in self.counts if cid not in self._channels)
        if unknown:
            reasons.append(f"messages on undefined channel ids {unknown}")
        expected, estimate = None, False
        if self.has_summary and self.summary_message_count is not None:
            expected = self.summary_message_count
            if not reasons and expected != recovered:
                reasons.append(
                    f"summary statistics list {expected} messages, the file holds {recovered}"
                )
        elif reasons:
            known = [c.messages for c in skipped]
            expected = recovered + sum(k or 0 for k in known) + partial_estimate
            estimate = partial_estimate > 0 or any(k is None for k in known) or not self._footer_ok
        if not reasons:
            self.damage = None
            return
        self.damage = Damage(
            reason="; ".join(reasons),
            recovered_messages=recovered,
            expected_messages=expected,
            expected_is_estimate=estimate,
            bytes_read=pos if not self._footer_ok else self.file_bytes,
            file_bytes=self.file_bytes,
            skipped_chunks=tuple(skipped),
        )

    def _count_one(self, cid: int, times: np.ndarray) -> None:
        if times.size:
            t_min, t_max = int(times.min()), int(times.max())
            self.counts[cid] = self.counts.get(cid, 0) + int(times.size)
            self.first_time[cid] = min(self.first_time.get(cid, t_min), t_min)
            self.last_time[cid] = max(self.last_time.get(cid, t_max), t_max)

    def _count(self, cids: np.ndarray, times: np.ndarray) -> None:
        if cids.size == 0:
            return
        order = np.argsort(cids, kind="stable")
        cids_sorted = cids[order]
        unique, starts = np.unique(cids_sorted, return_index=True)
        bounds = list(starts[1:]) + [cids.size]
        for cid, lo, hi in zip(unique.tolist(), starts.tolist(), bounds):
            t = times[order[lo:hi]]
            self.counts[cid] = self.counts.get(cid, 0) + int(hi - lo)
            t_min, t_max = int(t.min()), int(t.max())
            self.first_time[cid] = min(self.first_time.get(cid, t_min), t_min)
            self.last_time[cid] = max(self.last_time.get(cid, t_max), t_max)

    def _read_chunk(self, body: bytes, offset: int, chunk_no: int, wanted, decode, indexes=()):
        """(blocks, error or None, (start, end, uncompressed bytes, messages, offset))."""
        try:
            start, end, usize, crc, compression, data_at, data_len = parse_chunk_header(body)
        except (struct.error, ShortRecord, UnicodeDecodeError) as exc:
            return [], f"has an unreadable header ({exc})", (0, 0, 0, 0, offset)
        info = (start, end, usize, 0, offset)
        if data_at + data_len > len(body):
            return [], "declares more data than its record holds", info
        self.compressions.add(compression or "none")
        try:
            data = decompress(compression, body[data_at : data_at + data_len], usize)
        except ShortRecord as exc:
            return [], str(exc), info
        except Exception as exc:
            return [], f"failed to decompress ({type(exc).__name__}: {exc})", info
        if len(data) != usize:
            return [], f"decompressed to {len(data)} bytes, expected {usize}", info
        if crc and zlib.crc32(data) != crc:
            return [], "failed its CRC check", info
        try:
            offsets = self._indexed_records(data, indexes)
            if offsets is None:
                offsets = self._chunk_records(data, 0, len(data))
        except (ShortRecord, struct.error, UnicodeDecodeError) as exc:
            return [], f"holds a malformed record ({exc})", info
        self.chunk_count += 1
        blocks = self._blocks_from_chunk(data, offsets, chunk_no, wanted, decode)
        return blocks, None, (start, end, usize, offsets.size, offset)

    def _chunk_records(
        self, data: bytes, start: int, stop: int, messages: bool = True
    ) -> np.ndarray:
        """Offsets of the message records in data[start:stop], scanned record by record;
        schema and channel records are applied. The records must end exactly at ``stop``."""
        found: list[int] = []
        append = found.append
        pos = start
        while pos < stop:
            if pos + 9 > stop:
                raise ShortRecord(f"record header cut at byte {pos} of the chunk")
            op, length = unpack_head(data, pos)
            end = pos + 9 + length
            if end > stop:
                raise ShortRecord(f"record at byte {pos} of the chunk overruns it")
            if op == 0x05:
                if length < 22 or not messages:
                    raise ShortRecord(
                        "message record shorter than its 22-byte header"
                        if messages
                        else "message record missing from the message index"
                    )
                append(pos)
            elif op == 0x03:
                self._define_schema(*parse_schema(data[pos + 9 : end]), at=pos)
            elif op == 0x04:
                self._define_channel(parse_channel(data[pos + 9 : end]), at=pos)
            pos = end
        return np.array(found, dtype=np.int64)

    def _indexed_records(self, data: bytes, indexes: list[bytes]) -> np.ndarray | None:
        """Message offsets from the message index records, verified to tile the chunk.

        The index is outside the chunk's CRC, so it is only a hint: the offsets must point at
        message records that, together with the (scanned) records between them, cover the
        chunk exactly from its first to its last byte. Otherwise None (full scan).
        """
        if not indexes:
            return None
        parts = []
        for body in indexes:
            if len(body) < 6:
                return None
            count = struct.unpack_from("<I", body, 2)[0]
            if count % 16 or 6 + count > len(body):
                return None
            parts.append(np.frombuffer(body, dtype="<u8", count=count // 8, offset=6)[1::2])
        raw_offsets = np.sort(np.concatenate(parts))
        if raw_offsets.size == 0 or int(raw_offsets[-1]) + 31 > len(data):
            return None
        offsets = raw_offsets.astype(np.int64)
        if offsets.size > 1 and np.any(offsets[1:] == offsets[:-1]):
            return None
        size = len(data)
        if offsets.size == 0 or offsets[0] < 0 or offsets[-1] + 31 > size:
            return None
        buf = np.frombuffer(data, dtype=np.uint8)
        if np.any(buf[offsets] != 0x05):
            return None
        lengths = rows_at(buf, offsets + 1, 8).view("<u8").reshape(-1).astype(np.int64)
        ends = offsets + 9 + lengths
        if np.any(lengths < 22) or ends[-1] > size:
            return None
        starts_next = np.append(offsets[1:], size)
        gaps = np.flatnonzero(starts_next != ends)
        if np.any(starts_next[gaps] < ends[gaps]):
            return None
        try:
            if offsets[0] > 0:
                self._chunk_records(data, 0, int(offsets[0]), messages=False)
            for g in gaps.tolist():
                self._chunk_records(data, int(ends[g]), int(starts_next[g]), messages=False)
        except ShortRecord:
            return None
        return offsets

    def _blocks_from_chunk(
        self, data: bytes, offsets: np.ndarray, chunk_no, wanted, decode
    ) -> list[Block]:
        if offsets.size == 0:
            return []
        buf = np.frombuffer(data, dtype=np.uint8)
        cids = buf[offsets + 9].astype(np.int64) | (buf[offsets + 10].astype(np.int64) << 8)
        lengths = rows_at(buf, offsets + 1, 8).view("<u8").reshape(-1).astype(np.int64)
        blocks = []
        for cid in np.unique(cids).tolist():
            rows = np.flatnonzero(cids == cid)
            starts = offsets[rows]
            channel = self._channels.get(cid)
            topic = channel.topic if channel else f"<channel {cid}>"
            if wanted is not None and topic not in wanted:
                times = rows_at(buf, starts + 15, 8).view("<u8").reshape(-1).astype(np.int64)
                self._count_one(cid, times)
                continue
            sizes = lengths[rows]
            if sizes.min() == sizes.max():
                records = rows_at(buf, starts, 9 + int(sizes[0]))
                payloads = records[:, 31:]
            else:
                records = rows_at(buf, starts, 31)
                payloads = None
            heads = np.ascontiguousarray(records[:, :31]).view(RECORD_HEAD).reshape(-1)
            log_times = heads["log_time"].astype(np.int64)
            self._count_one(cid, log_times)
            blocks.append(
                self._make_block(
                    cid,
                    topic,
                    channel,
                    chunk_no,
                    log_times,
                    heads["publish_time"].astype(np.int64),
                    heads["sequence"].astype(np.int64),
                    lambda p=payloads: p,
                    lambda s=starts + 31, n=sizes - 22: tuple(
                        data[a : a + b] for a, b in zip(s.tolist(), n.tolist())
                    ),
                    decode,
                )
            )
        return blocks

    def _blocks_from_records(self, records: list[tuple], chunk_no, wanted, decode) -> list[Block]:
        cids = np.array([r[0] for r in records], dtype=np.int64)
        times = np.array([r[2] for r in records], dtype=np.int64)
        self._count(cids, times)
        if wanted is not None and not wanted:
            return []
        blocks = []
        for cid in np.unique(cids).tolist():
            channel = self._channels.get(cid)
            topic = channel.topic if channel else f"<channel {cid}>"
            if wanted is not None and topic not in wanted:
                continue
            picked = [r for r in records if r[0] == cid]
            payloads = tuple(r[4] for r in picked)
            blocks.append(
                self._make_block(
                    cid,
                    topic,
                    channel,
                    chunk_no,
                    np.array([r[2] for r in picked], dtype=np.int64),
                    np.array([r[3] for r in picked], dtype=np.int64),
                    np.array([r[1] for r in picked], dtype=np.int64),
                    lambda p=payloads: matrix_from_payloads(p),
                    lambda p=payloads: p,
                    decode,
                )
            )
        return blocks

    def _make_block(
        self, cid, topic, channel, chunk_no, log_t, pub_t, seq, matrix, raw, decode
    ) -> Block:
        schema_name = channel.schema_name if channel else ""
        common = dict(
            topic=topic,
            channel_id=cid,
            schema_name=schema_name,
            chunk=chunk_no,
            log_time_ns=log_t,
            publish_time_ns=pub_t,
            sequence=seq,
        )
        if decode == "payloads":
            payloads = matrix()
            if payloads is None:
                return Block(**common, raw=raw())
            return Block(**common, payloads=np.ascontiguousarray(payloads))
        if not decode:
            return Block(**common, raw=raw())
        decoder = self._decoder(cid)
        if decoder.kind == "fast" and decoder.layout is not None:
            payloads = matrix()
            if payloads is None:
                return Block(
                    **common, raw=raw(), error="payload sizes differ from the fixed layout"
                )
            need = HEADER_SIZE + decoder.layout.size
            width = payloads.shape[1]
            if width < need or width > need + 3:
                return Block(
                    **common,
                    raw=raw(),
                    error=(
                        f"payloads of {width} bytes do not match the {need}-byte layout of {schema_name}"
                    ),
                )
            try:
                return Block(**common, data=decoder.layout.unpack(payloads))
            except InputError as exc:
                return Block(**common, raw=raw(), error=str(exc))
        if decoder.kind == "ros2":
            messages = []
            for payload in raw():
                try:
                    messages.append(decoder.fn(bytes(payload)))
                except Exception as exc:
                    return Block(
                        **common,
                        raw=raw(),
                        error=f"mcap-ros2-support cannot decode a message: {exc}",
                    )
            return Block(**common, messages=tuple(messages))
        return Block(**common, raw=raw(), error=decoder.error)
