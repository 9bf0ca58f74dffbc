"""The per-tick half of replay-mode hardware, and an in-memory tick recorder.

These run at every control tick, so they are plain typed Python that mypyc compiles in a
regular install (docs/performance.md); the numpy preparation of what to play back lives in
:mod:`gaitsym.hardware.replay`. Samples are plain ``(seq, t_ns, a, b)`` tuples in the field
order of ImuSample / EncoderSample.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from gaitsym.hardware.base import Sample

if TYPE_CHECKING:
    from gaitsym.control.controller import TickOutput
    from gaitsym.control.hil import EpisodeResult


class Playback:
    """Hardware that hands out prepared ticks, samples and commands, one tick at a time.

    ``ticks``: the tick times (integer ns), in order; ``imu``, ``enc``: per tick, the IMU and
    encoder sample it reads (a ``(seq, t_ns, a, b)`` tuple, or None for none); ``commands``:
    per tick, the operator command (a controller mode) or None. ``arrivals`` (optional) holds,
    per tick, the samples that arrived since the previous tick, for recording a new log from
    the playback.
    """

    def __init__(
        self,
        ticks: list[int],
        imu: list[Sample | None],
        enc: list[Sample | None],
        commands: list[str | None],
        arrivals: list[tuple[list[Sample], list[Sample]]] | None = None,
    ) -> None:
        self.ticks = ticks
        self.imu = imu
        self.enc = enc
        self.commands = commands
        self.arrivals = arrivals
        self.i = -1
        self.torque_commands: list[float] = []
        self.gap_ticks: Any = None  # numpy arrays (this module is compiled without numpy)
        """Set by :func:`gaitsym.hardware.replay.replay_hardware` (indices of skipped ticks)."""
        self.tick_index: Any = None
        """Set by :func:`gaitsym.hardware.replay.replay_hardware` (indices of replayed ticks)."""

    def next_tick(self) -> int | None:
        """The next prepared tick's time (None after the last)."""
        self.i += 1
        if self.i < len(self.ticks):
            return self.ticks[self.i]
        return None

    def read_command(self) -> str | None:
        """The operator command logged at this tick (a mode change), or None."""
        return self.commands[self.i]

    def read_sensors(self) -> tuple[Sample | None, Sample | None]:
        """The samples this tick consumed live."""
        return self.imu[self.i], self.enc[self.i]

    def arrived(self) -> tuple[list[Sample], list[Sample]]:
        """The samples that arrived since the previous tick (none when they are in the log)."""
        if self.arrivals is None:
            return [], []  # already in the log
        return self.arrivals[self.i]

    def write_torque(self, tau_m_nm: float) -> None:
        """Keep the command (nothing is driven in replay)."""
        self.torque_commands.append(tau_m_nm)


class TickCollector:
    """A loop recorder that keeps the ticks (and HIL episodes) in memory."""

    def __init__(self) -> None:
        self.rows: list[TickOutput] = []
        self.episodes: list[EpisodeResult] = []

    def samples(self, imu: Sequence[Sample], enc: Sequence[Sample]) -> None:
        pass

    def tick(self, out: TickOutput, imu_seq: int, enc_seq: int) -> None:
        self.rows.append(out)

    def episode(self, result: EpisodeResult) -> None:
        self.episodes.append(result)

    def take_rows(self) -> list[TickOutput]:
        """The ticks collected since the last call (the buffer is emptied)."""
        rows = self.rows
        self.rows = []
        return rows
