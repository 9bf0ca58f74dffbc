"""Throughput of the execution layer: batch replay, sweep and simulate on 1 process, 2 local
processes and a 2-worker Dask LocalCluster, and the scheduling overhead per task.

    python benchmarks/bench_batch.py [--logs 16] [--minutes 2] [--repeat 3]
                                     [--subjects 2] [--no-simulate] [--no-cluster]

Records ``--logs`` synthetic sessions of ``--minutes`` each, then, in this one run:

- batch replay of all of them with ``--jobs 1``, ``--jobs 2`` and on the LocalCluster (2 worker
  processes, 1 thread each; the cluster is started before the clock runs): median wall time,
  items per minute, speed-up over ``--jobs 1`` (the ways are interleaved round by round, so
  each sees the same load, and the speed-up is the median of the per-round ratios);
- a sweep (2 x 2 grid over 4 of the logs = 16 counterfactual replays), the same three ways;
- ``gaitsym simulate --subjects N`` (short episodes) with ``--jobs 1`` and ``--jobs 2``;
- the overhead per task: a batch of 64 inputs that fail at once (not MCAP files: the whole
  per-item path of a batch, results checkpointed after every item) and ``run_tasks`` of a
  function that does nothing, divided by the number of items.

Before each round it measures the "2-process CPU ceiling": the CPU two busy processes of this
session get divided by what one gets. On a shared Linux machine with autogroup scheduling
(``/proc/sys/kernel/sched_autogroup_enabled``) each session gets an equal share under
contention, so when other sessions keep the cores busy the ceiling falls towards 1 and no
number of workers can go faster; quote the ceiling and the load with the figures. Never
asserts anything.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path


def noop(x: int) -> int:
    """A task that does nothing (the layer's own cost)."""
    return x


def spin(seconds: float) -> float:
    """Busy-loop for ``seconds`` of wall time; returns the CPU time this process got."""
    t0, c0 = time.perf_counter(), time.process_time()
    x = 0
    while time.perf_counter() - t0 < seconds:
        x += 1
    return time.process_time() - c0


def cores_available(processes: int, seconds: float = 1.5) -> float:
    """CPU seconds per wall second that ``processes`` busy processes of this session get: on
    a shared machine (Linux autogroup scheduling gives each session an equal share under
    contention) this, not the core count, bounds the speed-up of N workers."""
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(processes) as pool:
        return sum(pool.map(spin, [seconds] * processes)) / seconds


def load() -> str:
    return "/".join(f"{x:.1f}" for x in os.getloadavg())


Way = tuple[str, dict[str, object]]


def compare(
    title: str, items: int, ways: list[Way], run: Callable[[dict[str, object]], object], rounds: int
) -> None:
    """Time ``run`` for every way, interleaved round by round (so each way sees the same
    load), with the session's CPU share measured before each round; print medians, items
    per minute, and the median of the per-round speed-ups over the first way."""
    times: dict[str, list[float]] = {label: [] for label, _ in ways}
    cpu: dict[str, list[float]] = {label: [] for label, _ in ways}
    ceilings, loads = [], []
    for _ in range(rounds):
        one, two = cores_available(1, 1.5), cores_available(2, 1.5)
        ceilings.append(two / one)
        loads.append(os.getloadavg()[0])
        for label, where in ways:
            t0 = time.perf_counter()
            result = run(where)
            times[label].append(time.perf_counter() - t0)
            cpu[label] += [t["cpu_seconds"] for t in getattr(result, "timings", ())]
    print(
        f"\n{title}: {rounds} round(s), load average {min(loads):.1f}-{max(loads):.1f}, "
        f"2-process CPU ceiling {statistics.median(ceilings):.2f}x "
        f"(per round {', '.join(f'{c:.2f}' for c in ceilings)})"
    )
    print(
        f"{'':30s}{'items':>6s}{'median s':>10s}{'items/min':>11s}{'CPU s/item':>11s}"
        "  speed-up (per round)"
    )
    base = times[ways[0][0]]
    for label, _ in ways:
        t = times[label]
        ratios = [b / x for b, x in zip(base, t)]
        med = statistics.median(t)
        per_item = f"{statistics.median(cpu[label]):11.3f}" if cpu[label] else f"{'-':>11s}"
        print(
            f"{label:30s}{items:6d}{med:10.2f}{items / med * 60:11.1f}{per_item}  "
            f"{statistics.median(ratios):5.2f}x ({', '.join(f'{r:.2f}' for r in ratios)})"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--logs", type=int, default=16)
    ap.add_argument("--minutes", type=float, default=2.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--subjects", type=int, default=2)
    ap.add_argument("--no-simulate", action="store_true")
    ap.add_argument("--no-cluster", action="store_true")
    args = ap.parse_args()

    from gaitsym.batch import batch_replay, sweep
    from gaitsym.execution import run_tasks
    from gaitsym.synthetic import record_synthetic_session

    cluster = None
    if not args.no_cluster:
        from distributed import LocalCluster

        cluster = LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        )
    ways: list[tuple[str, dict[str, object]]] = [
        ("--jobs 1 (in-process)", {"jobs": 1}),
        ("--jobs 2 (local processes)", {"jobs": 2}),
    ]
    if cluster is not None:
        ways.append(("LocalCluster, 2 workers", {"scheduler": cluster.scheduler_address}))

    print(f"cores {os.cpu_count()}, load average at start {load()}")
    with tempfile.TemporaryDirectory() as tmp:
        logs = Path(tmp) / "logs"
        logs.mkdir()
        t0 = time.perf_counter()
        for i in range(args.logs):
            record_synthetic_session(logs / f"s{i:02d}.mcap", 60.0 * args.minutes, seed=i + 1)
        print(
            f"recorded {args.logs} synthetic sessions of {args.minutes:g} min "
            f"({args.minutes * 60 * 250:.0f} ticks each) in {time.perf_counter() - t0:.1f} s"
        )
        n = [0]

        def out() -> Path:
            n[0] += 1
            return Path(tmp) / f"out{n[0]}"

        compare(
            f"batch replay of {args.logs} logs",
            args.logs,
            ways,
            lambda w: batch_replay([logs], out(), **w),
            args.repeat,
        )
        sweep_logs = sorted(logs.glob("*.mcap"))[:4]
        grid = ["oscillator.psi=10,30", "asymmetry.n_strides=2,4"]
        compare(
            f"sweep: 2 x 2 grid over {len(sweep_logs)} logs",
            4 * len(sweep_logs),
            ways,
            lambda w: sweep(sweep_logs, grid, out(), **w),
            args.repeat,
        )

        junk = Path(tmp) / "junk"
        junk.mkdir()
        for i in range(64):
            (junk / f"j{i:02d}.mcap").write_bytes(b"not a log")
        print(f"\noverhead per task (medians of {args.repeat}), load average {load()}")
        for label, where in ways:
            batch, bare = [], []
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                batch_replay([junk], out(), **where)  # 64 items that fail at once
                batch.append((time.perf_counter() - t0) / 64)
                t0 = time.perf_counter()
                run_tasks(noop, range(200), **where)  # 200 tasks that do nothing
                bare.append((time.perf_counter() - t0) / 200)
            print(
                f"{label:30s} batch item (fails at once) {statistics.median(batch) * 1e3:6.1f} ms, "
                f"no-op task {statistics.median(bare) * 1e3:6.1f} ms"
            )

        if not args.no_simulate:
            from gaitsym.configfile import load_config
            from gaitsym.sim.study import StudyOptions, simulate_study

            controller = load_config(None, ["hil.cycles_per_episode=5", "hil.eval_cycles=3"])
            options = StudyOptions(
                subjects=args.subjects, seed=1, trial_cycles=3, logs="none", controller=controller
            )
            compare(
                f"simulate --subjects {args.subjects} (5-cycle episodes, no logs kept)",
                args.subjects,
                ways,
                lambda w: simulate_study(out(), options, **w),
                max(1, args.repeat - 1),
            )
    if cluster is not None:
        cluster.close()
    print(f"\nload average at the end {load()}")


if __name__ == "__main__":
    main()
