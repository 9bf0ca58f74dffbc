"""Tick sinks for the control loop: into an MCAP session log, or into memory.

:class:`LogSink` adapts :class:`gaitsym.logs.recorder.Recorder` to the loop's
:class:`~gaitsym.hardware.base.TickSink` protocol. It buffers samples and ticks and writes
them in batches (one batch per second of ticks by default), which is what keeps recording
cheap next to the controller; messages are ordered by stamp either way.

:class:`~gaitsym.hardware.playback.TickCollector` keeps the ticks in memory (the replay
compares them with the logged ones); :func:`tick_table` turns them into columns.
"""

from __future__ import annotations

import os
import typing
from collections.abc import Sequence
from typing import Any

import numpy as np

from gaitsym.control.controller import AANController, TickOutput
from gaitsym.control.hil import EpisodeResult
from gaitsym.hardware.base import Hardware, RunSummary, Sample
from gaitsym.hardware.playback import TickCollector
from gaitsym.logs import topics
from gaitsym.logs.recorder import Recorder as McapRecorder

TICK_FIELDS = TickOutput._fields
"""Fields of a tick as logged, in TickOutput order (``t_ns`` is the message's ``stamp_ns``)."""

TICK_DTYPE = np.dtype(
    [
        (k, np.float64 if t is float else np.int64)
        for k, t in typing.get_type_hints(TickOutput).items()
    ]
)
"""In-memory column types of a tick: float64 for the float outputs, int64 for the counters."""


def tick_columns(
    rows: Sequence[TickOutput], imu_seq: list[int], enc_seq: list[int]
) -> dict[str, np.ndarray]:
    """Column arrays of buffered ticks, named as the ControllerTick message fields."""
    cols = {
        ("stamp_ns" if k == "t_ns" else k): np.array(v) for k, v in zip(TICK_FIELDS, zip(*rows))
    }
    cols["imu_seq"] = np.array(imu_seq, dtype=np.uint32)
    cols["enc_seq"] = np.array(enc_seq, dtype=np.uint32)
    return cols


def episode_fields(result: EpisodeResult, stamp_ns: int, gait_cycle: int) -> dict[str, object]:
    """The BoEpisode message of one HIL episode."""
    hyper = result.hyperparameters
    l1, l2 = hyper.length_scales if hyper is not None else (0.0, 0.0)
    return {
        "stamp_ns": stamp_ns,
        "episode": result.index,
        "initial": result.phase == "init",
        "converged": result.converged,
        "gait_cycle": gait_cycle,
        "k_theta": result.k_theta,
        "k_varphi": result.k_varphi,
        "objective": result.objective,
        "next_k_theta": result.next_k_theta,
        "next_k_varphi": result.next_k_varphi,
        "expected_improvement": 0.0 if result.proposal is None else result.ei_max,
        "gp_sigma": hyper.sigma if hyper is not None else 0.0,
        "gp_sigma_noise": hyper.sigma_noise if hyper is not None else 0.0,
        "gp_length_scale_1": l1,
        "gp_length_scale_2": l2,
    }


class LogSink:
    """Record the loop into an MCAP log (samples, ticks, BO episodes).

    ``log``: the open :class:`~gaitsym.logs.recorder.Recorder` to write into (the sink does
    not close it); ``batch_ticks``: ticks buffered per write (250: one second at 250 Hz).
    Call :meth:`flush` after the loop to write the rest.
    """

    def __init__(self, log: McapRecorder, batch_ticks: int = 250) -> None:
        self.log = log
        self.batch_ticks = batch_ticks
        self._imu: list[Sample] = []
        self._enc: list[Sample] = []
        self._ticks: list[TickOutput] = []
        self._imu_seq: list[int] = []
        self._enc_seq: list[int] = []

    def samples(self, imu: Sequence[Sample], enc: Sequence[Sample]) -> None:
        """Buffer the samples that arrived since the previous tick."""
        self._imu.extend(imu)
        self._enc.extend(enc)

    def tick(self, out: TickOutput, imu_seq: int, enc_seq: int) -> None:
        """Buffer one tick (written every ``batch_ticks``)."""
        self._ticks.append(out)
        self._imu_seq.append(imu_seq)
        self._enc_seq.append(enc_seq)
        if len(self._ticks) >= self.batch_ticks:
            self.flush()

    def episode(self, result: EpisodeResult) -> None:
        """Write one finished HIL episode, stamped at the tick that ended it."""
        self.flush()  # keep stamp order: the episode ends at the last tick written
        last = self._last_tick
        self.log.write(
            topics.TOPIC_BO_EPISODE, **episode_fields(result, last.t_ns, last.gait_cycle)
        )

    def flush(self) -> None:
        """Write what is buffered."""
        batch: dict[str, dict[str, np.ndarray]] = {}
        if self._imu:
            seq, t, left, right = zip(*self._imu)
            batch[topics.TOPIC_HIP_ANGLES] = {
                "stamp_ns": np.array(t, np.int64),
                "seq": np.array(seq, np.uint32),
                "left_rad": np.array(left),
                "right_rad": np.array(right),
            }
        if self._enc:
            seq, t, theta, q = zip(*self._enc)
            batch[topics.TOPIC_SEA_STATE] = {
                "stamp_ns": np.array(t, np.int64),
                "seq": np.array(seq, np.uint32),
                "theta_rad": np.array(theta),
                "q_rad": np.array(q),
            }
        if self._ticks:
            batch[topics.TOPIC_CONTROLLER_TICK] = tick_columns(
                self._ticks, self._imu_seq, self._enc_seq
            )
            self._last_tick = self._ticks[-1]
        if batch:
            self.log.write_batch(batch)
        self._imu, self._enc, self._ticks, self._imu_seq, self._enc_seq = [], [], [], [], []


def tick_table(collector: TickCollector) -> dict[str, np.ndarray]:
    """The ticks collected since the last call as column arrays (TickOutput field names)."""
    table = np.array(collector.take_rows(), dtype=TICK_DTYPE)  # one C loop over the tuples
    return {k: table[k] for k in TICK_FIELDS}


def record_session(
    controller: AANController,
    hardware: Hardware,
    path: str | os.PathLike[str],
    session_info: dict[str, Any],
    **recorder_options: Any,
) -> RunSummary:
    """Run the loop on ``hardware`` and record everything into the MCAP log ``path``.

    ``controller``: the :class:`~gaitsym.control.controller.AANController` to run;
    ``session_info`` are the SessionInfo fields; the controller configuration (as TOML) and
    its ``impaired_side`` are added from the controller unless ``session_info`` gives them.
    ``**recorder_options`` go to :class:`~gaitsym.logs.recorder.Recorder`. The log is written
    atomically unless ``atomic=False`` is given (a live recording should pass
    ``atomic=False`` so a cut session stays readable).
    """
    from gaitsym.control.config import to_toml
    from gaitsym.hardware.base import run

    info = {
        "controller_config_toml": to_toml(controller.config),
        "impaired_side": controller.config.impaired_side,
        **session_info,
    }
    recorder_options.setdefault("atomic", True)
    with McapRecorder(path, info, **recorder_options) as log:
        sink = LogSink(log)
        summary = run(controller, hardware, sink)
        sink.flush()
    return summary
