"""What an MCAP file holds and whether ``gaitsym replay`` can use it (``gaitsym inspect``).

Counts, rates and time ranges are of the messages actually present in the file (a full
record scan, see :mod:`gaitsym.logs.reader`), not the summary's statistics, which a
damaged file may lack or contradict. ``Inspection.to_dict()`` is the stable JSON interface
documented in ``docs/log-format.md``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

from gaitsym.errors import InputError
from gaitsym.logs import Damage, LogReader, topics as _topics

#: Version of the inspect JSON layout (bumped only on incompatible changes).
INSPECT_FORMAT_VERSION = 1


@dataclass(frozen=True)
class ChannelSummary:
    """One channel as found in the file: its ``topic``, ``schema`` name and
    ``schema_encoding``, message ``encoding``, ``message_count``, mean ``rate_hz`` (None for
    fewer than two messages), first and last log times ``start_time_ns``, ``end_time_ns``
    (ns), and ``decode_error`` (why its messages cannot be decoded; None when they can)."""

    topic: str
    schema: str
    schema_encoding: str
    encoding: str
    message_count: int
    rate_hz: float | None
    start_time_ns: int | None
    end_time_ns: int | None
    decode_error: str | None

    def to_dict(self) -> dict[str, Any]:
        return {
            "topic": self.topic,
            "schema": self.schema,
            "schema_encoding": self.schema_encoding,
            "encoding": self.encoding,
            "message_count": self.message_count,
            "rate_hz": self.rate_hz,
            "start_time_ns": self.start_time_ns,
            "end_time_ns": self.end_time_ns,
            "decodable": self.decode_error is None,
            "decode_error": self.decode_error,
        }


@dataclass(frozen=True)
class Inspection:
    """The result of :func:`inspect_log`.

    - ``path``, ``file_bytes``; ``profile``, ``library``: the MCAP header's fields;
    - ``channels`` (:class:`ChannelSummary`); ``start_time_ns``, ``end_time_ns``: the first
      and last log time of any message (ns); ``compression``: the chunk compressions,
      comma-separated (``none`` for none), then that of a rosbag2 bag compressed by rosbag2
      (``; rosbag2 zstd per file`` or ``per message``); ``chunk_count``; ``has_summary``;
      ``metadata_names``: the metadata records' names; ``attachment_count``;
    - ``damaged``: what was wrong (:class:`Damage`), None for an intact file;
    - ``replayable``: whether it has a decodable hip-angle channel to replay (or a map file
      that supplies one), and ``replay_note`` which (or why not); ``verifiable``: whether it
      also holds logged controller ticks to verify a replay against; ``session_info``: the
      SessionInfo message as a dict (None without one); ``map_inputs``: with a map file, one
      entry per mapped input (section, topic, field, message type, stamp); empty otherwise.
    """

    path: str
    file_bytes: int
    profile: str
    library: str
    channels: tuple[ChannelSummary, ...]
    start_time_ns: int | None
    end_time_ns: int | None
    compression: str
    chunk_count: int
    has_summary: bool
    metadata_names: tuple[str, ...]
    attachment_count: int
    damaged: Damage | None
    replayable: bool
    replay_note: str
    verifiable: bool
    session_info: dict[str, Any] | None
    map_inputs: tuple[dict[str, Any], ...] = ()

    @property
    def message_count(self) -> int:
        return sum(c.message_count for c in self.channels)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (the ``gaitsym inspect --json`` output)."""
        damaged = None
        if self.damaged is not None:
            damaged = self.damaged.to_dict()
            damaged["description"] = self.damaged.describe()
        return {
            "format_version": INSPECT_FORMAT_VERSION,
            "path": self.path,
            "file_bytes": self.file_bytes,
            "profile": self.profile,
            "library": self.library,
            "channels": [c.to_dict() for c in self.channels],
            "message_count": self.message_count,
            "start_time_ns": self.start_time_ns,
            "end_time_ns": self.end_time_ns,
            "compression": self.compression,
            "chunk_count": self.chunk_count,
            "has_summary": self.has_summary,
            "metadata": list(self.metadata_names),
            "attachment_count": self.attachment_count,
            "damaged": damaged,
            "replayable": self.replayable,
            "replay_note": self.replay_note,
            "verifiable": self.verifiable,
            "session_info": self.session_info,
            "map": list(self.map_inputs) or None,
        }


