"""Replay a session log and plot the controller's phase, torque and the BO trace.

    python examples/replay_session.py [LOG.mcap] [OUT_DIR]

Without LOG.mcap the first session-2 log in data/cohort is used (SIM03's is shipped,
data/README.md); without one a 150 s synthetic HIL session (gaitsym.hardware.synthetic: a
waveform, not a person) is recorded into OUT_DIR first. Writes replay_ticks.parquet and
replay.png/.pdf into OUT_DIR (default ./replay_out).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

from gaitsym.analysis import plots
from gaitsym.replay import replay_log


def default_log(out: Path) -> Path:
    cohort = Path(__file__).resolve().parents[1] / "data" / "cohort"
    logs = sorted(cohort.glob("*/sessions/S2.mcap"))
    if logs:
        return logs[0]
    from gaitsym.synthetic import record_synthetic_session

    path = out / "synthetic_session.mcap"
    record_synthetic_session(path, duration_s=150.0, atomic=True)
    return path


def main(argv: list[str]) -> int:
    out = Path(argv[2]) if len(argv) > 2 else Path("replay_out")
    out.mkdir(parents=True, exist_ok=True)
    log = Path(argv[1]) if len(argv) > 1 and argv[1] else default_log(out)

    table = out / "replay_ticks.parquet"
    result = replay_log(log, table_path=table)  # verified, bit-for-bit replay
    ticks = pd.read_parquet(table)
    episodes = pd.DataFrame(
        [
            {
                "index": e.index,
                "k_theta": e.k_theta,
                "k_varphi": e.k_varphi,
                "objective": e.objective,
                "phase": e.phase,
            }
            for e in result.episodes
        ]
    )
    plots.replay_figure(
        ticks,
        episodes,
        title=f"{log.name}: replay verdict {result.verdict}",
        path_stem=out / "replay",
    )
    print(
        f"{log}: {result.ticks} ticks, {result.duration_s:.1f} s, verdict {result.verdict}, "
        f"{len(result.episodes)} episodes"
    )
    print(f"wrote {table} and {out}/replay.png/.pdf")
    return 0 if result.verdict in ("match", "open-loop") else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
