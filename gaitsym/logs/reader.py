"""A whole log read into memory: :func:`read_log` concatenates the blocks of
:class:`~gaitsym.logs.scanner.LogReader` per topic (convenient for short logs and analysis;
streaming code uses the scanner).
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from gaitsym.errors import InputError
from gaitsym.logs import topics as _topics
from gaitsym.logs.decoding import message_to_dict
from gaitsym.logs.scanner import Block, ChannelInfo, Damage, LogReader


@dataclass(frozen=True)
class TopicData:
    """All messages of one topic: arrays for fixed-size types, objects otherwise.

    ``topic``, ``schema_name``; ``log_time_ns``: each message's log time (ns, int64); ``data``:
    a structured array, one field per message field (fixed-size types), else ``messages``:
    the mcap-ros2-support objects.
    """

    topic: str
    schema_name: str
    log_time_ns: np.ndarray
    data: np.ndarray | None = None
    messages: tuple | None = None

    def __len__(self) -> int:
        return int(self.log_time_ns.size)

    def to_pandas(self):
        """One row per message: ``log_time_ns`` and every field (fixed-size types only)."""
        import pandas as pd

        if self.data is None:
            raise InputError(f"{self.topic}: {self.schema_name} is not fixed-size; use .messages")
        frame = pd.DataFrame(
            {
                name: self.data[name]
                for name in self.data.dtype.names
                if self.data.dtype[name].shape == ()
            }
        )
        frame.insert(0, "log_time_ns", self.log_time_ns)
        return frame


@dataclass(frozen=True)
class Log:
    """A whole log in memory (see :func:`read_log`).

    ``path``; ``channels`` (:class:`ChannelInfo`); ``topics``: topic -> :class:`TopicData`;
    ``session_info``: the SessionInfo message as a dict (None without one); ``undecodable``:
    topic -> why it cannot be decoded; ``damage``: what was wrong (None for an intact file).
    """

    path: str
    channels: tuple[ChannelInfo, ...]
    topics: dict[str, TopicData]
    session_info: dict[str, Any] | None
    undecodable: dict[str, str]
    damage: Damage | None


def read_log(path: str | os.PathLike, *, topics: Iterable[str] | None = None) -> Log:
    """Read (the intact part of) the MCAP log at ``path`` into memory, one :class:`TopicData`
    per topic (``topics``: only these; default every topic).

    Channels that cannot be decoded are listed in ``Log.undecodable``; InputError if one of
    the explicitly requested ``topics`` is undecodable (a requested topic without messages is
    simply absent from ``Log.topics``). Damage is in ``Log.damage`` (never raised: the caller
    decides, e.g. the CLI exits 3).
    """
    wanted = None if topics is None else list(topics)
    pieces: dict[str, list[Block]] = {}
    undecodable: dict[str, str] = {}
    with LogReader(path) as reader:
        for block in reader.iter_blocks(wanted):
            if block.error is not None:
                undecodable.setdefault(block.topic, block.error)
                continue
            pieces.setdefault(block.topic, []).append(block)
        channels = tuple(reader.channels[k] for k in sorted(reader.channels))
        damage = reader.damage
    for topic, blocks in list(pieces.items()):
        # a topic on several channels (foreign files) merges only if they carry one message type
        kinds = {(b.schema_name, None if b.data is None else b.data.dtype) for b in blocks}
        if len(kinds) > 1:
            del pieces[topic]
            names = sorted({name for name, _ in kinds})
            undecodable.setdefault(
                topic,
                "published on channels with different message types or "
                f"definitions ({', '.join(names)}); read it with LogReader.iter_blocks",
            )
    for topic in wanted or []:
        if topic in undecodable:
            raise InputError(f"{path}: topic {topic} cannot be decoded: {undecodable[topic]}")
    out: dict[str, TopicData] = {}
    for topic, blocks in pieces.items():
        times = np.concatenate([b.log_time_ns for b in blocks])
        # blocks come per chunk and channel: with several channels, restore the time order
        order = (
            np.argsort(times, kind="stable")
            if len({b.channel_id for b in blocks}) > 1
            else slice(None)
        )
        if blocks[0].data is not None:
            out[topic] = TopicData(
                topic,
                blocks[0].schema_name,
                times[order],
                data=np.concatenate([b.data for b in blocks])[order],
            )
        else:
            messages = [m for b in blocks for m in b.messages or ()]
            if not isinstance(order, slice):
                messages = [messages[i] for i in order.tolist()]
            out[topic] = TopicData(
                topic, blocks[0].schema_name, times[order], messages=tuple(messages)
            )
    info = None
    session = out.get(_topics.TOPIC_SESSION_INFO)
    if session is not None and session.messages:
        info = message_to_dict(session.messages[0])
    return Log(str(path), channels, out, info, undecodable, damage)
