"""Start-up and short commands end to end: `python benchmarks/bench_startup.py [--repeat 7]`.

Every figure is the median of ``--repeat`` fresh interpreters (subprocesses), so it includes
Python's own start-up, as a user's command does:

* ``import gaitsym`` over ``import numpy`` (the library's own import cost);
* ``gaitsym --help``;
* ``gaitsym replay`` end to end, and its import share (the modules that command imports,
  timed alone), on a 126-s session-1 log (SIM01's, simulated into a temporary folder first:
  the bytes ``gaitsym simulate --subjects 5 --seed 1 --logs SIM01:S1`` keeps) and on the
  README's main command, the shipped 421-s session-2 log
  ``data/cohort/SIM03/sessions/S2.mcap`` (HIL optimisation);
* ``gaitsym stats --subjects data/cohort --out TMP`` (figures included).

The machine is shared: the load average is printed beside the figures.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAIN_LOG = ROOT / "data" / "cohort" / "SIM03" / "sessions" / "S2.mcap"
COHORT = ROOT / "data" / "cohort"


def _session_1_log(folder: Path) -> Path:
    """SIM01's session-1 log of the seed-1 study (126 s), as gaitsym simulate writes it."""
    from gaitsym.sim.protocol import run_session
    from gaitsym.sim.subject import draw_subject

    path = folder / "S1.mcap"
    run_session(draw_subject(0, 1), 1, path)
    return path


def _median_s(argv: list[str], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(argv, check=True, capture_output=True, cwd=ROOT)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--stats-repeat", type=int, default=3)
    args = ap.parse_args()
    py = sys.executable
    gaitsym = [py, "-m", "gaitsym.cli.main"]
    print(f"load average {os.getloadavg()[0]:.2f}; medians of {args.repeat} fresh interpreters")

    numpy_s = _median_s([py, "-c", "import numpy"], args.repeat)
    lib_s = _median_s([py, "-c", "import numpy, gaitsym"], args.repeat)
    print(f"{'import numpy':48s} {numpy_s:7.3f} s")
    print(f"{'import gaitsym (over numpy)':48s} {lib_s - numpy_s:7.3f} s   (target <= 0.1 s)")

    help_s = _median_s([*gaitsym, "--help"], args.repeat)
    print(f"{'gaitsym --help':48s} {help_s:7.3f} s")

    imports = "import gaitsym.cli.main, gaitsym.cli.replay, gaitsym.replay, gaitsym.configfile"
    import_s = _median_s([py, "-c", imports], args.repeat)
    with tempfile.TemporaryDirectory() as tmp:
        s1 = _session_1_log(Path(tmp))
        replay_s = _median_s([*gaitsym, "replay", str(s1), "--quiet"], args.repeat)
    print(
        f"{'gaitsym replay SIM01 S1.mcap (126 s log)':48s} {replay_s:7.3f} s   (target <= 0.8 s); "
        f"imports {import_s:.3f} s = {100 * import_s / replay_s:.0f} %"
    )
    main_s = _median_s([*gaitsym, "replay", str(MAIN_LOG), "--quiet"], args.stats_repeat)
    print(
        f"{'gaitsym replay SIM03 S2.mcap (421 s, shipped)':48s} {main_s:7.3f} s   "
        f"(median of {args.stats_repeat}); imports {100 * import_s / main_s:.0f} %"
    )

    with tempfile.TemporaryDirectory() as tmp:
        argv = [*gaitsym, "stats", "--subjects", str(COHORT), "--out", tmp, "--quiet"]
        stats_s = _median_s(argv, args.stats_repeat)
    print(
        f"{'gaitsym stats --subjects data/cohort --out':48s} {stats_s:7.3f} s   "
        f"(target <= 5 s; median of {args.stats_repeat})"
    )


if __name__ == "__main__":
    main()
