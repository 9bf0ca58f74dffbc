"""Replay a session log and plot the controller's phase, torque and the BO trace.

    python examples/replay_session.py [LOG.mcap] [OUT_DIR]

Without LOG.mcap the first session log shipped in data/cohort is used (a session-2 log,
with the Bayesian optimisation, when there is one). The replayed ticks and episodes come
back in memory (``result.tick_table``, ``result.episode_table``: pandas DataFrames); writes
replay.png/.pdf into OUT_DIR (default ./replay_out). Only the public API is used
(tests/public_api.py says what that is).
"""

from __future__ import annotations

import sys
from pathlib import Path

import gaitsym
from gaitsym.analysis import replay_figure


def default_log() -> Path:
    cohort = Path(__file__).resolve().parents[1] / "data" / "cohort"
    logs = sorted(cohort.glob("*/sessions/*.mcap"), key=lambda p: (p.stem != "S2", str(p)))
    if not logs:
        raise SystemExit(f"no session log under {cohort}/*/sessions/; give LOG.mcap")
    return logs[0]


def main(argv: list[str]) -> int:
    out = Path(argv[2]) if len(argv) > 2 else Path("replay_out")
    out.mkdir(parents=True, exist_ok=True)
    log = Path(argv[1]) if len(argv) > 1 and argv[1] else default_log()

    result = gaitsym.replay_log(log)  # verified, bit-for-bit replay
    ticks = result.tick_table  # one row per replayed tick (the columns of --table)
    episodes = result.episode_table  # one row per HIL episode
    replay_figure(
        ticks,
        episodes,
        title=f"{log.name}: replay verdict {result.verdict}",
        path_stem=out / "replay",
    )
    print(
        f"{log}: {result.ticks} ticks, {result.duration_s:.1f} s, verdict {result.verdict}, "
        f"{len(result.episodes)} episodes"
    )
    print(f"wrote {out}/replay.png/.pdf")
    return 0 if result.verdict in ("match", "open-loop") else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
