"""``gaitsym replay FILE``: re-run the controller on a session log and say whether it matches.

Exit codes: 0 match (or open-loop complete), 1 diverged, 2 unusable input, 3 damaged file
whose intact part was replayed.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "file",
        help="a gaitsym session log (MCAP), a CSV of hip angles "
        "(time_s, hip_left_deg, hip_right_deg[, theta_deg, q_deg]), or with --map any ROS 2 "
        "MCAP file, rosbag2 folder or ROS 1 .bag",
    )
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")
    parser.add_argument(
        "--out",
        metavar="REPLAYED.mcap",
        help="write an MCAP: beside a verified replay the logged and the replayed ticks; for "
        "an open-loop replay (CSV, mapped or sensor-only log) the inputs and the replayed ticks "
        "in gaitsym's schema (that file replays `match`)",
    )
    parser.add_argument(
        "--table", metavar="OUT.csv|OUT.parquet", help="write one row per replayed tick"
    )
    add_input_options(parser)
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def add_input_options(parser: argparse.ArgumentParser) -> None:
    """The options that say how an input is replayed: the one definition shared by
    ``gaitsym replay``, ``gaitsym batch replay`` and ``gaitsym sweep`` (read back by
    :func:`input_options`)."""
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a controller parameter, e.g. sync.k_phi=12 (repeatable; "
        "makes the replay counterfactual)",
    )
    parser.add_argument(
        "--config",
        metavar="FILE.toml",
        help="controller configuration to replay with (default: the one in the log)",
    )
    parser.add_argument(
        "--impaired-side",
        choices=("left", "right"),
        help="impaired side, required for an open-loop replay when the input does not say it "
        "(a gaitsym log says it itself; a map can)",
    )
    parser.add_argument(
        "--map",
        dest="map_path",  # the library's name: its errors about the map say (option --map)
        metavar="MAP.toml",
        help="where the controller's inputs come from in a log of standard ROS messages "
        "(docs/your-logs.md; `gaitsym inspect --suggest-map LOG` writes a starter)",
    )


def input_options(args: argparse.Namespace):
    """The :class:`gaitsym.replay.ReplayOptions` of the options of :func:`add_input_options`
    (the map file at its absolute path: a worker's working folder is not this one)."""
    import os

    from gaitsym.configfile import load_config
    from gaitsym.replay import ReplayOptions

    return ReplayOptions(
        config=load_config(args.config) if args.config else None,
        overrides=tuple(args.overrides),
        impaired_side=args.impaired_side,
        map_path=os.path.abspath(args.map_path) if args.map_path else None,
    )


def run(args: argparse.Namespace) -> int:
    from gaitsym.cli._progress import Progress
    from gaitsym.replay import replay_file

    options = input_options(args)
    progress = Progress("replaying", enabled=not args.quiet)
    try:
        result = replay_file(
            Path(args.file),
            options,
            table_path=args.table,
            out_path=args.out,
            progress=progress,
            keep_ticks=False,
        )
    finally:
        progress.close()

    if args.json:
        print(json.dumps(result.to_dict(), indent=2, sort_keys=False))
    else:
        print(render_summary(result))
    if result.damaged is not None:
        return 3
    return 1 if result.verdict == "diverged" else 0


def _fmt(x: float, digits: int = 4) -> str:
    return "nan" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}g}"


def _describe_input(entry: dict) -> str:
    """One mapped input in one line."""
    name = entry.get("section", "")
    where = f"{entry['topic']}.{entry['field']}" + (
        f"[{entry['joint']}]" if entry.get("joint") else ""
    )
    if entry["kind"] == "orientation":
        rel = f" relative to {entry['relative_to']}" if entry.get("relative_to") else ""
        axis = entry.get("axis") or []
        how = f"twist about [{', '.join(f'{x:.3f}' for x in axis)}] ({entry['axis_source']}){rel}"
    else:
        how = f"{entry['units']}"
    extra = ""
    if entry.get("skipped_samples"):
        extra += f", {entry['skipped_samples']} skipped"
    if entry.get("late_samples"):
        extra += f", {entry['late_samples']} late"
    return (
        f"{name:13s} {where} ({entry['type']}): {how}; {entry['used_samples']} samples, "
        f"time from {entry['stamp']}{extra}"
    )


