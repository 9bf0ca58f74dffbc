"""Replay-mode hardware: feeds a log's samples to the controller exactly as they were fed live.

Verified replay: each logged controller tick says which IMU and encoder sample (by
sequence number) it consumed; :func:`replay_hardware` hands exactly those to the
controller at the logged tick time, and captures the commands instead of sending them. A
tick whose consumed samples are missing from the log (a gap, e.g. a corrupt chunk) is not
run: replay continues at the next complete tick and the skipped ticks are reported, since
from there on the replayed state may differ from the live one.

Open-loop replay (sensor streams without logged ticks, or a CSV from another system):
ticks are laid on a regular grid at the controller rate over the sensor time range, and
each consumes the newest sample stamped at or before the tick, the live association rule.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from gaitsym.control.controller import MODES
from gaitsym.hardware.base import NO_SEQ, Sample
from gaitsym.hardware.playback import Playback
from gaitsym.vocabulary import CONTROL_RATE_HZ


@dataclass(frozen=True)
class SensorStreams:
    """Decoded sensor streams, one row per sample, stamps in integer ns (sorted by stamp)."""

    imu_seq: np.ndarray
    """IMU sample counters (HipAngles ``seq``)."""
    imu_t_ns: np.ndarray
    """IMU sample stamps, integer ns."""
    hip_left_rad: np.ndarray
    """Left hip angle per IMU sample, rad."""
    hip_right_rad: np.ndarray
    """Right hip angle per IMU sample, rad."""
    enc_seq: np.ndarray | None = None
    """Encoder sample counters (SeaState ``seq``); None without an encoder stream."""
    enc_t_ns: np.ndarray | None = None
    """Encoder sample stamps, integer ns; None without an encoder stream."""
    theta_rad: np.ndarray | None = None
    """Motor-side angle theta per encoder sample, rad; None without an encoder stream."""
    q_rad: np.ndarray | None = None
    """Output-side angle q per encoder sample, rad; None without an encoder stream."""

    @property
    def has_encoders(self) -> bool:
        """Whether encoder samples are present (else the torque loop cannot run)."""
        return self.enc_t_ns is not None and len(self.enc_t_ns) > 0

    def encoders(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(seq, t_ns, theta_rad, q_rad) of the encoder stream (ValueError without one)."""
        if (
            self.enc_seq is None
            or self.enc_t_ns is None
            or self.theta_rad is None
            or self.q_rad is None
        ):
            raise ValueError("these sensor streams have no encoder samples")
        return self.enc_seq, self.enc_t_ns, self.theta_rad, self.q_rad


