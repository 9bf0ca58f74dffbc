"""Verified replay: re-run the controller on a log's sensor streams and compare every tick.

The log is read chunk by chunk (memory does not grow with its length); every logged tick is
re-run through replay-mode hardware (:func:`~gaitsym.hardware.replay.replay_hardware`) and the
one control loop with exactly the samples it consumed live, and every output field is compared
bit for bit with the logged one. The verdict is ``match`` (all equal) or ``diverged`` (the
first divergent tick and field, and the largest difference per field). A log without
controller ticks is replayed open loop (:mod:`gaitsym.replay.open_loop`).

Counterfactual replay (other controller parameters than the log's): the comparison still
runs, but only the estimation side is meaningful, because the human's response to the
changed assistance is not in the log.
"""

from __future__ import annotations

import contextlib
import os
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from gaitsym.configfile import config_from_session
from gaitsym.control.config import declares_form, to_toml
from gaitsym.control.controller import AANController, ControllerConfig
from gaitsym.errors import InputError
from gaitsym.hardware.base import run
from gaitsym.hardware.playback import TickCollector
from gaitsym.hardware.recording import tick_table
from gaitsym.hardware.replay import replay_hardware
from gaitsym.logs import LogReader, topics
from gaitsym.replay.compare import Comparator
from gaitsym.replay.open_loop import open_loop_from_log, require_side, resolve_config
from gaitsym.replay.outputs import (
    OpenLoopLogWriter,
    ReplayLogWriter,
    TableWriter,
    consumed_inputs,
    replay_session_info,
    tick_writer,
)
from gaitsym.replay.result import (
    AsymmetryErrors,
    HipCorrelation,
    Milestones,
    PhaseQuality,
    ReplayResult,
    optimization_summary,
    quality_notes,
    stride_frequency,
)
from gaitsym.replay.streams import (
    ENC_COLUMNS,
    IMU_COLUMNS,
    SampleBuffer,
    iter_chunks,
    sensor_streams,
)
from gaitsym.vocabulary import ProgressFn

SAMPLE_WINDOW_NS = 2_000_000_000
"""Samples kept behind the oldest pending tick while streaming (consumed samples are newer)."""

BATCH_TICKS = 2500
"""Ticks replayed per batch (10 s at 250 Hz): amortises the per-batch numpy work while the
memory held stays bounded (a batch, its samples and one more chunk)."""


def _topic_by_type(reader: LogReader, type_name: str) -> str | None:
    for ch in reader.channels.values():
        if ch.schema_name == type_name and not ch.topic.startswith("/gaitsym/replay"):
            return ch.topic
    return None


def _config_from_session(info: dict[str, Any] | None, notes: list[str]) -> ControllerConfig | None:
    config = config_from_session(info)
    if config is None:
        notes.append("the log carries no controller configuration: replayed with the defaults")
        return None
    if not declares_form(tomllib.loads((info or {})["controller_config_toml"])):
        notes.append(
            "the log's configuration predates oscillator.form: replayed with the paper form "
            "it was recorded with"
        )
    return config


def _has_ticks(reader: LogReader, tick_topic: str, hip_topic: str) -> bool:
    """Whether the ControllerTick channel holds messages: from the summary when it is
    intact, else by reading until a tick or SAMPLE_WINDOW_NS of hip angles without one."""
    ids = [c.id for c in reader.channels.values() if c.topic == tick_topic]
    if reader.has_summary and reader.summary_counts is not None:
        return any(reader.summary_counts.get(i, 0) > 0 for i in ids)
    first = None
    for block in reader.iter_blocks([tick_topic, hip_topic]):
        if block.topic == tick_topic and len(block):
            return True
        if block.topic == hip_topic and block.data is not None and len(block):
            t = block.data["stamp_ns"]
            first = int(t[0]) if first is None else first
            if int(t[-1]) - first > SAMPLE_WINDOW_NS:
                return False
    return False


def _is_ros1_bag(p: Path) -> bool:
    with open(p, "rb") as f:
        return f.read(13) == b"#ROSBAG V2.0\n"


