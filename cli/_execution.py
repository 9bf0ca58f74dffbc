"""The options that say where a verb's tasks run (--jobs, --scheduler): one definition for
every verb that runs tasks (batch replay, sweep, simulate, stats)."""

from __future__ import annotations

import argparse
import os
from typing import TypedDict

SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, found {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, found {v}")
    return v


def add_execution_options(parser, what: str = "items") -> None:
    """``--jobs N`` and ``--scheduler ADDRESS`` on ``parser`` (a parser or argument group)."""
    parser.add_argument(
        "--jobs",
        type=positive_int,
        default=None,
        metavar="N",
        help=f"process the {what} in N local worker processes (default: one per CPU this "
        "process may use, at most one per task; 1: in this process; the results do not "
        "depend on N)",
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help=f"run the {what} on a Dask cluster, e.g. tcp://host:8786 (default: "
        f"${SCHEDULER_ENV} when set and no --jobs is given; needs pip install 'gaitsym[dask]')",
    )


class Execution(TypedDict):
    """Where the tasks run: the keyword arguments of the library's batch functions."""

    jobs: int
    scheduler: str | None


def default_jobs() -> int:
    """The CPUs this process may run on (its affinity mask, which a batch system or taskset
    narrows; the machine's CPU count where the platform has no affinity)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def execution(args: argparse.Namespace) -> Execution:
    """``{"jobs": N, "scheduler": ADDRESS | None}`` from the options (an explicit --jobs wins
    over $DASK_SCHEDULER_ADDRESS; --jobs with --scheduler is refused; neither: one local
    worker per CPU, :func:`default_jobs`)."""
    from gaitsym.errors import InputError

    jobs, scheduler = args.jobs, args.scheduler
    if jobs is not None and scheduler is not None:
        raise InputError(
            "--jobs and --scheduler both given: run on local processes (--jobs) or on a Dask "
            "cluster (--scheduler), not both"
        )
    if jobs is None and scheduler is None:
        scheduler = os.environ.get(SCHEDULER_ENV) or None
    if jobs is None:
        jobs = 1 if scheduler is not None else default_jobs()
    return Execution(jobs=jobs, scheduler=scheduler)