def _rate_hz(count: int, start: int | None, end: int | None) -> float | None:
    if count < 2 or start is None or end is None or end <= start:
        return None
    return (count - 1) * 1e9 / (end - start)


def inspect_log(path: str | os.PathLike) -> Inspection:
    """Scan ``path`` and describe it: an MCAP file, a rosbag2 folder (its splits as one log)
    or a ROS 1 ``.bag``. InputError if it is none of these.

    Damage is reported in ``Inspection.damaged``, never raised.
    """
    from pathlib import Path

    from gaitsym.logs.foreign import McapSource, open_source

    p = Path(path)
    if p.is_dir() or (p.is_file() and p.read_bytes()[:12] == b"#ROSBAG V2.0"):
        with open_source(p) as source:
            if not isinstance(source, McapSource):
                return _inspect_bag(source)
            parts = [_inspect_mcap(f) for f in source.files]
            return _combine(str(p), parts, source)
    return _inspect_mcap(p)


def _inspect_mcap(path: str | os.PathLike) -> Inspection:
    with LogReader(path) as reader:
        scan = reader.scan()
        channels = []
        for channel in scan.channels:
            count = scan.message_counts.get(channel.id, 0)
            start = scan.start_time_ns.get(channel.id)
            end = scan.end_time_ns.get(channel.id)
            channels.append(
                ChannelSummary(
                    topic=channel.topic,
                    schema=channel.schema_name,
                    schema_encoding=channel.schema_encoding,
                    encoding=channel.message_encoding,
                    message_count=count,
                    rate_hz=_rate_hz(count, start, end),
                    start_time_ns=start,
                    end_time_ns=end,
                    decode_error=_decode_error(reader, channel),
                )
            )
        replayable, note, verifiable = _replayability(channels)
        session = None
        if any(
            c.schema == _topics.TOPICS[_topics.TOPIC_SESSION_INFO]
            and c.message_count
            and c.decode_error is None
            for c in channels
        ):
            session = reader.read_session_info()
    starts = [c.start_time_ns for c in channels if c.start_time_ns is not None]
    ends = [c.end_time_ns for c in channels if c.end_time_ns is not None]
    return Inspection(
        path=str(path),
        file_bytes=scan.file_bytes,
        profile=scan.profile,
        library=scan.library,
        channels=tuple(channels),
        start_time_ns=min(starts) if starts else None,
        end_time_ns=max(ends) if ends else None,
        compression=",".join(scan.compression) if scan.compression else "none",
        chunk_count=scan.chunk_count,
        has_summary=scan.has_summary,
        metadata_names=tuple(sorted(scan.metadata)),
        attachment_count=scan.attachment_count,
        damaged=scan.damage,
        replayable=replayable,
        replay_note=note,
        verifiable=verifiable,
        session_info=session,
    )


def _decode_error(reader: LogReader, channel: Any) -> str | None:
    """Why a channel cannot be decoded (None if it can): gaitsym's log decoder, or for ros1
    and json channels the decoder of foreign logs (:mod:`gaitsym.logs.foreign`)."""
    error = reader.decoder_error(channel.id)
    if error is None or channel.message_encoding not in ("ros1", "json"):
        return error
    from gaitsym.logs.foreign import ChannelDecoder, SourceChannel

    sch = reader.schema(channel.schema_id) or ("", "", b"")
    try:
        ChannelDecoder(
            SourceChannel(
                (0, channel.id),
                channel.topic,
                channel.schema_name,
                channel.schema_encoding,
                sch[2],
                channel.message_encoding,
            ),
            [],
        )
    except InputError as exc:
        return str(exc)
    return None


def _replayability(channels: list[ChannelSummary]) -> tuple[bool, str, bool]:
    """(replayable, note, verifiable) of a log's channels, without a map."""
    hip = [c for c in channels if c.schema in _topics.REPLAYABLE_TYPES]
    usable = [c for c in hip if c.decode_error is None and c.message_count > 0]
    if usable:
        replayable, note = (
            True,
            f"hip angles on {usable[0].topic} ({usable[0].message_count} messages)",
        )
    elif hip:
        c = hip[0]
        note = (
            f"hip-angle channel {c.topic} cannot be decoded: {c.decode_error}"
            if c.decode_error
            else f"hip-angle channel {c.topic} holds no messages"
        )
        replayable = False
    else:
        replayable = False
        note = f"no hip-angle channel (schema {_topics.REPLAYABLE_TYPES[0]})"
    ticks = [
        c
        for c in channels
        if c.schema == _topics.TOPICS[_topics.TOPIC_CONTROLLER_TICK]
        and c.message_count > 0
        and c.decode_error is None
    ]
    if not replayable:
        note += "; a log of standard ROS messages replays through a map file (docs/your-logs.md)"
    return replayable, note, replayable and bool(ticks)


