"""``gaitsym batch replay INPUT... --out DIR``: replay many logs, one row each in
DIR/results.parquet (the work is :func:`gaitsym.batch.batch_replay`).

Exit codes: 0 every item ok, 3 some damaged but replayed (none failed), 1 some failed, 2 bad
input or options (nothing run).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from gaitsym.cli._execution import add_execution_options, execution
from gaitsym.cli.replay import add_input_options, input_options


def add_output_options(parser: argparse.ArgumentParser) -> None:
    """The options of a batch's output folder and run (shared with ``gaitsym sweep``)."""
    parser.add_argument(
        "--out", required=True, metavar="DIR", help="output folder: results.parquet, batch.json"
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="keep the rows of DIR (results.parquet and its journal) whose status is ok and "
        "run only the other items",
    )
    parser.add_argument(
        "--force", action="store_true", help="replace the results of an earlier run in DIR"
    )
    parser.add_argument(
        "--upload",
        action="store_true",
        help="send each input's bytes to the workers instead of its path (small inputs; "
        "workers that do not see this machine's files)",
    )
    parser.add_argument(
        "--checkpoint-every",
        type=int,
        default=25,
        metavar="N",
        help="rewrite DIR/results.parquet after every N finished items (default 25; each "
        "finished item is also appended to DIR/results.journal.jsonl at once)",
    )
    parser.add_argument(
        "--timings",
        action="store_true",
        help="also write DIR/timings.csv (seconds and worker of each item run)",
    )
    parser.add_argument("--json", action="store_true", help="print counts and rows as JSON")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    add_execution_options(parser)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(
        dest="batch_job", metavar="JOB", required=True, parser_class=type(parser)
    )
    replay = sub.add_parser(
        "replay",
        help="replay every input with the same options",
        description="Replay every input with the options of gaitsym replay; one row per "
        "input in DIR/results.parquet.",
    )
    replay.add_argument(
        "inputs",
        nargs="+",
        metavar="INPUT",
        help="MCAP logs, CSV files, rosbag2 folders, folders searched for them, or glob "
        "patterns (quote them; ** is recursive)",
    )
    add_input_options(replay)
    add_output_options(replay)


def run_batch(args: argparse.Namespace, grid: list[str] | None = None) -> int:
    """Run ``gaitsym batch replay`` (``grid`` None) or ``gaitsym sweep``; print; exit code."""
    from gaitsym.batch import ResultsExist, batch_replay, sweep
    from gaitsym.cli._progress import ItemProgress
    from gaitsym.errors import InputError

    if args.checkpoint_every < 1:
        raise InputError(f"--checkpoint-every {args.checkpoint_every}: expected an integer >= 1")
    where = execution(args)
    common: dict[str, Any] = {
        "options": input_options(args),
        "upload": args.upload,
        "resume": args.resume,
        "force": args.force,
        "checkpoint_every": args.checkpoint_every,
        "timings": args.timings,
        **where,
    }
    label = "gaitsym sweep" if grid is not None else "gaitsym batch replay"
    bar = ItemProgress(label, enabled=not args.quiet)
    common["progress"] = bar
    try:
        if grid is None:
            result = batch_replay(args.inputs, args.out, **common)
        else:
            result = sweep(args.logs, grid, args.out, **common)
    except ResultsExist:
        raise InputError(
            f"{args.out}: holds the results of an earlier run; pass --resume to complete it "
            "or --force to replace it"
        ) from None
    finally:
        bar.close()
    if args.json:
        print(json.dumps(result.to_dict(), indent=2))
    else:
        print(render(result))
    return {"ok": 0, "damaged": 3, "failed": 1}[result.status]


def run(args: argparse.Namespace) -> int:
    return run_batch(args)


def _num(x: Any, digits: int = 4) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return f"{x:.{digits}g}" if isinstance(x, float) else str(x)


def render(result: Any) -> str:
    """The human-readable report: counts, then one line per item that was not a plain
    success (and, for a sweep, one line per row)."""
    from collections import Counter

    lines = []
    counts = Counter(r["status"] for r in result.rows)
    verdicts = Counter(r["verdict"] for r in result.rows if r["verdict"])
    lines.append(
        f"{result.verb}: {result.items} items: {counts['ok']} ok, {counts['damaged']} damaged, "
        f"{counts['failed']} failed"
        + (f" ({result.skipped} already ok, skipped)" if result.skipped else "")
    )
    if verdicts:
        lines.append("verdicts: " + ", ".join(f"{n} {v}" for v, n in sorted(verdicts.items())))
    keys = [a.key for a in result.grid]
    for r in result.rows:
        grid = " ".join(f"{k}={_num(r[k])}" for k in keys)
        head = f"{r['status']:8s} {r['input']}" + (f"  {grid}" if grid else "")
        if r["status"] == "failed":
            error = r["error"] or ""
            lines.append(f"{head}: {error.removeprefix(r['input'] + ': ')}")
            continue
        if keys:
            lines.append(
                f"{head}: {r['verdict']}, {r['ticks']} ticks, mean |e_theta_fle| "
                f"{_num(r['mean_abs_e_theta_fle_deg'])} deg, |e_varphi_fle| "
                f"{_num(r['mean_abs_e_varphi_fle'])}, BO K_theta {_num(r['bo_k_theta'])} "
                f"K_varphi {_num(r['bo_k_phi'])}"
                + (
                    f" after {r['bo_episodes_to_stop']} episodes"
                    if r["bo_episodes_to_stop"]
                    else ""
                )
            )
        elif r["status"] == "damaged":
            lines.append(f"{head}: {r['error']}")
        elif r["verdict"] == "diverged":
            where = (
                f" at tick {r['first_divergence_tick']} (t = {r['first_divergence_time_s']:.3f} "
                f"s): {r['first_divergence_field']}"
                if r["first_divergence_tick"] is not None
                else ""
            )
            lines.append(f"{head}: diverged{where}")
    if result.out is not None:
        lines.append(f"wrote {result.out}/results.parquet ({len(result.rows)} rows)")
    sys.stdout.flush()
    return "\n".join(lines)
