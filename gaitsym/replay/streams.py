"""Sensor samples read from a log chunk by chunk, buffered for the replay hardware."""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field

import numpy as np

from gaitsym.errors import InputError
from gaitsym.hardware.replay import SensorStreams
from gaitsym.logs import LogReader

IMU_COLUMNS = ("stamp_ns", "seq", "left_rad", "right_rad")
ENC_COLUMNS = ("stamp_ns", "seq", "theta_rad", "q_rad")


@dataclass
class SampleBuffer:
    """Sensor samples of the last chunks (column lists of numpy arrays)."""

    cols: dict[str, list[np.ndarray]] = field(default_factory=dict)

    def add(self, data: np.ndarray | Mapping[str, np.ndarray], names: tuple[str, ...]) -> None:
        """Append the columns ``names`` of a structured block."""
        for n in names:
            self.cols.setdefault(n, []).append(np.asarray(data[n]))

    def get(self, name: str) -> np.ndarray:
        """Column ``name`` as one array (empty when nothing was added)."""
        parts = self.cols.get(name, [])
        if not parts:
            return np.array([], dtype=np.int64 if name in ("stamp_ns", "seq") else np.float64)
        if len(parts) > 1:
            self.cols[name] = parts = [np.concatenate(parts)]
        return parts[0]

    def trim(self, keep_from_ns: int) -> None:
        """Drop the samples stamped before ``keep_from_ns``."""
        t = self.get("stamp_ns")
        if not len(t):
            return
        cut = int(np.searchsorted(t, keep_from_ns))
        for n in list(self.cols):
            self.cols[n] = [self.get(n)[cut:]]


def sensor_streams(imu: SampleBuffer, enc: SampleBuffer) -> SensorStreams:
    """The buffered samples as the replay hardware's input (no encoders when none arrived)."""
    has_enc = len(enc.get("stamp_ns")) > 0
    return SensorStreams(
        imu_seq=imu.get("seq"),
        imu_t_ns=imu.get("stamp_ns"),
        hip_left_rad=imu.get("left_rad"),
        hip_right_rad=imu.get("right_rad"),
        enc_seq=enc.get("seq") if has_enc else None,
        enc_t_ns=enc.get("stamp_ns") if has_enc else None,
        theta_rad=enc.get("theta_rad") if has_enc else None,
        q_rad=enc.get("q_rad") if has_enc else None,
    )


def merge_channels(topic: str, parts: list[np.ndarray]) -> np.ndarray:
    """One topic's blocks of a chunk (one per channel) as one array in stamp order."""
    if len(parts) == 1:
        return parts[0]
    if len({p.dtype for p in parts}) > 1:
        raise InputError(
            f"topic {topic} is published on channels with different message definitions; "
            "replay needs one definition per sensor topic"
        )
    merged = np.concatenate(parts)
    return merged[np.argsort(merged["stamp_ns"], kind="stable")]


def iter_chunks(reader: LogReader, wanted: Iterable[str]) -> Iterator[dict[str, np.ndarray]]:
    """Per chunk: {topic: structured array} of the wanted fixed-size topics."""
    current: dict[str, list[np.ndarray]] = {}
    chunk = None
    for block in reader.iter_blocks(wanted):
        if block.data is None:
            continue
        if chunk is not None and block.chunk != chunk:
            yield {t: merge_channels(t, v) for t, v in current.items()}
            current = {}
        chunk = block.chunk
        current.setdefault(block.topic, []).append(block.data)
    if current:
        yield {t: merge_channels(t, v) for t, v in current.items()}
