"""``gaitsym inspect FILE``: channels, counts, rates, time range, damage, replayability."""

from __future__ import annotations

import argparse
import json


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "file",
        help="an MCAP file (gaitsym session log or any ROS 2 / MCAP log), a rosbag2 folder "
        "or a ROS 1 .bag",
    )
    parser.add_argument(
        "--map",
        metavar="MAP.toml",
        help="check a map file against the log (replayable through it?)",
    )
    parser.add_argument(
        "--suggest-map",
        action="store_true",
        help="print a starter map.toml for this log (with what to check)",
    )
    parser.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object (stable interface, see docs/log-format.md)",
    )


def _time_s(ns: int | None) -> str:
    return "-" if ns is None else f"{ns // 1_000_000_000}.{ns % 1_000_000_000:09d}"


def run(args: argparse.Namespace) -> int:
    from gaitsym.logs.inspect import inspect_log

    if args.suggest_map:
        from gaitsym.replay.mapping import suggest_map

        print(suggest_map(args.file), end="")
        return 0
    if args.map:
        from gaitsym.replay.mapping import inspect_mapped

        result = inspect_mapped(args.file, args.map)
    else:
        result = inspect_log(args.file)
    if args.json:
        print(json.dumps(result.to_dict(), indent=2, sort_keys=False))
    else:
        print(_render(result))
    return 3 if result.damaged is not None else 0


def _render(result) -> str:
    lines = [
        f"file         {result.path} ({result.file_bytes} bytes)",
        f"writer       profile {result.profile or '-'!s}, library {result.library or '-'}",
        f"summary      {'yes' if result.has_summary else 'no'}; {result.chunk_count} chunks, "
        f"compression {result.compression}",
    ]
    if result.start_time_ns is not None:
        span = (result.end_time_ns - result.start_time_ns) / 1e9
        lines.append(
            f"time         {_time_s(result.start_time_ns)} .. {_time_s(result.end_time_ns)} s "
            f"({span:.3f} s)"
        )
    else:
        lines.append("time         no messages")
    lines.append(f"messages     {result.message_count}")
    if result.channels:
        rows = [("topic", "schema", "encoding", "messages", "rate_hz", "")]
        for c in result.channels:
            rows.append(
                (
                    c.topic,
                    c.schema or "-",
                    c.encoding or "-",
                    str(c.message_count),
                    "-" if c.rate_hz is None else f"{c.rate_hz:.2f}",
                    "" if c.decode_error is None else f"undecodable: {c.decode_error}",
                )
            )
        widths = [max(len(r[i]) for r in rows) for i in range(5)]
        lines.append("channels")
        for r in rows:
            lines.append(
                "  "
                + "  ".join(
                    v.ljust(w) if i < 3 else v.rjust(w)
                    for i, (v, w) in enumerate(zip(r[:5], widths))
                )
                + (f"  {r[5]}" if r[5] else "")
            )
    if result.session_info:
        info = result.session_info
        lines.append(
            f"session      subject {info.get('subject')!s}, condition {info.get('condition')!s}, "
            f"phase {info.get('protocol_phase')!s}, impaired side {info.get('impaired_side')!s}, "
            f"software {info.get('software_version')!s}"
        )
    lines.append(f"damage       {'none' if result.damaged is None else result.damaged.describe()}")
    verdict = "yes" if result.replayable else "no"
    if result.replayable:
        verdict += (
            ", verified (controller ticks present)"
            if result.verifiable
            else ", open-loop (no controller ticks)"
        )
    lines.append(f"replayable   {verdict}: {result.replay_note}")
    return "\n".join(lines)