def _rows_by_seq(seq_log: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """Row index of each wanted sequence number in the logged stream; -1 if absent,
    -2 for NO_SEQ (the live tick consumed nothing). Sequence numbers need not be sorted."""
    rows = np.full(len(wanted), -1, dtype=np.int64)
    if len(seq_log):
        order = np.argsort(seq_log, kind="stable")
        pos = np.minimum(np.searchsorted(seq_log[order], wanted), len(order) - 1)
        found = seq_log[order][pos] == wanted
        rows[found] = order[pos[found]]
    rows[wanted == NO_SEQ] = -2
    return rows


def replay_hardware(
    streams: SensorStreams,
    tick_t_ns: np.ndarray,
    tick_imu_seq: np.ndarray | None = None,
    tick_enc_seq: np.ndarray | None = None,
    tick_mode: np.ndarray | None = None,
    report_arrivals: bool = False,
    commands: dict[int, str] | None = None,
) -> Playback:
    """Hardware that plays ``streams`` back at the ticks ``tick_t_ns`` (see the module
    docstring).

    With ``tick_imu_seq`` / ``tick_enc_seq`` (a verified replay) each tick gets exactly the
    samples it consumed live; without them (open loop) the newest sample stamped at or before
    the tick. ``tick_mode``: the logged mode per tick (its changes are replayed as operator
    commands). Open loop only: ``report_arrivals`` makes ``arrived()`` return the samples
    stamped since the previous tick, as a live driver would, so the run can be recorded into
    a new log; ``commands`` maps tick indices to operator mode commands.

    The returned :class:`~gaitsym.hardware.playback.Playback` also carries ``gap_ticks``
    (indices of logged ticks skipped because their samples are not in the log) and
    ``tick_index`` (indices of the ticks that are replayed, in order).
    """
    n = len(tick_t_ns)
    if tick_imu_seq is None:
        imu_rows = _newest_rows(streams.imu_t_ns, tick_t_ns)
    else:
        imu_rows = _rows_by_seq(np.asarray(streams.imu_seq), np.asarray(tick_imu_seq))
    if not streams.has_encoders:
        enc_rows = np.full(n, -2, dtype=np.int64)
    elif tick_enc_seq is None:
        enc_rows = _newest_rows(streams.encoders()[1], tick_t_ns)
    else:
        enc_rows = _rows_by_seq(streams.encoders()[0], np.asarray(tick_enc_seq))
    complete = (imu_rows != -1) & (enc_rows != -1)
    imu_rows, enc_rows = imu_rows[complete], enc_rows[complete]
    ticks = tick_t_ns[complete].tolist()
    imu = _samples(
        imu_rows, streams.imu_seq, streams.imu_t_ns, streams.hip_left_rad, streams.hip_right_rad
    )
    enc: list[Sample | None]
    if streams.has_encoders:
        enc = _samples(enc_rows, *streams.encoders())
    else:
        enc = [None] * len(ticks)
    if tick_mode is None:
        cmd: list[str | None] = [None] * len(ticks)
        for i, mode in (commands or {}).items():
            if 0 <= i < len(cmd):
                cmd[i] = mode
    else:
        modes = np.asarray(tick_mode)[complete]
        change = np.ones(len(modes), bool)
        change[1:] = modes[1:] != modes[:-1]
        cmd = [MODES[int(m)] if c else None for m, c in zip(modes.tolist(), change.tolist())]
    arrivals = None
    if report_arrivals:
        if tick_imu_seq is not None:
            raise ValueError("report_arrivals needs the open-loop association (no logged ticks)")
        imu_new = _arrivals(
            imu_rows, streams.imu_seq, streams.imu_t_ns, streams.hip_left_rad, streams.hip_right_rad
        )
        enc_new = (
            _arrivals(enc_rows, *streams.encoders())
            if streams.has_encoders
            else [[] for _ in ticks]
        )
        arrivals = list(zip(imu_new, enc_new))
    hw = Playback(ticks, imu, enc, cmd, arrivals)
    hw.gap_ticks = np.flatnonzero(~complete)
    hw.tick_index = np.flatnonzero(complete)
    return hw


def _newest_rows(sample_t_ns: np.ndarray, tick_t_ns: np.ndarray) -> np.ndarray:
    """The live association: per tick the newest sample stamped at or before it (-2: none yet)."""
    rows = np.searchsorted(sample_t_ns, tick_t_ns, side="right") - 1
    return np.where(rows < 0, -2, rows)


def _samples(
    rows: np.ndarray, seq: ArrayLike, t_ns: ArrayLike, a: ArrayLike, b: ArrayLike
) -> list[Sample | None]:
    """Per tick the consumed sample as a plain (seq, t_ns, a, b) tuple (the field order of
    ImuSample / EncoderSample: named tuples cost more to build than the loop spends), or
    None where the tick consumed nothing."""
    rows = np.asarray(rows)
    valid = rows >= 0
    r = np.where(valid, rows, 0)
    samples: list[Sample | None] = list(
        zip(
            np.asarray(seq)[r].tolist(),
            np.asarray(t_ns)[r].tolist(),
            np.asarray(a)[r].tolist(),
            np.asarray(b)[r].tolist(),
        )
    )
    for i in np.flatnonzero(~valid).tolist():
        samples[i] = None
    return samples


def _arrivals(
    rows: np.ndarray, seq: ArrayLike, t_ns: ArrayLike, a: ArrayLike, b: ArrayLike
) -> list[list[Sample]]:
    """Per tick, the samples stamped since the previous tick (what a live driver receives)."""
    newest = (
        np.maximum.accumulate(np.where(rows >= 0, rows, -1)) if len(rows) else np.array([], int)
    )
    end = (newest + 1).tolist()
    start = [0] + end[:-1]
    every: list[Sample] = list(
        zip(
            np.asarray(seq).tolist(),
            np.asarray(t_ns).tolist(),
            np.asarray(a).tolist(),
            np.asarray(b).tolist(),
        )
    )
    return [every[i:j] for i, j in zip(start, end)]


def open_loop_ticks(streams: SensorStreams, rate_hz: float = CONTROL_RATE_HZ) -> np.ndarray:
    """A regular tick grid (integer ns) over the IMU time range, for open-loop replay."""
    t0, t1 = int(streams.imu_t_ns[0]), int(streams.imu_t_ns[-1])
    period = 1e9 / rate_hz
    n = int((t1 - t0) // period) + 1
    return t0 + np.round(np.arange(n) * period).astype(np.int64)
