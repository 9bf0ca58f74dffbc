"""``gaitsym simulate --subjects N --seed S --out DIR``: a complete simulated study.

Per subject a folder (docs/study-layout.md): subject.toml, the two session logs recorded
through the real control loop, C3D motion capture + force plates per condition. ``--set`` and
``--config`` change the controller every subject walks with (to try a change before a trial).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from gaitsym.cli._execution import add_execution_options, execution


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--subjects", type=int, required=True, metavar="N", help="number of simulated subjects"
    )
    parser.add_argument(
        "--seed",
        type=int,
        required=True,
        metavar="S",
        help="seed of the study (same seed, same bytes)",
    )
    parser.add_argument(
        "--out", required=True, metavar="DIR", help="output folder (must be empty unless --force)"
    )
    parser.add_argument("--force", action="store_true", help="replace a previous study in DIR")
    parser.add_argument(
        "--trial-cycles",
        type=int,
        default=10,
        metavar="K",
        help="gait cycles per C3D trial: the last K of each episode (default 10)",
    )
    parser.add_argument(
        "--logs",
        default="all",
        metavar="WHICH",
        help="session logs to keep: all (default: every subject's), first (the first "
        "subject's), first-s1 (the first subject's session 1), none, or a list of "
        "SUBJECT:SESSION items such as SIM03:S2 or SIM01:S1,SIM03:S2 (recorded in study.toml)",
    )
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="change a controller parameter for every subject, e.g. hil.cycles_per_episode=10 "
        "(repeatable)",
    )
    parser.add_argument(
        "--config",
        metavar="FILE.toml",
        help="controller configuration every subject walks with (default: the defaults)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument(
        "--json",
        action="store_true",
        help='print {"out", "subjects": [{"subject", "hil_cycles", "stop_reason", "k_theta", '
        '"k_varphi"}, ...]} instead of one line per subject',
    )
    add_execution_options(parser, "subjects")


def run(args: argparse.Namespace) -> int:
    from gaitsym.sim.study import StudyOptions, load_study_controller, simulate_study

    controller = None
    if args.config or args.overrides:
        controller, ignored = load_study_controller(args.config, args.overrides)
        from gaitsym.control.config import inert_overrides

        for line in inert_overrides(controller, args.overrides or []):
            print(f"gaitsym simulate: warning: {line}", file=sys.stderr)
        if ignored:
            print(
                f"gaitsym simulate: {args.config} sets {', '.join(ignored)}; ignored (the simulator sets them "
                "per subject and protocol)",
                file=sys.stderr,
            )
    options = StudyOptions(
        subjects=args.subjects,
        seed=args.seed,
        trial_cycles=args.trial_cycles,
        logs=args.logs,
        controller=controller,
    )

    from gaitsym.cli._progress import Progress

    bar = Progress("gaitsym simulate: subjects", enabled=not args.quiet, items=True)
    try:
        summaries = simulate_study(
            Path(args.out), options, force=args.force, progress=bar, **execution(args)
        )
    finally:
        bar.close()
    if args.json:
        print(json.dumps({"out": str(args.out), "subjects": summaries}, indent=2))
        return 0
    for s in summaries:
        optimum = (
            ""
            if s["k_theta"] is None
            else f", optimum K_theta {s['k_theta']:.3f} N m/deg, K_varphi {s['k_varphi']:.3f}"
        )
        print(
            f"{s['subject']}: HIL optimisation {s['hil_cycles']} gait cycles ({s['stop_reason']}){optimum}"
        )
    print(f"wrote {len(summaries)} subject(s) to {args.out}")
    return 0