def replay_log(
    path: str | Path,
    *,
    config: ControllerConfig | str | os.PathLike | None = None,
    overrides: list[str] | None = None,
    table_path: str | Path | None = None,
    out_path: str | Path | None = None,
    progress: ProgressFn | None = None,
    map_path: str | os.PathLike | None = None,
    impaired_side: str | None = None,
    keep_ticks: bool = True,
) -> ReplayResult:
    """Replay the session log at ``path`` (see the module docstring), or any ROS 2 / ROS 1
    recording through a map file (``map_path``, :func:`gaitsym.replay.mapped.replay_mapped`).

    Parameters
    ----------
    path
        The MCAP session log (or, with ``map_path``, a ROS 2 MCAP file, a rosbag2 folder or
        a ROS 1 bag).
    config
        A ControllerConfig or a TOML file that replaces the log's controller configuration
        (makes a verified replay counterfactual).
    overrides
        ``section.key=value`` items applied on top of the configuration (make a verified
        replay counterfactual).
    table_path
        A ``.csv`` or ``.parquet`` file that gets one row per replayed tick (the columns of
        :attr:`ReplayResult.tick_table`), written atomically while streaming.
    out_path
        An MCAP file: beside a verified replay the logged streams and ticks plus the
        replayed ones; for an open-loop replay the inputs and the replayed ticks in
        gaitsym's schema (a log that replays ``match``). Written atomically while streaming.
    progress
        Called per chunk read as ``progress(bytes_read, file_bytes)``
        (:data:`gaitsym.vocabulary.ProgressFn`).
    map_path
        A map file that says where the controller's inputs are in a log of standard ROS
        messages (docs/your-logs.md).
    impaired_side
        The side to assume, ``"left"`` or ``"right"`` (an open-loop replay needs it when the
        log does not say it).
    keep_ticks
        Keep one row per replayed tick in memory as :attr:`ReplayResult.tick_table`
        (:data:`~gaitsym.replay.outputs.TICK_BYTES` = 241 bytes per tick, about 220 MB per
        hour of log at 250 Hz, twice that briefly while the table is assembled). False for
        long logs: memory then does not grow with the log, and ``tick_table`` raises.

    Returns
    -------
    ReplayResult
        The verdict, the summaries, the episodes and (``keep_ticks``) the ticks.
    """
    p = Path(path)
    if map_path is not None:
        from gaitsym.replay.mapped import replay_mapped

        return replay_mapped(
            p,
            map_path,
            config=config,
            overrides=overrides,
            table_path=table_path,
            out_path=out_path,
            progress=progress,
            impaired_side=impaired_side,
            keep_ticks=keep_ticks,
        )
    if p.is_dir() or (p.is_file() and _is_ros1_bag(p)):
        raise InputError(
            f"{p}: a rosbag2 folder or a ROS 1 bag is replayed through a map file that says "
            "where the hip angles come from (docs/your-logs.md; the inspect command suggests one)"
        )
    notes: list[str] = []
    if impaired_side is not None:
        overrides = [f"impaired_side={impaired_side}", *(overrides or [])]
    with contextlib.ExitStack() as outputs, LogReader(path) as reader:
        info = reader.read_session_info()
        logged_cfg = _config_from_session(info, notes)
        cfg, mode_reason = resolve_config(config, overrides, logged_cfg, notes)
        counterfactual = to_toml(cfg) != to_toml(logged_cfg or ControllerConfig())
        hip_topic = _topic_by_type(reader, topics.TOPICS[topics.TOPIC_HIP_ANGLES])
        if hip_topic is None:
            raise InputError(
                f"{path}: no hip-angle channel ({topics.TOPICS[topics.TOPIC_HIP_ANGLES]}); "
                "replay needs the thigh-IMU stream (see `gaitsym inspect`); for a log of "
                "standard ROS messages, write a map file that says where the hip angles come "
                "from (docs/your-logs.md; the inspect command suggests one)"
            )
        sea_topic = _topic_by_type(reader, topics.TOPICS[topics.TOPIC_SEA_STATE])
        tick_topic = _topic_by_type(reader, topics.TOPICS[topics.TOPIC_CONTROLLER_TICK])
        bo_topic = _topic_by_type(reader, topics.TOPICS[topics.TOPIC_BO_EPISODE])
        for t in (hip_topic, sea_topic, tick_topic):
            if t is not None:
                channel_id = next(c.id for c in reader.channels.values() if c.topic == t)
                err = reader.decoder_error(channel_id)
                if err:
                    raise InputError(f"{path}: topic {t} cannot be decoded: {err}")
        table = tick_writer(outputs, table_path, keep_ticks)
        if tick_topic is None or not _has_ticks(reader, tick_topic, hip_topic):
            why = (
                "the log holds no controller ticks"
                if tick_topic is None
                else "the log's ControllerTick channel is empty (only sensors were recorded)"
            )
            log_side = (info or {}).get("impaired_side") or (
                logged_cfg.impaired_side if logged_cfg is not None else None
            )
            side_error: InputError | None = None
            side_reason = ""
            try:
                overrides, side_reason = require_side(
                    str(path), config, overrides, None, None, log_side
                )
            except InputError as exc:  # raised once the log shows it holds samples to replay
                side_error = exc
            # again with the side the log gives; its warnings are in notes already
            cfg, mode_reason = resolve_config(config, overrides, logged_cfg, [])
            converted = (
                outputs.enter_context(OpenLoopLogWriter(out_path, replay_session_info(info, cfg)))
                if out_path
                else None
            )
            notes.append(f"{why}: open-loop replay, nothing to compare")
            sea_ids = [c.id for c in reader.channels.values() if c.topic == sea_topic]
            counts = reader.summary_counts if reader.has_summary else None
            encoders = sea_topic is not None and (
                counts is None or any(counts.get(i, 0) for i in sea_ids)
            )
            wanted = [t for t in (hip_topic, sea_topic) if t]
            return open_loop_from_log(
                iter_chunks(reader, wanted),
                path,
                cfg,
                hip_topic,
                sea_topic,
                encoders,
                info,
                notes,
                table,
                converted,
                None
                if progress is None
                else lambda: progress(min(reader.position, reader.file_bytes), reader.file_bytes),
                lambda: reader.damage,
                side_error,
                mode_reason=mode_reason,
                replay_reason=why,
                side_reason=side_reason,
            )
        out = outputs.enter_context(ReplayLogWriter(out_path, info, cfg)) if out_path else None
        job = _VerifiedReplay(cfg, hip_topic, sea_topic, tick_topic, table, out)
        wanted = [t for t in (hip_topic, sea_topic, tick_topic, bo_topic) if t is not None]
        for chunk in iter_chunks(reader, wanted):
            job.add_chunk(chunk, chunk.get(bo_topic) if bo_topic else None)
            if progress is not None:
                progress(min(reader.position, reader.file_bytes), reader.file_bytes)
        job.finish()
        damage = reader.damage

    if job.gaps:
        notes.append(
            f"{job.gaps} logged ticks consumed samples missing from the log (gap) and were skipped; "
            "outputs after a gap can differ from the live run"
        )
    if counterfactual:
        notes.append(
            "counterfactual replay (parameters differ from the log's): the human's response "
            "to the changed assistance is not in the log, so only the estimation side is comparable"
        )
    if job.ticks == 0:
        notes.append("no intact controller tick to compare")
    notes.extend(quality_notes(job.quality, job.correlation.r, job.first_t, job.ticks))
    verdict = "match" if job.comparator.first is None and job.ticks > 0 else "diverged"
    return ReplayResult(
        source=str(path),
        verdict=verdict,
        ticks=job.ticks,
        duration_s=job.duration_s(),
        first_divergence=job.comparator.first,
        max_abs_diff=job.comparator.max_abs,
        episodes=tuple(job.collector.episodes),
        optimization=optimization_summary(job.collector.episodes, job.controller, job.milestones),
        stride_frequency_hz=stride_frequency(job.controller),
        damaged=damage,
        gap_ticks=job.gaps,
        session_info=info,
        counterfactual=counterfactual,
        torque_loop=sea_topic is not None,
        config=cfg,
        notes=tuple(notes),
        mode_reason=f"{mode_reason}; the logged mode changes are replayed",
        replay_reason="the log holds controller ticks: each is re-run on the samples it consumed",
        asymmetry=job.asymmetry.summary(),
        phase_quality=dict(job.quality.counts),
        hip_correlation=job.correlation.r,
        kept_ticks=None if table is None or not keep_ticks else table.frame(),
    )


