"""``gaitsym sweep LOG... --grid KEY=V1,V2,... [--grid ...] --out DIR``: counterfactual replays
of every log with every combination of the grid (:func:`gaitsym.batch.sweep`); one row per
(log, combination) in DIR/results.parquet, with a column per grid key.

Exit codes as ``gaitsym batch replay``: 0 all ok, 3 some damaged, 1 some failed, 2 bad input.
"""

from __future__ import annotations

import argparse

from gaitsym.cli.batch import add_output_options, run_batch
from gaitsym.cli.replay import add_input_options


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "logs",
        nargs="+",
        metavar="LOG",
        help="MCAP logs, CSV files, rosbag2 folders, folders searched for them, or glob patterns",
    )
    parser.add_argument(
        "--grid",
        action="append",
        required=True,
        metavar="KEY=V1,V2,...",
        help="a controller parameter and its values, as --set writes them, e.g. "
        "oscillator.psi=10,20, or KEY=start:stop:num (num values from start to stop); "
        "repeatable: the cartesian product is swept",
    )
    add_input_options(parser)
    add_output_options(parser)


def run(args: argparse.Namespace) -> int:
    return run_batch(args, grid=list(args.grid))
