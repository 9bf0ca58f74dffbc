"""Replay-mode hardware: feeds a log's samples to the controller exactly as they were fed live.

Verified replay: each logged controller tick says which IMU and encoder sample (by
sequence number) it consumed; :class:`ReplayHardware` hands exactly those to the
controller at the logged tick time, and captures the commands instead of sending them. A
tick whose consumed samples are missing from the log (a gap, e.g. a corrupt chunk) is not
run: replay continues at the next complete tick and the skipped ticks are reported, since
from there on the replayed state may differ from the live one.

Open-loop replay (sensor streams without logged ticks, or a CSV from another system):
ticks are laid on a regular grid at the controller rate over the sensor time range, and
each consumes the newest sample stamped at or before the tick, the live association rule.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gaitsym.control.controller import MODES
from gaitsym.hardware.base import NO_SEQ, EncoderSample, ImuSample


@dataclass(frozen=True)
class SensorStreams:
    """Decoded sensor streams, one row per sample, stamps in integer ns (sorted by stamp)."""

    imu_seq: np.ndarray
    imu_t_ns: np.ndarray
    hip_left_rad: np.ndarray
    hip_right_rad: np.ndarray
    enc_seq: np.ndarray | None = None
    enc_t_ns: np.ndarray | None = None
    theta_rad: np.ndarray | None = None
    q_rad: np.ndarray | None = None

    @property
    def has_encoders(self) -> bool:
        return self.enc_t_ns is not None and len(self.enc_t_ns) > 0


def _rows_by_seq(seq_log: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """Row index of each wanted sequence number in the logged stream; -1 if absent,
    -2 for NO_SEQ (the live tick consumed nothing). Sequence numbers need not be sorted."""
    order = np.argsort(seq_log, kind="stable")
    sorted_seq = seq_log[order]
    pos = np.searchsorted(sorted_seq, wanted)
    pos_c = np.minimum(pos, max(len(sorted_seq) - 1, 0))
    found = (len(sorted_seq) > 0) & (sorted_seq[pos_c] == wanted) if len(sorted_seq) else np.zeros(len(wanted), bool)
    rows = np.where(found, order[pos_c] if len(order) else -1, -1)
    rows = np.where(wanted == NO_SEQ, -2, rows)
    return rows.astype(np.int64)


class ReplayHardware:
    """Hardware that plays back a log tick by tick (see the module docstring)."""

    def __init__(
        self,
        streams: SensorStreams,
        tick_t_ns: np.ndarray,
        tick_imu_seq: np.ndarray | None = None,
        tick_enc_seq: np.ndarray | None = None,
        tick_mode: np.ndarray | None = None,
        report_arrivals: bool = False,
        commands: dict[int, str] | None = None,
    ) -> None:
        """``tick_mode``: the logged mode per tick (its changes are replayed as operator
        commands). Open-loop association only: ``report_arrivals`` makes :meth:`arrived`
        return the samples stamped since the previous tick, as a live driver would, so the
        run can be recorded into a new log; ``commands`` maps tick indices to operator mode
        commands."""
        n = len(tick_t_ns)
        self.streams = streams
        if tick_imu_seq is None:
            imu_rows = np.searchsorted(streams.imu_t_ns, tick_t_ns, side="right") - 1
            imu_rows = np.where(imu_rows < 0, -2, imu_rows)
        else:
            imu_rows = _rows_by_seq(np.asarray(streams.imu_seq), np.asarray(tick_imu_seq))
        if not streams.has_encoders:
            enc_rows = np.full(n, -2, dtype=np.int64)
        elif tick_enc_seq is None:
            enc_rows = np.searchsorted(streams.enc_t_ns, tick_t_ns, side="right") - 1
            enc_rows = np.where(enc_rows < 0, -2, enc_rows)
        else:
            enc_rows = _rows_by_seq(np.asarray(streams.enc_seq), np.asarray(tick_enc_seq))
        complete = (imu_rows != -1) & (enc_rows != -1)
        self.gap_ticks = np.flatnonzero(~complete)
        """Indices of logged ticks skipped because their samples are not in the log."""
        self.tick_index = np.flatnonzero(complete)
        """Indices (into the logged ticks) of the ticks that are replayed, in order."""
        self._t = tick_t_ns[complete].tolist()
        self._imu = self._samples(imu_rows[complete], streams.imu_seq, streams.imu_t_ns,
                                  streams.hip_left_rad, streams.hip_right_rad, ImuSample)
        if streams.has_encoders:
            self._enc = self._samples(enc_rows[complete], streams.enc_seq, streams.enc_t_ns,
                                      streams.theta_rad, streams.q_rad, EncoderSample)
        else:
            self._enc = [None] * len(self._t)
        if tick_mode is None:
            self._cmd = [None] * len(self._t)
            for i, mode in (commands or {}).items():
                if 0 <= i < len(self._cmd):
                    self._cmd[i] = mode
        else:
            modes = np.asarray(tick_mode)[complete]
            change = np.ones(len(modes), bool)
            change[1:] = modes[1:] != modes[:-1]
            self._cmd = [MODES[int(m)] if c else None for m, c in zip(modes.tolist(), change.tolist())]
        self._arrivals = None
        if report_arrivals:
            if tick_imu_seq is not None:
                raise ValueError("report_arrivals needs the open-loop association (no logged ticks)")
            self._arrivals = (self._arrived_rows(imu_rows[complete], len(streams.imu_t_ns)),
                              self._arrived_rows(enc_rows[complete], len(streams.enc_t_ns))
                              if streams.has_encoders else None)
        self._i = -1
        self.torque_commands: list[float] = []

    @staticmethod
    def _samples(rows, seq, t_ns, a, b, cls) -> list:
        rows = np.asarray(rows)
        valid = rows >= 0
        r = np.where(valid, rows, 0)
        cols = (np.asarray(seq)[r].tolist(), np.asarray(t_ns)[r].tolist(),
                np.asarray(a)[r].tolist(), np.asarray(b)[r].tolist())
        return [cls(*v) if ok else None for ok, *v in zip(valid.tolist(), *cols)]

    def next_tick(self) -> int | None:
        self._i += 1
        return self._t[self._i] if self._i < len(self._t) else None

    def read_command(self) -> str | None:
        return self._cmd[self._i]

    def read_sensors(self) -> tuple[ImuSample | None, EncoderSample | None]:
        return self._imu[self._i], self._enc[self._i]

    def arrived(self) -> tuple[Sequence[ImuSample], Sequence[EncoderSample]]:
        if self._arrivals is None:
            return (), ()  # already in the log
        imu_bounds, enc_bounds = self._arrivals
        st = self.streams
        a, b = imu_bounds[self._i]
        imu = [ImuSample(*v) for v in zip(st.imu_seq[a:b].tolist(), st.imu_t_ns[a:b].tolist(),
                                          st.hip_left_rad[a:b].tolist(), st.hip_right_rad[a:b].tolist())]
        enc: list[EncoderSample] = []
        if enc_bounds is not None:
            a, b = enc_bounds[self._i]
            enc = [EncoderSample(*v) for v in zip(st.enc_seq[a:b].tolist(), st.enc_t_ns[a:b].tolist(),
                                                  st.theta_rad[a:b].tolist(), st.q_rad[a:b].tolist())]
        return imu, enc

    @staticmethod
    def _arrived_rows(rows: np.ndarray, n_samples: int) -> list[tuple[int, int]]:
        """Per tick, the row range [a, b) of samples that arrived since the previous tick."""
        newest = np.maximum.accumulate(np.where(rows >= 0, rows, -1))
        end = newest + 1
        start = np.concatenate([[0], end[:-1]])
        return list(zip(start.tolist(), end.tolist()))

    def write_torque(self, tau_m_nm: float) -> None:
        self.torque_commands.append(tau_m_nm)


def open_loop_ticks(streams: SensorStreams, rate_hz: float = 250.0) -> np.ndarray:
    """A regular tick grid (integer ns) over the IMU time range, for open-loop replay."""
    t0, t1 = int(streams.imu_t_ns[0]), int(streams.imu_t_ns[-1])
    period = 1e9 / rate_hz
    n = int((t1 - t0) // period) + 1
    return t0 + np.round(np.arange(n) * period).astype(np.int64)