class _VerifiedReplay:
    """Chunk-by-chunk state of a verified replay: sample buffers, controller, comparison.

    Ticks are run at least one chunk late, so that samples stamped at a tick's time which
    landed in the next chunk are there, in batches of about BATCH_TICKS; samples older than
    SAMPLE_WINDOW_NS behind the oldest pending tick are dropped, so memory does not grow with
    the log.
    """

    def __init__(
        self,
        cfg: ControllerConfig,
        hip_topic: str,
        sea_topic: str | None,
        tick_topic: str,
        table: TableWriter | None,
        out: ReplayLogWriter | None,
    ) -> None:
        self.hip_topic, self.sea_topic, self.tick_topic = hip_topic, sea_topic, tick_topic
        self.table, self.out = table, out
        self.controller = AANController(cfg)
        self.collector = TickCollector()
        self.comparator = Comparator()
        self.milestones = Milestones()
        self.asymmetry = AsymmetryErrors()
        self.quality = PhaseQuality()
        self.correlation = HipCorrelation()
        self.imu, self.enc = SampleBuffer(), SampleBuffer()
        self.pending: np.ndarray | None = (
            None  # ticks of the newest chunk (its samples may continue)
        )
        self.ready: list[np.ndarray] = []  # ticks whose next chunk has been read
        self.ticks = self.gaps = 0
        self.first_t: int | None = None
        self.last_t: int | None = None

    def duration_s(self) -> float:
        """Time from the first to the last replayed tick (0 when none was)."""
        if self.first_t is None or self.last_t is None:
            return 0.0
        return (self.last_t - self.first_t) * 1e-9

    def add_chunk(self, chunk: dict[str, np.ndarray], bo_logged: np.ndarray | None) -> None:
        if self.hip_topic in chunk:
            self.imu.add(chunk[self.hip_topic], IMU_COLUMNS)
            self.correlation.add(
                chunk[self.hip_topic]["left_rad"], chunk[self.hip_topic]["right_rad"]
            )
            if self.out is not None:
                self.out.add_samples(topics.TOPIC_HIP_ANGLES, chunk[self.hip_topic], IMU_COLUMNS)
        if self.sea_topic is not None and self.sea_topic in chunk:
            self.enc.add(chunk[self.sea_topic], ENC_COLUMNS)
            if self.out is not None:
                self.out.add_samples(topics.TOPIC_SEA_STATE, chunk[self.sea_topic], ENC_COLUMNS)
        if self.out is not None and bo_logged is not None and len(bo_logged):
            self.out.add_samples(topics.TOPIC_BO_EPISODE, bo_logged, bo_logged.dtype.names or ())
        if self.pending is not None and len(self.pending):
            self.ready.append(self.pending)
        self.pending = chunk.get(self.tick_topic)
        if sum(len(b) for b in self.ready) >= BATCH_TICKS:
            self._process(np.concatenate(self.ready))
            self.ready = []
        oldest = self.ready[0] if self.ready else self.pending
        if oldest is not None and len(oldest):
            keep = int(oldest["stamp_ns"][0]) - SAMPLE_WINDOW_NS
            self.imu.trim(keep)
            self.enc.trim(keep)

    def finish(self) -> None:
        if self.pending is not None and len(self.pending):
            self.ready.append(self.pending)
        self.pending = None
        if self.ready:
            self._process(np.concatenate(self.ready))
            self.ready = []

    def _process(self, tick_block: np.ndarray) -> None:
        names = tick_block.dtype.names or ()
        hw = replay_hardware(
            sensor_streams(self.imu, self.enc),
            tick_block["stamp_ns"],
            tick_block["imu_seq"],
            tick_block["enc_seq"] if self.sea_topic is not None else None,
            tick_block["mode"] if "mode" in names else None,
        )
        n_episodes = len(self.collector.episodes)
        run(self.controller, hw, self.collector)
        replayed = tick_table(self.collector)
        self.milestones.update(replayed)
        self.asymmetry.update(replayed)
        self.quality.update(replayed)
        logged_all = {n: tick_block[n] for n in names}
        logged = {n: v[hw.tick_index] for n, v in logged_all.items()}
        self.gaps += len(hw.gap_ticks)
        if len(logged["stamp_ns"]):
            self.comparator.compare(logged, replayed)
            self.ticks += len(logged["stamp_ns"])
            if self.first_t is None:
                self.first_t = int(logged["stamp_ns"][0])
            self.last_t = int(logged["stamp_ns"][-1])
        if self.table is not None:
            self.table(replayed, logged, consumed_inputs(hw, self.sea_topic is not None))
        if self.out is not None:
            self.out.add_ticks(logged_all, logged, replayed, self.collector.episodes[n_episodes:])
