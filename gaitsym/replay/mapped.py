"""Replay the controller on a log gaitsym did not write, through a map file: a ROS 2 MCAP
file, a rosbag2 folder or a ROS 1 bag with standard messages on the lab's own topics.

The recording is read chunk by chunk (:func:`gaitsym.logs.foreign.open_source`), the mapped
topics decoded (:class:`gaitsym.logs.foreign.ChannelDecoder`), converted and merged into the
controller's inputs (:class:`gaitsym.replay.convert.MappedStreams`) and replayed open loop
(:class:`gaitsym.replay.open_loop.OpenLoopRun`): memory does not grow with the log.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import Any

from gaitsym.configfile import config_from_session
from gaitsym.control.controller import ControllerConfig
from gaitsym.errors import InputError
from gaitsym.logs.foreign import ChannelDecoder, FieldPathError, open_source
from gaitsym.replay.convert import MappedStreams
from gaitsym.replay.mapping import bind_map, load_map, map_error
from gaitsym.replay.open_loop import OpenLoopRun, require_side, resolve_config
from gaitsym.replay.outputs import OpenLoopLogWriter, replay_session_info, tick_writer
from gaitsym.replay.result import ReplayResult
from gaitsym.vocabulary import ProgressFn


def replay_mapped(
    path: str | os.PathLike,
    map_path: str | os.PathLike,
    *,
    config: ControllerConfig | str | os.PathLike | None = None,
    overrides: list[str] | None = None,
    table_path: str | Path | None = None,
    out_path: str | Path | None = None,
    progress: ProgressFn | None = None,
    impaired_side: str | None = None,
    keep_ticks: bool = True,
) -> ReplayResult:
    """Open-loop replay of the recording at ``path`` with the inputs the map file
    ``map_path`` gives.

    ``config``, ``overrides``, ``table_path``, ``out_path``, ``progress`` (bytes read of
    the recording's bytes), ``impaired_side`` and ``keep_ticks`` are those of
    :func:`gaitsym.replay.replay_log`.

    InputError (naming the map key) for a map that does not fit the recording; a damaged
    recording is replayed up to its damage and reported in ``ReplayResult.damaged``.
    """
    input_map = load_map(map_path)
    notes: list[str] = []
    with contextlib.ExitStack() as stack:
        source = stack.enter_context(open_source(path))
        notes.extend(source.notes)
        decoders = bind_map(input_map, source.channels)
        by_key: dict[tuple[int, int], ChannelDecoder] = {
            d.channel.key: d for ds in decoders.values() for d in ds
        }
        info = source.session_info()
        logged = config_from_session(info)
        overrides, side_reason = require_side(
            str(path),
            config,
            overrides,
            impaired_side,
            input_map.impaired_side,
            (info or {}).get("impaired_side") or None,
        )
        cfg, mode_reason = resolve_config(config, overrides, logged, notes)
        if logged is None and config is None:
            notes.append("the recording carries no controller configuration: the defaults ran")
        streams = MappedStreams(input_map, int(round(cfg.max_sample_age_s * 1e9)))
        table = tick_writer(stack, table_path, keep_ticks)
        out = None
        if out_path:
            session = replay_session_info(
                info,
                cfg,
                notes=f"converted by gaitsym replay from {Path(path).name} with the map "
                f"{Path(map_path).name}",
            )
            out = stack.enter_context(OpenLoopLogWriter(out_path, session))
        job = OpenLoopRun(cfg, streams.has_encoders, table, out)
        try:
            for group in source.iter_blocks(input_map.topics):
                for block in group:
                    decoder = by_key.get(block.channel.key)
                    if decoder is None:
                        continue
                    try:
                        streams.add(decoder.decode(block))
                    except FieldPathError as exc:
                        raise map_error(input_map, exc, block.channel) from None
                job.add(*streams.emit())
                if progress is not None:
                    progress(min(source.position, source.total_bytes), source.total_bytes)
            job.add(*streams.emit(final=True))
        except InputError as exc:
            message = str(exc)
            if message.startswith("["):
                raise InputError(f"{input_map.path}: {message}") from None
            raise
        job.finish()
        damage = source.damage
        reports = streams.reports()
        for decs in decoders.values():
            for d in decs:
                notes.extend(d.stats.notes)
        for r in reports:
            r.type_name = ", ".join(sorted({d.channel.type_name for d in decoders[r.spec.topic]}))
            r.stamp = ", ".join(sorted({d.stats.stamp for d in decoders[r.spec.topic]}))
            _check_input(input_map.path, r, damage is not None)
            notes.extend(r.notes)
        if job.imu_samples and not job.both_valid:
            raise InputError(
                f"{input_map.path}: [hip.left] and [hip.right] never overlap in time (no "
                "stamp at which both have a sample within max_sample_age_s); check that both "
                'topics are stamped on one clock (stamp = "log_time" uses the log times)'
            )
        if job.imu_samples == 0:
            suffix = f" ({damage.describe()})" if damage is not None else ""
            raise InputError(f"{path}: no intact message on the mapped topics{suffix}")
    return job.result(
        str(path),
        cfg,
        info,
        notes,
        damage,
        mode_reason=mode_reason,
        replay_reason="a map file gives the inputs: open-loop replay of the converted streams",
        source_kind=source.kind,
        side_reason=side_reason,
        inputs=tuple(r.to_dict() for r in reports),
        map_path=input_map.path,
    )


def _check_input(map_path: str, report: Any, damaged: bool) -> None:
    """An input that delivered nothing usable is an error naming its key; late and skipped
    samples are notes."""
    spec = report.spec
    if report.late:
        report.notes.append(
            f"[{spec.section}] {report.late} samples arrived more than 2 s behind the other "
            "topics (a different clock?) and were dropped"
        )
    if report.skipped:
        what = (
            "quaternions not finite or with a norm off 1 by more than 0.1"
            if spec.kind == "orientation"
            else "values not finite"
        )
        report.notes.append(f"[{spec.section}] {report.skipped} samples skipped ({what})")
    if report.used == 0 and not damaged and report.late:
        key = "relative_to" if spec.relative_to else "stamp"
        raise InputError(
            f"{map_path}: [{spec.section}] {key}: no overlap in time: its {report.late} samples "
            "are stamped more than 2 s away from the other topics' (different clocks?); "
            'stamp = "log_time" uses the log times'
        )
    if report.used == 0 and not damaged:
        reason = (
            f"all {report.samples} of them were skipped ({'zero, NaN or non-unit quaternions: does the IMU publish an orientation?' if spec.kind == 'orientation' else 'not finite'})"
            if report.samples and report.skipped >= report.samples
            else "no usable sample"
        )
        raise InputError(f"{map_path}: [{spec.section}] topic = {spec.topic!r}: {reason}")
