"""Open-loop replay: sensor streams without logged controller ticks (a gaitsym log that holds
only sensors, a CSV of hip angles from another system, or a foreign log read through a map).
Ticks are laid at the controller rate from the first hip-angle sample and each consumes the
newest sample stamped at or before it (the live rule); there is nothing to compare (verdict
``open-loop``). Without encoder streams the torque loop cannot run: the output is tau_d.

:class:`OpenLoopRun` streams: blocks of samples in, ticks run in batches as soon as every
sample at or before them is known, so memory does not grow with the log. With an output log
(:class:`~gaitsym.replay.outputs.OpenLoopLogWriter`) the inputs as the controller saw them and
the replayed ticks are written in gaitsym's own schema, and that file replays ``match``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from gaitsym.configfile import load_config
from gaitsym.control.config import inert_overrides, with_overrides
from gaitsym.control.controller import AANController, ControllerConfig
from gaitsym.errors import InputError
from gaitsym.hardware.base import run
from gaitsym.hardware.playback import TickCollector
from gaitsym.hardware.recording import tick_table
from gaitsym.hardware.replay import replay_hardware
from gaitsym.logs import Damage
from gaitsym.replay.outputs import OpenLoopLogWriter, TableWriter, consumed_inputs, tick_writer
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
from gaitsym.replay.streams import ENC_COLUMNS, IMU_COLUMNS, SampleBuffer, sensor_streams
from gaitsym.vocabulary import CONTROL_RATE_HZ, SIDES

BATCH_TICKS = 2500
"""Ticks run per batch (10 s at 250 Hz)."""


class OpenLoopRun:
    """The streaming open-loop replay (see the module docstring).

    Call :meth:`add` with blocks of HipAngles / SeaState columns (``stamp_ns``, ``seq``,
    ``left_rad``, ``right_rad`` / ``theta_rad``, ``q_rad``) and the stamp up to which every
    sample is known, then :meth:`finish`.
    """

    def __init__(
        self,
        cfg: ControllerConfig,
        encoders: bool,
        table: TableWriter | None = None,
        out: OpenLoopLogWriter | None = None,
        rate_hz: float = CONTROL_RATE_HZ,
    ) -> None:
        self.controller = AANController(cfg)
        self.collector = TickCollector()
        self.milestones = Milestones()
        self.quality = PhaseQuality()
        self.asymmetry = AsymmetryErrors()
        self.correlation = HipCorrelation()
        self.encoders = encoders
        self.table, self.out = table, out
        self.period = 1e9 / rate_hz
        self.imu, self.enc = SampleBuffer(), SampleBuffer()
        self.t0: int | None = None
        self.last_imu: int | None = None
        self.next_k = 0
        self.ticks = 0
        self.first_t: int | None = None
        self.last_t: int | None = None
        self.imu_samples = self.enc_samples = 0
        self.both_valid = 0

    def add(
        self,
        imu: dict[str, np.ndarray] | None,
        enc: dict[str, np.ndarray] | None,
        until_ns: int | None,
    ) -> None:
        """Take sample blocks and run every tick at or before ``until_ns``."""
        if imu is not None and len(imu["stamp_ns"]):
            self.imu.add(imu, IMU_COLUMNS)
            self.imu_samples += len(imu["stamp_ns"])
            self.both_valid += int(
                np.sum(np.isfinite(imu["left_rad"]) & np.isfinite(imu["right_rad"]))
            )
            self.correlation.add(imu["left_rad"], imu["right_rad"])
            if self.t0 is None:
                self.t0 = int(imu["stamp_ns"][0])
            self.last_imu = int(imu["stamp_ns"][-1])
            if self.out is not None:
                self.out.add_samples("/gaitsym/hip_angles", imu, IMU_COLUMNS)
        if enc is not None and len(enc["stamp_ns"]):
            self.enc.add(enc, ENC_COLUMNS)
            self.enc_samples += len(enc["stamp_ns"])
            if self.out is not None:
                self.out.add_samples("/gaitsym/sea_state", enc, ENC_COLUMNS)
        if until_ns is not None:
            self._run_until(until_ns)

    def finish(self) -> None:
        """Run the ticks up to the last hip-angle sample."""
        if self.last_imu is not None:
            self._run_until(self.last_imu)

    def _tick(self, k: int) -> int:
        assert self.t0 is not None
        return self.t0 + int(round(k * self.period))

    def _run_until(self, until_ns: int) -> None:
        if self.t0 is None or self.last_imu is None:
            return
        until_ns = min(until_ns, self.last_imu)  # no tick after the last hip-angle sample
        if until_ns < self.t0:
            return
        end = int((until_ns - self.t0) // self.period) + 1
        while end > self.next_k and self._tick(end - 1) > until_ns:
            end -= 1
        while self.next_k < end:
            k1 = min(end, self.next_k + BATCH_TICKS)
            assert self.t0 is not None
            ticks = self.t0 + np.round(np.arange(self.next_k, k1) * self.period).astype(np.int64)
            self._batch(ticks)
            self.next_k = k1

    def _batch(self, ticks: np.ndarray) -> None:
        streams = sensor_streams(self.imu, self.enc)
        hw = replay_hardware(streams, ticks)
        n_episodes = len(self.collector.episodes)
        run(self.controller, hw, self.collector)
        replayed = tick_table(self.collector)
        self.milestones.update(replayed)
        self.quality.update(replayed)
        self.asymmetry.update(replayed)
        if self.table is not None:
            self.table(replayed, None, consumed_inputs(hw, self.encoders))
        if self.out is not None:
            self.out.add_ticks(replayed, hw, self.collector.episodes[n_episodes:])
        self.ticks += len(ticks)
        if self.first_t is None:
            self.first_t = int(ticks[0])
        self.last_t = int(ticks[-1])
        for buf in (self.imu, self.enc):
            t = buf.get("stamp_ns")
            i = int(np.searchsorted(t, ticks[-1], side="right")) - 1
            if i > 0:
                buf.trim(int(t[i]))

    def result(
        self,
        source: str,
        cfg: ControllerConfig,
        info: dict[str, Any] | None,
        notes: list[str],
        damage: Damage | None,
        **extra: Any,
    ) -> ReplayResult:
        """The ReplayResult of the finished run."""
        torque_loop = self.enc_samples > 0
        if not torque_loop:
            notes.append("no encoder streams: the torque loop was skipped and tau_d is the output")
        notes.extend(quality_notes(self.quality, self.correlation.r, self.first_t, self.ticks))
        if cfg.mode == "hil":
            notes.append(
                "open-loop replay in mode hil: no human responded to the assistance, so the "
                "optimisation's 'optimum' is not a result about a person (only the estimation "
                "side and the mechanics of the schedule are meaningful)"
            )
        return ReplayResult(
            source=source,
            verdict="open-loop",
            ticks=self.ticks,
            duration_s=0.0
            if self.first_t is None or self.last_t is None
            else (self.last_t - self.first_t) * 1e-9,
            first_divergence=None,
            max_abs_diff={},
            episodes=tuple(self.collector.episodes),
            optimization=optimization_summary(
                self.collector.episodes, self.controller, self.milestones
            ),
            stride_frequency_hz=stride_frequency(self.controller),
            damaged=damage,
            gap_ticks=0,
            session_info=info,
            counterfactual=False,
            torque_loop=torque_loop,
            config=cfg,
            notes=tuple(notes),
            asymmetry=self.asymmetry.summary(),
            phase_quality=dict(self.quality.counts),
            hip_correlation=self.correlation.r,
            kept_ticks=None if self.table is None or not self.table.keep else self.table.frame(),
            **extra,
        )


# ---------------------------------------------------------------------- configuration
def resolve_config(
    config: ControllerConfig | str | os.PathLike | None,
    overrides: list[str] | None,
    logged: ControllerConfig | None,
    notes: list[str],
) -> tuple[ControllerConfig, str]:
    """The configuration a replay runs and where its mode comes from: ``config`` (an object,
    or a TOML file), else the log's, else the defaults; then the overrides. An override the
    resulting configuration does not read is a ``WARNING`` line in ``notes``."""
    if config is None:
        cfg = logged if logged is not None else ControllerConfig()
        where = "the log's configuration" if logged is not None else "the defaults"
    elif isinstance(config, ControllerConfig):
        cfg, where = config, "the given configuration"
    else:
        cfg, where = load_config(config), f"the configuration file {config}"
    if overrides:
        cfg = with_overrides(cfg, list(overrides))
        notes.extend(f"WARNING {line}" for line in inert_overrides(cfg, list(overrides)))
        if any(o.split("=", 1)[0].strip() == "mode" for o in overrides):
            where = "an override"
    return cfg, where


def declared_side(
    config: ControllerConfig | str | os.PathLike | None,
    overrides: list[str] | None,
    impaired_side: str | None,
    map_side: str | None,
    log_side: str | None,
) -> tuple[str | None, str]:
    """The impaired side an open-loop replay was told, and who said it (None: nobody).

    In order: the ``impaired_side`` argument, an ``impaired_side=`` override, a configuration
    (a ControllerConfig object, or a TOML file that sets it), the map, the log."""
    if impaired_side is not None:
        return impaired_side, "the impaired_side argument"
    for item in reversed(overrides or []):
        key, _, value = item.partition("=")
        if key.strip() == "impaired_side":
            return value.strip().strip("\"'"), "an override"
    if isinstance(config, ControllerConfig):
        return config.impaired_side, "the given configuration"
    if config is not None:
        import tomllib

        try:
            side = tomllib.loads(Path(config).read_text(encoding="utf-8")).get("impaired_side")
        except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError):
            side = None  # load_config reports the problem
        if side is not None:
            return str(side), f"the configuration file {config}"
    if map_side:
        return map_side, "the map"
    if log_side in SIDES:
        return log_side, "the log"
    return None, ""


def require_side(
    source: str,
    config: ControllerConfig | str | os.PathLike | None,
    overrides: list[str] | None,
    impaired_side: str | None,
    map_side: str | None = None,
    log_side: str | None = None,
) -> tuple[list[str], str]:
    """(the overrides that set the side an open-loop replay was told, who said it);
    InputError when no one said it (a guessed side would compute the wrong asymmetry, never
    silently ``left``)."""
    side, who = declared_side(config, overrides, impaired_side, map_side, log_side)
    if side is None:
        raise InputError(
            f"{source}: which side is impaired is not known (the input does not say it); give "
            'impaired_side ("left" or "right") in the map file or as a replay option',
            option="impaired_side",
        )
    return [*(overrides or []), f"impaired_side={side}"], who


# ---------------------------------------------------------------------- a gaitsym log
def open_loop_from_log(
    chunks: Iterator[dict[str, np.ndarray]],
    path: str | Path,
    cfg: ControllerConfig,
    hip_topic: str,
    sea_topic: str | None,
    encoders: bool,
    info: dict[str, Any] | None,
    notes: list[str],
    table: TableWriter | None,
    out: OpenLoopLogWriter | None,
    progress: Callable[[], None] | None,
    damage: Callable[[], Damage | None],
    side_error: InputError | None = None,
    **extra: Any,
) -> ReplayResult:
    """A gaitsym log's sensor streams replayed open loop, chunk by chunk. ``side_error``
    (the log does not say the impaired side) is raised at the first hip-angle sample, so a
    log without any intact sample reports that instead."""
    job = OpenLoopRun(cfg, encoders, table, out)
    for chunk in chunks:
        imu = chunk.get(hip_topic)
        if side_error is not None and imu is not None and len(imu):
            raise side_error
        enc = chunk.get(sea_topic) if sea_topic is not None else None
        until = None if imu is None or not len(imu) else int(imu["stamp_ns"][-1])
        job.add(_cols(imu, IMU_COLUMNS), _cols(enc, ENC_COLUMNS), until)
        if progress is not None:
            progress()
    job.finish()
    if job.imu_samples == 0:
        d = damage()
        suffix = f" ({d.describe()})" if d is not None else ""
        raise InputError(
            f"{path}: the hip-angle channel {hip_topic} holds no intact message{suffix}; "
            "nothing to replay"
        )
    return job.result(str(path), cfg, info, notes, damage(), **extra)


def _cols(data: np.ndarray | None, names: tuple[str, ...]) -> dict[str, np.ndarray] | None:
    if data is None or not len(data):
        return None
    return {n: np.asarray(data[n]) for n in names}


# ---------------------------------------------------------------------- a CSV
CSV_COLUMNS = ("time_s", "hip_left_deg", "hip_right_deg")
CSV_ENCODER_COLUMNS = ("theta_deg", "q_deg")
CSV_BLOCK_S = 60.0


def replay_csv(
    path: str | Path,
    *,
    config: ControllerConfig | str | os.PathLike | None = None,
    overrides: list[str] | None = None,
    table_path: str | Path | None = None,
    out_path: str | Path | None = None,
    impaired_side: str | None = None,
    keep_ticks: bool = True,
) -> ReplayResult:
    """Open-loop replay of a CSV of hip angles from another system (the file at ``path``).

    ``config`` (a ControllerConfig or a TOML file; default the defaults) and ``overrides``
    (``section.key=value``) set the controller; ``table_path`` (.csv or .parquet) gets one row
    per replayed tick.

    Columns: ``time_s, hip_left_deg, hip_right_deg`` (flexion positive), optionally
    ``theta_deg, q_deg`` (SEA encoders). Empty cells are missing samples. The impaired side
    must be said (``impaired_side``, an override or a configuration that sets it).

    Parameters
    ----------
    path
        The CSV file.
    config
        A ControllerConfig or a TOML file (default: the defaults).
    overrides
        ``section.key=value`` items applied on top of the configuration.
    table_path
        A ``.csv`` or ``.parquet`` file that gets one row per replayed tick.
    out_path
        An MCAP file that gets the inputs and the replayed ticks as a gaitsym log (which
        replays ``match``).
    impaired_side
        ``"left"`` or ``"right"``.
    keep_ticks
        Keep the ticks in memory as :attr:`ReplayResult.tick_table` (see
        :func:`gaitsym.replay.replay_log`).
    """
    import contextlib

    import pandas as pd

    p = Path(path)
    try:
        frame = pd.read_csv(p)
    except (OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise InputError(
            f"{p}: cannot read as CSV ({exc}); expected columns {', '.join(CSV_COLUMNS)}"
        ) from None
    missing = [c for c in CSV_COLUMNS if c not in frame.columns]
    if missing:
        raise InputError(
            f"{p}: missing column(s) {', '.join(missing)}; found {', '.join(map(str, frame.columns))}; "
            f"expected {', '.join(CSV_COLUMNS)} (+ optional {', '.join(CSV_ENCODER_COLUMNS)})"
        )
    try:
        values = {
            c: pd.to_numeric(frame[c], errors="raise").to_numpy(dtype=float)
            for c in CSV_COLUMNS + tuple(c for c in CSV_ENCODER_COLUMNS if c in frame.columns)
        }
    except (ValueError, TypeError) as exc:
        raise InputError(
            f"{p}: non-numeric value ({exc}); every cell must be a number or empty"
        ) from None
    t = values["time_s"]
    if len(t) < 2 or np.isnan(t).any() or np.any(np.diff(t) <= 0):
        bad = int(np.flatnonzero(~(np.diff(t) > 0))[0]) + 2 if len(t) >= 2 else 0
        raise InputError(
            f"{p}: time_s must be present and strictly increasing (row {bad}); sort or fix the file"
        )
    overrides, side_reason = require_side(str(p), config, overrides, impaired_side)
    notes = ["a CSV of sensor streams: open-loop replay, nothing to compare"]
    cfg, mode_reason = resolve_config(config, overrides, None, notes)
    t_ns = np.round((t - t[0]) * 1e9).astype(np.int64)
    has_enc = all(c in values for c in CSV_ENCODER_COLUMNS)
    seq = np.arange(len(t), dtype=np.int64)
    with contextlib.ExitStack() as stack:
        table = tick_writer(stack, table_path, keep_ticks)
        out = (
            stack.enter_context(
                OpenLoopLogWriter(
                    out_path,
                    _converted_info(cfg, int(t_ns[0]), f"converted from the CSV {p.name}"),
                )
            )
            if out_path
            else None
        )
        job = OpenLoopRun(cfg, has_enc, table, out)
        block = int(round(CSV_BLOCK_S * 1e9))
        for lo in range(0, int(t_ns[-1]) + 1, block):
            rows = np.flatnonzero((t_ns >= lo) & (t_ns < lo + block))
            if not len(rows):
                continue
            imu = {
                "stamp_ns": t_ns[rows],
                "seq": seq[rows],
                "left_rad": np.radians(values["hip_left_deg"][rows]),
                "right_rad": np.radians(values["hip_right_deg"][rows]),
            }
            enc = (
                {
                    "stamp_ns": t_ns[rows],
                    "seq": seq[rows],
                    "theta_rad": np.radians(values["theta_deg"][rows]),
                    "q_rad": np.radians(values["q_deg"][rows]),
                }
                if has_enc
                else None
            )
            job.add(imu, enc, int(t_ns[rows[-1]]))
        job.finish()
    return job.result(
        str(p),
        cfg,
        None,
        notes,
        None,
        mode_reason=mode_reason,
        replay_reason="a CSV holds sensor streams only",
        source_kind="csv",
        side_reason=side_reason,
    )


def _converted_info(cfg: ControllerConfig, stamp_ns: int, notes: str) -> dict[str, Any]:
    from gaitsym.replay.outputs import replay_session_info

    return replay_session_info(None, cfg, stamp_ns=stamp_ns, notes=notes)
