"""Replay a session: re-run the controller on logged sensor streams and compare.

- :func:`replay_log`: an MCAP session log. With logged controller ticks the replay is
  verified bit for bit (:mod:`~gaitsym.replay.verified`); with sensor streams only it runs
  open loop (:mod:`~gaitsym.replay.open_loop`).
- :func:`replay_csv`: open-loop replay of a CSV of hip angles from another system.
- :func:`replay_file`: any input the replay verbs accept (MCAP, CSV, rosbag2 folder), with
  the :class:`ReplayOptions` every replay verb shares (:mod:`~gaitsym.replay.inputs`).

Both return a :class:`ReplayResult` (:mod:`~gaitsym.replay.result`; ``to_dict`` is the stable
JSON of ``gaitsym replay --json``). :mod:`~gaitsym.replay.compare` defines what "bit for bit"
means; :mod:`~gaitsym.replay.outputs` writes the per-tick table and the replay MCAP.
"""

from gaitsym.replay.compare import COMPARED_FIELDS, Divergence, bit_equal
from gaitsym.replay.inputs import ReplayOptions, replay_file
from gaitsym.replay.open_loop import replay_csv
from gaitsym.replay.result import Optimization, ReplayResult
from gaitsym.replay.verified import replay_log

__all__ = [
    "COMPARED_FIELDS",
    "Divergence",
    "Optimization",
    "ReplayOptions",
    "ReplayResult",
    "bit_equal",
    "replay_csv",
    "replay_file",
    "replay_log",
]