def _combine(path: str, parts: list[Inspection], source: Any) -> Inspection:
    """One Inspection of a rosbag2 folder from those of its split files."""
    merged: dict[tuple[str, str, str], ChannelSummary] = {}
    for part in parts:
        for c in part.channels:
            key = (c.topic, c.schema, c.encoding)
            old = merged.get(key)
            if old is None:
                merged[key] = c
                continue
            count = old.message_count + c.message_count
            starts = [t for t in (old.start_time_ns, c.start_time_ns) if t is not None]
            ends = [t for t in (old.end_time_ns, c.end_time_ns) if t is not None]
            start, end = (min(starts) if starts else None), (max(ends) if ends else None)
            merged[key] = ChannelSummary(
                c.topic,
                c.schema,
                c.schema_encoding,
                c.encoding,
                count,
                _rate_hz(count, start, end),
                start,
                end,
                old.decode_error or c.decode_error,
            )
    channels = list(merged.values())
    replayable, note, verifiable = _replayability(channels)
    starts = [p.start_time_ns for p in parts if p.start_time_ns is not None]
    ends = [p.end_time_ns for p in parts if p.end_time_ns is not None]
    for _ in source.iter_blocks([]):  # the folder's damage (missing splits, cut files)
        pass
    return Inspection(
        path=path,
        file_bytes=sum(p.file_bytes for p in parts),
        profile=",".join(sorted({p.profile for p in parts})),
        library=",".join(sorted({p.library for p in parts})),
        channels=tuple(channels),
        start_time_ns=min(starts) if starts else None,
        end_time_ns=max(ends) if ends else None,
        compression=_compression(",".join(sorted({p.compression for p in parts})), source),
        chunk_count=sum(p.chunk_count for p in parts),
        has_summary=all(p.has_summary for p in parts),
        metadata_names=tuple(sorted({m for p in parts for m in p.metadata_names})),
        attachment_count=sum(p.attachment_count for p in parts),
        damaged=source.damage,
        replayable=replayable,
        replay_note=note,
        verifiable=verifiable,
        session_info=parts[0].session_info if parts else None,
    )


def _compression(own: str, source: Any) -> str:
    """The files' own compression, then rosbag2's compression of the bag, if any."""
    return own if source.bag_compression is None else f"{own}; rosbag2 {source.bag_compression}"


def _inspect_bag(source: Any) -> Inspection:
    """A ROS 1 bag or a sqlite3 rosbag2 folder described from its connections or topics
    (counts from the bag's index or tables; time ranges per channel when the source has
    them, else the recording's)."""
    from gaitsym.logs.foreign import ChannelDecoder

    start, end = source.time_range or (None, None)
    channels = []
    for ch in source.channels:
        count = int(ch.message_count or 0)
        first, last = source.channel_times.get(ch.key, (start, end))
        error = None
        try:
            ChannelDecoder(ch, [])
        except InputError as exc:
            error = str(exc)
        channels.append(
            ChannelSummary(
                ch.topic,
                ch.schema_name,
                ch.schema_encoding,
                ch.message_encoding,
                count,
                _rate_hz(count, first, last),
                first if count else None,
                last if count else None,
                error,
            )
        )
    replayable, note, verifiable = _replayability(channels)
    return Inspection(
        path=str(source.path),
        file_bytes=source.total_bytes,
        profile=source.profile,
        library=source.library,
        channels=tuple(channels),
        start_time_ns=start,
        end_time_ns=end,
        compression=_compression(source.compression, source),
        chunk_count=0,
        has_summary=source.damage is None,
        metadata_names=(),
        attachment_count=0,
        damaged=source.damage,
        replayable=replayable,
        replay_note=note,
        verifiable=verifiable,
        session_info=None,
    )
