"""Record synthetic session logs through the real loop and recorder (test inputs)."""

from __future__ import annotations

import numpy as np

from gaitsym.control.controller import AANController, ControllerConfig
from gaitsym.hardware.recording import record_session
from gaitsym.hardware.replay import ReplayHardware, SensorStreams, open_loop_ticks
from tests.signals import stamps_ns, two_legs


def synthetic_streams(duration_s: float, seed: int = 1, imp_scale: float = 0.8) -> SensorStreams:
    """400 Hz hip angles (left weaker) with IMU noise, 400 Hz encoders 1 ms later."""
    rng = np.random.default_rng(seed)
    t_imu = stamps_ns(400.0, duration_s)
    left, right, _ = two_legs(t_imu * 1e-9, imp_scale=imp_scale)
    left = left + rng.normal(0, 0.003, len(left))
    right = right + rng.normal(0, 0.003, len(right))
    t_enc = t_imu + 1_000_000
    theta = rng.normal(0, 0.001, len(t_enc))
    seq = np.arange(len(t_imu), dtype=np.int64)
    return SensorStreams(seq, t_imu, left, right, seq, t_enc, theta, np.zeros(len(t_enc)))


class ScheduledHardware(ReplayHardware):
    """Open-loop playback that also issues operator mode commands at given ticks."""

    def __init__(self, streams, ticks, commands: dict[int, str]):
        super().__init__(streams, ticks, report_arrivals=True)
        self.commands = commands

    def read_command(self):
        return self.commands.get(self._i)


def record_synthetic(path, duration_s=60.0, config=None, commands=None, seed=1, **recorder_options):
    """Record a synthetic session log; returns the RunSummary."""
    streams = synthetic_streams(duration_s, seed)
    ticks = open_loop_ticks(streams)
    hw = ScheduledHardware(streams, ticks, commands or {})
    ctl = AANController(config or ControllerConfig(mode="hil"))
    info = {"subject": "SYN01", "condition": "TEST", "protocol_phase": "S2-3", "mode": "sim", "seed": seed}
    return record_session(ctl, hw, path, info, **recorder_options)
