"""Batch replays and counterfactual parameter sweeps, as tasks of :mod:`gaitsym.execution`.

- :func:`batch_replay`: replay every input (files, folders searched for logs, rosbag2
  folders, glob patterns) with the same options; one row per input.
- :func:`sweep`: replay every log with every combination of a grid of controller parameters
  (:func:`parse_grid`); one row per (log, combination), a column per grid key.

Both write ``results.parquet`` (:mod:`~gaitsym.batch.results`), resume an interrupted run and
make faults rows (docs/scale-out.md).
"""

from gaitsym.batch.grid import GridAxis, parse_grid
from gaitsym.batch.inputs import find_inputs
from gaitsym.batch.results import RESULTS_FILE, SUMMARY_COLUMNS, ResultsExist
from gaitsym.batch.run import BatchResult, batch_replay, sweep

__all__ = [
    "RESULTS_FILE",
    "SUMMARY_COLUMNS",
    "BatchResult",
    "GridAxis",
    "ResultsExist",
    "batch_replay",
    "find_inputs",
    "parse_grid",
    "sweep",
]
