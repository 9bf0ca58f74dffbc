"""Replay a session: re-run the controller on logged sensor streams and compare.

Verified replay (a log with controller ticks): the log is read chunk by chunk (memory does
not grow with its length); every logged tick is re-run through
:class:`~gaitsym.hardware.replay.ReplayHardware` and the one control loop with exactly
the samples it consumed live, and every output field is compared bit for bit with the
logged one. The verdict is ``match`` (all equal) or ``diverged`` (the first divergent tick
and field, and the largest difference per field).

Open-loop replay (sensor streams only: an MCAP log without ticks, or a CSV of hip angles
from another system): ticks are laid at the controller rate and the commands computed;
there is nothing to compare (verdict ``open-loop``). Without encoder streams the torque
loop cannot run: the output is tau_d.

Counterfactual replay (other controller parameters than the log's): the comparison still
runs, but only the estimation side is meaningful, because the human's response to the
changed assistance is not in the log.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gaitsym.control.config import from_toml, to_toml, with_overrides
from gaitsym.control.controller import FLAG_HIL_CONVERGED, MODES, AANController, ControllerConfig
from gaitsym.control.hil import EpisodeResult
from gaitsym.errors import InputError
from gaitsym.hardware.base import run
from gaitsym.hardware.recording import TICK_FIELDS, TickCollector, tick_columns
from gaitsym.hardware.replay import ReplayHardware, SensorStreams, open_loop_ticks
from gaitsym.logs import topics
from gaitsym.logs.reader import Damage, LogReader

COMPARED_FIELDS = tuple(f for f in TICK_FIELDS if f != "t_ns")
"""Every logged tick output except its time stamp (an input)."""

SAMPLE_WINDOW_NS = 2_000_000_000
"""Samples kept behind the oldest pending tick while streaming (consumed samples are newer)."""


@dataclass(frozen=True)
class Divergence:
    """The first tick at which a replayed output differs from the logged one."""

    tick: int
    time_s: float
    field: str
    logged: float
    replayed: float

    def to_dict(self) -> dict[str, Any]:
        return {"tick": self.tick, "time_s": self.time_s, "field": self.field,
                "logged": _json_number(self.logged), "replayed": _json_number(self.replayed)}


@dataclass(frozen=True)
class Optimization:
    """Where the human-in-the-loop optimisation stopped (from the replayed episodes)."""

    converged: bool
    episodes: int
    gait_cycles: int
    duration_s: float
    k_theta: float
    k_phi: float

    def to_dict(self) -> dict[str, Any]:
        return dict(vars(self))


@dataclass(frozen=True)
class ReplayResult:
    """Everything ``gaitsym replay`` reports (``to_dict`` is the stable JSON interface)."""

    source: str
    verdict: str
    ticks: int
    duration_s: float
    first_divergence: Divergence | None
    max_abs_diff: dict[str, float]
    episodes: tuple[EpisodeResult, ...]
    optimization: Optimization | None
    stride_frequency_hz: dict[str, float]
    damaged: Damage | None
    gap_ticks: int
    session_info: dict[str, Any] | None
    counterfactual: bool
    torque_loop: bool
    config: ControllerConfig
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        dmg = None
        if self.damaged is not None:
            d = self.damaged
            dmg = {"reason": d.reason, "recovered_messages": d.recovered_messages,
                   "bytes_read": d.bytes_read, "file_bytes": d.file_bytes,
                   "expected_messages": d.expected_messages, "description": d.describe()}
        info = self.session_info or {}
        return {
            "source": self.source,
            "verdict": self.verdict,
            "ticks": self.ticks,
            "duration_s": self.duration_s,
            "first_divergence": None if self.first_divergence is None else self.first_divergence.to_dict(),
            "max_abs_diff": {k: _json_number(v) for k, v in self.max_abs_diff.items()},
            "episodes": [{"index": e.index, "k_theta": e.k_theta, "k_phi": e.k_varphi,
                          "objective": _json_number(e.objective), "phase": e.phase,
                          "converged": e.converged} for e in self.episodes],
            "optimization": None if self.optimization is None else self.optimization.to_dict(),
            "stride_frequency_hz": {k: _json_number(v) for k, v in self.stride_frequency_hz.items()},
            "damaged": dmg,
            "gap_ticks": self.gap_ticks,
            "counterfactual": self.counterfactual,
            "torque_loop": self.torque_loop,
            "session": {k: info.get(k) for k in ("session_id", "subject", "condition", "protocol_phase",
                                                 "impaired_side", "mode", "software_version")
                        if k in info},
            "notes": list(self.notes),
        }


def _json_number(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


# ---------------------------------------------------------------------------- comparison
class _Comparator:
    """Bitwise comparison of replayed vs logged ticks, accumulated chunk by chunk."""

    def __init__(self) -> None:
        self.first: Divergence | None = None
        self.max_abs: dict[str, float] = {f: 0.0 for f in COMPARED_FIELDS}
        self.t0_ns: int | None = None

    def compare(self, logged: dict[str, np.ndarray], replayed: dict[str, np.ndarray]) -> None:
        stamps = logged["stamp_ns"]
        if self.t0_ns is None and len(stamps):
            self.t0_ns = int(stamps[0])
        first_bad = None
        for name in COMPARED_FIELDS:
            a = np.asarray(logged[name])
            b = np.asarray(replayed[name]).astype(a.dtype) if a.dtype.kind != "f" else np.asarray(replayed[name], dtype=a.dtype)
            if a.dtype.kind == "f":
                same = a.view(np.uint64 if a.itemsize == 8 else np.uint32) == b.view(np.uint64 if b.itemsize == 8 else np.uint32)
                with np.errstate(invalid="ignore"):
                    diff = np.abs(a.astype(np.float64) - b.astype(np.float64))
                diff = np.where(same, 0.0, np.where(np.isnan(diff), np.inf, diff))
            else:
                same = a == b
                diff = np.abs(a.astype(np.float64) - b.astype(np.float64))
            if len(diff):
                self.max_abs[name] = max(self.max_abs[name], float(diff.max()))
            bad = np.flatnonzero(~same)
            if len(bad) and (first_bad is None or bad[0] < first_bad[0]):
                first_bad = (int(bad[0]), name, a, b)
        if first_bad is not None and self.first is None:
            i, name, a, b = first_bad
            self.first = Divergence(
                tick=int(logged["tick"][i]),
                time_s=(int(stamps[i]) - (self.t0_ns or 0)) * 1e-9,
                field=name, logged=float(a[i]), replayed=float(b[i]),
            )


class _Milestones:
    """When the HIL schedule started and stopped, from the replayed ticks."""

    def __init__(self) -> None:
        self.hil_start_ns: int | None = None
        self.hil_stop_ns: int | None = None
        self.last_ns: int | None = None

    def update(self, replayed: dict[str, np.ndarray]) -> None:
        t = replayed["t_ns"]
        if not len(t):
            return
        self.last_ns = int(t[-1])
        if self.hil_start_ns is None:
            hil = np.flatnonzero(replayed["mode"] == MODES.index("hil"))
            if len(hil):
                self.hil_start_ns = int(t[hil[0]])
        if self.hil_stop_ns is None:
            done = np.flatnonzero(replayed["flags"] & FLAG_HIL_CONVERGED)
            if len(done):
                self.hil_stop_ns = int(t[done[0]])


# ---------------------------------------------------------------------------- streaming
@dataclass
class _Buffer:
    """Sensor samples of the last chunks (column lists of numpy arrays)."""

    cols: dict[str, list[np.ndarray]] = field(default_factory=dict)

    def add(self, data: np.ndarray, names: tuple[str, ...]) -> None:
        for n in names:
            self.cols.setdefault(n, []).append(np.asarray(data[n]))

    def get(self, name: str) -> np.ndarray:
        parts = self.cols.get(name, [])
        if not parts:
            return np.array([], dtype=np.int64 if name in ("stamp_ns", "seq") else np.float64)
        if len(parts) > 1:
            self.cols[name] = parts = [np.concatenate(parts)]
        return parts[0]

    def trim(self, keep_from_ns: int) -> None:
        t = self.get("stamp_ns")
        if not len(t):
            return
        cut = int(np.searchsorted(t, keep_from_ns))
        for n in list(self.cols):
            self.cols[n] = [self.get(n)[cut:]]


def _streams(imu: _Buffer, enc: _Buffer) -> SensorStreams:
    has_enc = len(enc.get("stamp_ns")) > 0
    return SensorStreams(
        imu_seq=imu.get("seq"), imu_t_ns=imu.get("stamp_ns"),
        hip_left_rad=imu.get("left_rad"), hip_right_rad=imu.get("right_rad"),
        enc_seq=enc.get("seq") if has_enc else None, enc_t_ns=enc.get("stamp_ns") if has_enc else None,
        theta_rad=enc.get("theta_rad") if has_enc else None, q_rad=enc.get("q_rad") if has_enc else None,
    )


def _chunks(reader: LogReader, wanted: Iterable[str]) -> Iterator[dict[str, np.ndarray]]:
    """Per chunk: {topic: structured array} of the wanted fixed-size topics."""
    current: dict[str, list[np.ndarray]] = {}
    chunk = None
    for block in reader.iter_blocks(wanted):
        if block.data is None:
            continue
        if chunk is not None and block.chunk != chunk:
            yield {t: np.concatenate(v) for t, v in current.items()}
            current = {}
        chunk = block.chunk
        current.setdefault(block.topic, []).append(block.data)
    if current:
        yield {t: np.concatenate(v) for t, v in current.items()}


def _topic_by_type(reader: LogReader, type_name: str) -> str | None:
    for ch in reader.channels.values():
        if ch.schema_name == type_name and not ch.topic.startswith("/gaitsym/replay"):
            return ch.topic
    return None


def _config_from_session(info: dict[str, Any] | None, notes: list[str]) -> ControllerConfig:
    text = (info or {}).get("controller_config_toml") or ""
    if not text:
        notes.append("the log carries no controller configuration: replayed with the defaults")
        return ControllerConfig()
    return from_toml(text, source="the log's SessionInfo.controller_config_toml")


ProgressFn = Callable[[int, int], None]


def replay_log(
    path: str | Path,
    config: ControllerConfig | None = None,
    overrides: list[str] | None = None,
    table: Callable[[dict[str, np.ndarray], dict[str, np.ndarray] | None], None] | None = None,
    out: Callable[[dict[str, np.ndarray], dict[str, np.ndarray], dict[str, np.ndarray] | None], None] | None = None,
    progress: ProgressFn | None = None,
) -> ReplayResult:
    """Replay a gaitsym/ROS 2 MCAP log (see the module docstring).

    ``config`` replaces the log's controller configuration and ``overrides``
    (``section.key=value``) are applied on top: either makes the replay counterfactual.
    ``table(replayed_columns, logged_columns_or_None)`` and
    ``out(sensor_columns, replayed_columns, logged_columns)`` receive each replayed chunk
    (for ``--table`` and ``--out``). ``progress(bytes_done, file_bytes)`` is called per chunk.
    """
    notes: list[str] = []
    with LogReader(path) as reader:
        info = reader.read_session_info()
        logged_cfg = _config_from_session(info, notes)
        cfg = config if config is not None else logged_cfg
        if overrides:
            cfg = with_overrides(cfg, list(overrides))
        counterfactual = to_toml(cfg) != to_toml(logged_cfg)
        hip_topic = _topic_by_type(reader, topics.TOPICS[topics.TOPIC_HIP_ANGLES])
        if hip_topic is None:
            raise InputError(
                f"{path}: no hip-angle channel ({topics.TOPICS[topics.TOPIC_HIP_ANGLES]}); "
                "replay needs the thigh-IMU stream (see `gaitsym inspect`)")
        sea_topic = _topic_by_type(reader, topics.TOPICS[topics.TOPIC_SEA_STATE])
        tick_topic = _topic_by_type(reader, topics.TOPICS[topics.TOPIC_CONTROLLER_TICK])
        for t in (hip_topic, sea_topic, tick_topic):
            if t is not None:
                channel_id = next(c.id for c in reader.channels.values() if c.topic == t)
                err = reader.decoder_error(channel_id)
                if err:
                    raise InputError(f"{path}: topic {t} cannot be decoded: {err}")
        if tick_topic is None:
            return _open_loop_from_log(reader, path, cfg, hip_topic, sea_topic, info, notes, table, progress)

        controller = AANController(cfg)
        collector = TickCollector()
        comparator = _Comparator()
        milestones = _Milestones()
        imu, enc = _Buffer(), _Buffer()
        pending: list[np.ndarray] = []
        ticks = gaps = 0
        first_t = last_t = None
        wanted = [t for t in (hip_topic, sea_topic, tick_topic) if t is not None]

        def process(tick_block: np.ndarray) -> None:
            nonlocal ticks, gaps, first_t, last_t
            streams = _streams(imu, enc)
            hw = ReplayHardware(streams, tick_block["stamp_ns"], tick_block["imu_seq"],
                                tick_block["enc_seq"] if sea_topic is not None else None,
                                tick_block["mode"] if "mode" in tick_block.dtype.names else None)
            run(controller, hw, collector)
            replayed = collector.columns()
            milestones.update(replayed)
            logged_all = {n: tick_block[n] for n in tick_block.dtype.names}
            logged = {n: v[hw.tick_index] for n, v in logged_all.items()}
            gaps += len(hw.gap_ticks)
            if len(logged["stamp_ns"]):
                comparator.compare(logged, replayed)
                ticks += len(logged["stamp_ns"])
                first_t = int(logged["stamp_ns"][0]) if first_t is None else first_t
                last_t = int(logged["stamp_ns"][-1])
            if table is not None:
                table(replayed, logged)
            if out is not None:
                out(streams_window(streams, logged_all), replayed, logged_all)

        sent: dict[str, int] = {"imu": -1, "enc": -1}

        def streams_window(streams: SensorStreams, logged_all: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
            """Samples not yet handed to ``out`` up to the last tick of this block."""
            if not len(logged_all["stamp_ns"]):
                return {}
            end_t = int(logged_all["stamp_ns"][-1])
            result = {}
            for key, t, cols in (("imu", streams.imu_t_ns, ("seq", "left_rad", "right_rad")),
                                 ("enc", streams.enc_t_ns, ("seq", "theta_rad", "q_rad"))):
                if t is None:
                    continue
                lo = int(np.searchsorted(t, sent[key], side="right"))
                hi = int(np.searchsorted(t, end_t, side="right"))
                buf = imu if key == "imu" else enc
                result[key] = {"stamp_ns": t[lo:hi], **{c: buf.get(c)[lo:hi] for c in cols}}
                if hi > lo:
                    sent[key] = int(t[hi - 1])
            return result

        for chunk in _chunks(reader, wanted):
            if hip_topic in chunk:
                imu.add(chunk[hip_topic], ("stamp_ns", "seq", "left_rad", "right_rad"))
            if sea_topic is not None and sea_topic in chunk:
                enc.add(chunk[sea_topic], ("stamp_ns", "seq", "theta_rad", "q_rad"))
            # ticks are run one chunk late, so samples stamped with the tick's time that
            # landed in the next chunk are there
            for block in pending:
                process(block)
            pending = [chunk[tick_topic]] if tick_topic in chunk else []
            if pending and len(pending[0]):
                keep = int(pending[0]["stamp_ns"][0]) - SAMPLE_WINDOW_NS
                imu.trim(keep)
                enc.trim(keep)
            if progress is not None:
                progress(min(reader.bytes_scanned, reader.file_bytes) if hasattr(reader, "bytes_scanned")
                         else reader.file_bytes, reader.file_bytes)
        for block in pending:
            process(block)
        damage = reader.damage

    if gaps:
        notes.append(f"{gaps} logged ticks consumed samples missing from the log (gap) and were skipped; "
                     "outputs after a gap can differ from the live run")
    if counterfactual:
        notes.append("counterfactual replay (parameters differ from the log's): the human's response "
                     "to the changed assistance is not in the log, so only the estimation side is comparable")
    verdict = "match" if comparator.first is None and ticks > 0 else "diverged"
    if ticks == 0:
        notes.append("no intact controller tick to compare")
    return ReplayResult(
        source=str(path), verdict=verdict, ticks=ticks,
        duration_s=0.0 if first_t is None else (last_t - first_t) * 1e-9,
        first_divergence=comparator.first, max_abs_diff=comparator.max_abs,
        episodes=tuple(collector.episodes), optimization=_optimization(collector.episodes, controller, milestones),
        stride_frequency_hz=_stride_frequency(controller), damaged=damage, gap_ticks=gaps,
        session_info=info, counterfactual=counterfactual, torque_loop=sea_topic is not None,
        config=cfg, notes=tuple(notes),
    )


def _stride_frequency(controller: AANController) -> dict[str, float]:
    return {"left": controller.osc_left.frequency_hz, "right": controller.osc_right.frequency_hz}


def _optimization(episodes: list[EpisodeResult], controller: AANController, ms: _Milestones) -> Optimization | None:
    """Episodes, gait cycles and time from the start of the HIL schedule to its stop (or
    to the end of the log when it never stopped)."""
    if not episodes:
        return None
    hil = controller.hil
    done = [e for e in episodes if e.converged]
    last = done[0] if done else episodes[-1]
    stop_ns = ms.hil_stop_ns if done else ms.last_ns
    return Optimization(
        converged=bool(done),
        episodes=last.index + 1,
        gait_cycles=(last.index + 1) * hil.config.cycles_per_episode,
        duration_s=((stop_ns or 0) - (ms.hil_start_ns or 0)) * 1e-9,
        k_theta=float(last.next_k_theta if done else hil.params[0]),
        k_phi=float(last.next_k_varphi if done else hil.params[1]),
    )


# ---------------------------------------------------------------------------- open loop
def _open_loop(streams: SensorStreams, cfg: ControllerConfig, source: str, info, notes: list[str],
               table, damage: Damage | None = None) -> ReplayResult:
    controller = AANController(cfg)
    ticks = open_loop_ticks(streams, rate_hz=250.0)
    hw = ReplayHardware(streams, ticks)
    collector = TickCollector()
    run(controller, hw, collector)
    replayed = collector.columns()
    milestones = _Milestones()
    milestones.update(replayed)
    if table is not None:
        table(replayed, None)
    if not streams.has_encoders:
        notes.append("no encoder streams: the torque loop was skipped and tau_d is the output")
    return ReplayResult(
        source=source, verdict="open-loop", ticks=len(ticks), duration_s=(int(ticks[-1]) - int(ticks[0])) * 1e-9,
        first_divergence=None, max_abs_diff={}, episodes=tuple(collector.episodes),
        optimization=_optimization(collector.episodes, controller, milestones),
        stride_frequency_hz=_stride_frequency(controller), damaged=damage, gap_ticks=0,
        session_info=info, counterfactual=False, torque_loop=streams.has_encoders, config=cfg,
        notes=tuple(notes),
    )


def _open_loop_from_log(reader, path, cfg, hip_topic, sea_topic, info, notes, table, progress) -> ReplayResult:
    imu, enc = _Buffer(), _Buffer()
    for chunk in _chunks(reader, [t for t in (hip_topic, sea_topic) if t]):
        if hip_topic in chunk:
            imu.add(chunk[hip_topic], ("stamp_ns", "seq", "left_rad", "right_rad"))
        if sea_topic is not None and sea_topic in chunk:
            enc.add(chunk[sea_topic], ("stamp_ns", "seq", "theta_rad", "q_rad"))
    if not len(imu.get("stamp_ns")):
        raise InputError(f"{path}: the hip-angle channel {hip_topic} holds no intact message")
    notes.append("the log holds no controller ticks: open-loop replay, nothing to compare")
    return _open_loop(_streams(imu, enc), cfg, str(path), info, notes, table, reader.damage)


CSV_COLUMNS = ("time_s", "hip_left_deg", "hip_right_deg")
CSV_ENCODER_COLUMNS = ("theta_deg", "q_deg")


def replay_csv(path: str | Path, config: ControllerConfig | None = None, overrides: list[str] | None = None,
               table=None) -> ReplayResult:
    """Open-loop replay of a CSV of hip angles from another system.

    Columns: ``time_s, hip_left_deg, hip_right_deg`` (flexion positive), optionally
    ``theta_deg, q_deg`` (SEA encoders). Empty cells are missing samples.
    """
    import pandas as pd

    p = Path(path)
    try:
        frame = pd.read_csv(p)
    except (OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise InputError(f"{p}: cannot read as CSV ({exc}); expected columns {', '.join(CSV_COLUMNS)}") from None
    missing = [c for c in CSV_COLUMNS if c not in frame.columns]
    if missing:
        raise InputError(f"{p}: missing column(s) {', '.join(missing)}; found {', '.join(map(str, frame.columns))}; "
                         f"expected {', '.join(CSV_COLUMNS)} (+ optional {', '.join(CSV_ENCODER_COLUMNS)})")
    try:
        values = {c: pd.to_numeric(frame[c], errors="raise").to_numpy(dtype=float)
                  for c in CSV_COLUMNS + tuple(c for c in CSV_ENCODER_COLUMNS if c in frame.columns)}
    except (ValueError, TypeError) as exc:
        raise InputError(f"{p}: non-numeric value ({exc}); every cell must be a number or empty") from None
    t = values["time_s"]
    if len(t) < 2 or np.isnan(t).any() or np.any(np.diff(t) <= 0):
        bad = int(np.flatnonzero(~(np.diff(t) > 0))[0]) + 2 if len(t) >= 2 else 0
        raise InputError(f"{p}: time_s must be present and strictly increasing (row {bad}); sort or fix the file")
    t_ns = np.round((t - t[0]) * 1e9).astype(np.int64)
    has_enc = all(c in values for c in CSV_ENCODER_COLUMNS)
    seq = np.arange(len(t), dtype=np.int64)
    streams = SensorStreams(
        imu_seq=seq, imu_t_ns=t_ns, hip_left_rad=np.radians(values["hip_left_deg"]),
        hip_right_rad=np.radians(values["hip_right_deg"]),
        enc_seq=seq if has_enc else None, enc_t_ns=t_ns if has_enc else None,
        theta_rad=np.radians(values["theta_deg"]) if has_enc else None,
        q_rad=np.radians(values["q_deg"]) if has_enc else None,
    )
    cfg = config or ControllerConfig()
    if overrides:
        cfg = with_overrides(cfg, list(overrides))
    return _open_loop(streams, cfg, str(p), None, [], table)


__all__ = ["COMPARED_FIELDS", "Divergence", "Optimization", "ReplayResult", "replay_csv", "replay_log", "MODES"]
