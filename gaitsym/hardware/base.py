"""The controller's only window to the world: the Hardware protocol and the one control loop.

Every mode (replay of a log, the simulated subject, a future live driver) implements
:class:`Hardware`, and :func:`run` drives the controller through it, so what is replayed
is exactly what ran. Time always comes from the hardware object, never from a clock.

Contract a live driver (CAN/serial) must implement (none is shipped):

- ``next_tick()`` blocks until the next control period (250 Hz on the exoskeleton) and
  returns its time in integer nanoseconds on the same clock as the sample stamps
  (monotonic, e.g. the driver's hardware timer); ``None`` ends the session.
- ``read_sensors()`` returns the newest IMU and encoder samples received before that tick
  (each with the device's sequence number and stamp; the same sample again when nothing
  new came), or ``None`` for a stream that has delivered nothing or reports a fault. It
  must not block. The controller treats a sample older than its ``max_sample_age_s`` as
  missing, so a dead sensor never drives the motor.
- ``arrived()`` returns every sample received since the previous tick, in order, so the
  tick sink logs the full-rate streams (the controller consumes only the newest).
- ``write_torque(tau_m_nm)`` sends the motor torque command (output-referred N m) and
  must enforce the actuator's own limit again in the driver.
- ``read_command()`` returns an operator command for this tick (a controller mode from
  :data:`gaitsym.control.controller.MODES`) or ``None``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple, Protocol, cast

if TYPE_CHECKING:  # the loop only calls methods; no import of the controller at run time
    from gaitsym.control.controller import AANController, TickOutput
    from gaitsym.control.hil import EpisodeResult

NO_SEQ = 0xFFFFFFFF
"""Sequence number logged when a tick consumed no sample of a stream."""

Sample = tuple[int, int, float, float]
"""What the loop reads of a sample: ``(seq, t_ns, a, b)``. :class:`ImuSample` and
:class:`EncoderSample` are its named forms; replay hands out plain tuples (cheaper to build)."""

_NO_SAMPLE: Sample = (NO_SEQ, 0, math.nan, math.nan)


class ImuSample(NamedTuple):
    """Both thigh-IMU hip angles of one IMU frame.

    ``seq``: the IMU's sample counter (a jump is a dropped sample); ``t_ns``: the sample's
    stamp (integer ns, the tick clock); ``left_rad``, ``right_rad``: the left and right hip
    angles (rad).
    """

    seq: int
    t_ns: int
    left_rad: float
    right_rad: float


class EncoderSample(NamedTuple):
    """The SEA encoders: motor-side theta and output-side q.

    ``seq``: the encoders' sample counter; ``t_ns``: the sample's stamp (integer ns, the tick
    clock); ``theta_rad``: the motor-side angle theta and ``q_rad`` the output-side angle q
    (rad; the spring deflection is theta - q, eq. 25).
    """

    seq: int
    t_ns: int
    theta_rad: float
    q_rad: float


class Hardware(Protocol):
    """What the control loop needs from the world (see the module docstring)."""

    def next_tick(self) -> int | None: ...

    def read_sensors(self) -> tuple[Sample | None, Sample | None]: ...

    def arrived(self) -> tuple[Sequence[Sample], Sequence[Sample]]: ...

    def write_torque(self, tau_m_nm: float) -> None: ...

    def read_command(self) -> str | None: ...


class TickSink(Protocol):
    """Where the loop puts what happened (an MCAP log, or memory for a comparison)."""

    def samples(self, imu: Sequence[Sample], enc: Sequence[Sample]) -> None: ...

    def tick(self, out: TickOutput, imu_seq: int, enc_seq: int) -> None: ...

    def episode(self, result: EpisodeResult) -> None: ...


@dataclass(frozen=True)
class RunSummary:
    """What one call of :func:`run` did."""

    ticks: int
    """Control ticks run."""
    first_t_ns: int | None
    """Time of the first tick (integer ns); None when no tick ran."""
    last_t_ns: int | None
    """Time of the last tick (integer ns); None when no tick ran."""
    episodes: int
    """HIL episodes that ended during the run."""


def run(controller: AANController, hardware: Hardware, sink: TickSink | None = None) -> RunSummary:
    """The control loop of every mode: tick, read, step, write, record, until the end.

    ``controller``: the :class:`~gaitsym.control.controller.AANController` to drive (not
    reset: its state carries on); ``hardware``: the :class:`Hardware` mode that gives the
    ticks, samples and commands and takes the torque; ``sink``: the :class:`TickSink` that
    records the samples, ticks and episodes (None: nothing is recorded).

    A stream without a new sample this tick is passed to the controller as NaN, which
    pauses estimation (IMU) or zeroes the motor torque (encoders) and flags the tick.
    """
    ticks = 0
    episodes = 0
    first = last = None
    last_episode = controller.last_episode
    step = controller.step
    while True:
        t_ns = hardware.next_tick()
        if t_ns is None:
            break
        command = hardware.read_command()
        if command is not None:
            controller.set_mode(command)
        imu, enc = hardware.read_sensors()
        imu_seq, imu_t, hip_l, hip_r = _NO_SAMPLE if imu is None else imu
        enc_seq, enc_t, theta, q = _NO_SAMPLE if enc is None else enc
        out = step(t_ns, hip_l, hip_r, imu_t, theta, q, enc_t)
        hardware.write_torque(out.tau_m_nm)
        if sink is not None:
            imu_new, enc_new = hardware.arrived()
            if imu_new or enc_new:
                sink.samples(imu_new, enc_new)
            sink.tick(out, imu_seq, enc_seq)
            if controller.last_episode is not last_episode:
                last_episode = controller.last_episode
                sink.episode(cast("EpisodeResult", last_episode))
                episodes += 1
        elif controller.last_episode is not last_episode:
            last_episode = controller.last_episode
            episodes += 1
        if first is None:
            first = t_ns
        last = t_ns
        ticks += 1
    return RunSummary(ticks, first, last, episodes)
