"""Replay speed and memory: `python benchmarks/bench_replay.py [--minutes 10] [--repeat 5]`.

Records a synthetic session (400 Hz IMU, 400 Hz encoders, 250 Hz ticks, HIL episodes)
through the real loop and recorder, then measures, in this one run:

- end-to-end verified replay (decode + controller + compare) as a multiple of real time,
- the bare decode of the same file (all topics the replay reads) for comparison,
- the same replay keeping the ticks in memory (``keep_ticks=True``, the library default:
  ``ReplayResult.tick_table``) as a ratio to the streaming one (``keep_ticks=False``, the
  command line's),
- peak memory of the replay of a 10-minute and of a 60-minute log (each in a fresh
  process, VmHWM), streaming (flat) and keeping the ticks (grows with the log).

Prints medians of the repeats. Never asserts anything: the machine is shared and noisy.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# Peak RSS from /proc/self/status VmHWM: it belongs to the process's own address space.
# (getrusage's ru_maxrss is not usable here: with vfork-based subprocess spawning it keeps
# the parent's peak, which is the recording of the 60-minute log.)
MEMORY_SNIPPET = """
import json, sys
from gaitsym.replay import replay_log
r = replay_log(sys.argv[1], keep_ticks=sys.argv[2] == "keep")
hwm = [l for l in open("/proc/self/status") if l.startswith("VmHWM")][0].split()[1]
print(json.dumps({"verdict": r.verdict, "ticks": r.ticks, "maxrss_mb": int(hwm) / 1024}))
"""


def record(path: Path, minutes: float) -> None:
    from gaitsym.synthetic import record_synthetic_session

    record_synthetic_session(path, duration_s=60.0 * minutes)


def bare_decode(path: Path) -> int:
    from gaitsym.logs import LogReader

    n = 0
    with LogReader(path) as reader:
        for block in reader.iter_blocks(
            ["/gaitsym/hip_angles", "/gaitsym/sea_state", "/gaitsym/controller_tick"]
        ):
            n += len(block)
    return n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--memory-minutes", type=float, nargs=2, default=(10.0, 60.0))
    args = ap.parse_args()

    import gaitsym.control.oscillator as osc
    from gaitsym.replay import replay_log

    compiled = osc.__file__.endswith((".so", ".pyd"))
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "session.mcap"
        t0 = time.perf_counter()
        record(log, args.minutes)
        record_s = time.perf_counter() - t0
        session_s = 60.0 * args.minutes
        replay_times, decode_times, kept_times = [], [], []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            n = bare_decode(log)
            decode_times.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            result = replay_log(log, keep_ticks=False)
            replay_times.append(time.perf_counter() - t0)
            assert result.verdict == "match", result.first_divergence
            t0 = time.perf_counter()
            kept = replay_log(log)
            kept_times.append(time.perf_counter() - t0)
            kept_mb = kept.tick_table.memory_usage(index=True, deep=True).sum() / 1e6
            del kept
        rep = statistics.median(replay_times)
        dec = statistics.median(decode_times)
        print(f"controller modules: {'compiled (mypyc)' if compiled else 'pure Python'}")
        print(
            f"session: {args.minutes:g} min synthetic, {result.ticks} ticks, {n} messages decoded, "
            f"{log.stat().st_size / 1e6:.1f} MB; recorded in {record_s:.2f} s"
        )
        print(f"{'':24s}{'median s':>10s}{'x real time':>14s}{'us/tick':>10s}")
        print(
            f"{'replay end to end':24s}{rep:10.3f}{session_s / rep:14.0f}{rep / result.ticks * 1e6:10.2f}"
        )
        print(
            f"{'bare decode':24s}{dec:10.3f}{session_s / dec:14.0f}{dec / result.ticks * 1e6:10.2f}"
        )
        kep = statistics.median(kept_times)
        print(
            f"{'replay keeping ticks':24s}{kep:10.3f}{session_s / kep:14.0f}{kep / result.ticks * 1e6:10.2f}"
        )
        print(f"decode share of replay: {dec / rep * 100:.0f} %   (repeats: {args.repeat})")
        print(
            f"keeping the ticks: {kep / rep:.2f}x the streaming replay; tick_table "
            f"{kept_mb:.1f} MB = {kept_mb * 1e6 / result.ticks:.0f} bytes per tick"
        )

        rows = []
        for minutes in args.memory_minutes:
            path = Path(tmp) / f"mem_{minutes:g}.mcap"
            record(path, minutes)
            peaks = []
            for mode in ("stream", "keep"):
                out = subprocess.run(
                    [sys.executable, "-c", MEMORY_SNIPPET, str(path), mode],
                    check=True,
                    capture_output=True,
                    text=True,
                    cwd=tmp,
                )
                info = json.loads(out.stdout)
                peaks.append(info["maxrss_mb"])
            rows.append((minutes, path.stat().st_size / 1e6, *peaks, info["verdict"]))
            path.unlink()
        print(
            f"{'log minutes':>12s}{'file MB':>10s}{'peak RSS MB':>14s}{'keeping ticks':>15s}  verdict"
        )
        for minutes, size, rss, rss_kept, verdict in rows:
            print(f"{minutes:12g}{size:10.1f}{rss:14.1f}{rss_kept:15.1f}  {verdict}")


if __name__ == "__main__":
    main()