def render_phase_quality(result) -> str:
    """One line: the oscillator form and the ticks per phase-quality flag."""
    form = result.config.oscillator.form
    r = result.hip_correlation
    corr = "" if r is None or math.isnan(r) else f"; hip channels r = {r:+.2f}"
    if form == "paper":
        return f"phase      paper form (eqs. 1-7, no quality flags){corr}"
    q = result.phase_quality
    return (
        f"phase      robust form, ticks: {q.get('low_amplitude', 0)} low amplitude, "
        f"{q.get('frozen_input', 0)} frozen input, {q.get('slip_corrected', 0)} slip corrections, "
        f"{q.get('sign_inverted', 0)} sign-inverted, {q.get('phase_untrusted', 0)} untrusted "
        f"(no assistance){corr}"
    )


def render_summary(result) -> str:
    """The human-readable replay report."""
    lines = []
    info = result.session_info or {}
    if info:
        who = " / ".join(
            str(info.get(k) or "-") for k in ("subject", "condition", "protocol_phase")
        )
        lines.append(
            f"session    {who}  (impaired side {info.get('impaired_side') or '?'}, "
            f"recorded by gaitsym {info.get('software_version') or '?'} in mode {info.get('mode') or '?'})"
        )
    lines.append(
        f"source     {result.source}" + (f"  (map {result.map_path})" if result.map_path else "")
    )
    lines.append(
        f"replay     {'verified' if result.verdict != 'open-loop' else 'open loop'}: {result.replay_reason}"
    )
    lines.append(
        f"mode       {result.mode} ({result.mode_reason}); impaired side "
        f"{result.config.impaired_side} ({result.side_reason or 'the configuration'})"
    )
    for entry in result.inputs:
        lines.append(f"input      {_describe_input(entry)}")
    rate = result.ticks / result.duration_s if result.duration_s > 0 else float("nan")
    lines.append(
        f"duration   {result.duration_s:.2f} s, {result.ticks} ticks ({rate:.1f} Hz)"
        + ("" if result.torque_loop else ", torque loop skipped (no encoders): output is tau_d")
    )
    if result.episodes:
        lines.append("BO trace   episode  phase  K_theta  K_varphi  objective")
        for e in result.episodes:
            lines.append(
                f"           {e.index:7d}  {e.phase:5s}  {e.k_theta:7.3f}  {e.k_varphi:8.3f}  "
                f"{_fmt(e.objective, 5):>9s}{'  (stopped)' if e.converged and e.phase != 'hold' else ''}"
            )
    opt = result.optimization
    if opt is not None:
        if opt.converged:
            lines.append(
                f"optimum    stopped after {opt.episodes} episodes ({opt.gait_cycles} gait cycles, "
                f"{opt.duration_s / 60:.1f} min): K_theta {opt.k_theta:.3f} N m/deg, K_varphi {opt.k_varphi:.3f}"
            )
        else:
            lines.append(
                f"optimum    not reached within the log ({opt.episodes} episodes, {opt.gait_cycles} "
                f"gait cycles, {opt.duration_s / 60:.1f} min); current K_theta {opt.k_theta:.3f}, "
                f"K_varphi {opt.k_varphi:.3f}"
            )
    sf = result.stride_frequency_hz
    lines.append(f"strides    left {sf['left']:.3f} Hz, right {sf['right']:.3f} Hz at the end")
    lines.append(render_phase_quality(result))
    if result.verdict == "match":
        lines.append(
            f"verdict    match: every logged output equal, bit for bit "
            f"({result.ticks} ticks x {len(result.max_abs_diff)} fields)"
        )
    elif result.verdict == "diverged":
        d = result.first_divergence
        if d is not None:
            lines.append(
                f"verdict    diverged at tick {d.tick} (t = {d.time_s:.3f} s): {d.field} "
                f"logged {d.logged!r}, replayed {d.replayed!r}"
            )
        else:
            lines.append("verdict    diverged")
        worst = [(k, v) for k, v in result.max_abs_diff.items() if v > 0]
        if worst:
            lines.append("max |diff| " + ", ".join(f"{k} {_fmt(v, 3)}" for k, v in worst))
    else:
        lines.append("verdict    open-loop: commands computed, nothing to compare")
    if result.damaged is not None:
        lines.append(f"damaged    {result.damaged.describe()}")
    if result.counterfactual:
        lines.append(
            "NOTE       counterfactual replay: the human's response to the changed assistance is not "
            "in the log, so only the estimation side is comparable"
        )
    for note in result.notes:
        if note.startswith("WARNING "):
            lines.append(f"warning    {note[len('WARNING ') :]}")
        elif "counterfactual" not in note:
            lines.append(f"note       {note}")
    return "\n".join(lines)
