"""Start-up and short commands end to end: `python benchmarks/bench_startup.py [--repeat 7]`.

Every figure is the median of ``--repeat`` fresh interpreters (subprocesses), so it includes
Python's own start-up, as a user's command does, in wall time and in CPU time (user + sys of
the child: a loaded machine inflates it less than the wall time):

* ``import gaitsym`` over ``import numpy`` (the library's own import cost);
* ``gaitsym --help``;
* ``gaitsym replay`` of a 126-s session-1 log end to end (SIM01's of the seed-1 study,
  simulated into a temporary folder: data/ ships a session-2 log since issue 16), and its
  import share (the modules that command imports, timed alone); then the same for the shipped
  ``data/cohort/SIM03/sessions/S2.mcap`` (421 s, the README's main command);
* ``gaitsym stats --subjects data/cohort --out TMP`` (figures included).

``--against DIR`` times another checkout the same way (DIR/.venv/bin/python, or
``--against-python``), each of its runs interleaved with one of this checkout's, so both see
the same load; it prints both medians and their ratio (this / other). Use it for before/after
figures on a shared machine: e.g. ``git worktree add /tmp/base main`` and an editable
install in ``/tmp/base/.venv``. The load average is printed before and after.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAIN_LOG = ROOT / "data" / "cohort" / "SIM03" / "sessions" / "S2.mcap"
COHORT = ROOT / "data" / "cohort"


@dataclass(frozen=True)
class Checkout:
    """Where a command runs: the directory holding the ``gaitsym`` package to time (the
    working directory, so ``python -m`` and ``-c`` import that package first: a checkout, or
    a ``pip install --target`` directory of a compiled build) and its interpreter."""

    root: Path
    python: str


# A user's interpreter caches bytecode: a child that may not write it recompiles every module
# at every start (PYTHONDONTWRITEBYTECODE=1 made the replay's imports 0.3 s slower).
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def _run(argv: list[str], cwd: Path) -> tuple[float, float]:
    """(wall, CPU user + sys) seconds of one child process."""
    with tempfile.TemporaryFile("w+") as err:
        t0 = time.perf_counter()
        proc = subprocess.Popen(argv, cwd=cwd, env=ENV, stdout=subprocess.DEVNULL, stderr=err)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        code = os.waitstatus_to_exitcode(status)
        proc.returncode = code
        if code != 0:
            err.seek(0)
            raise SystemExit(f"{' '.join(argv)} (in {cwd}) failed ({code}): {err.read()[-2000:]}")
    return wall, usage.ru_utime + usage.ru_stime


Runs = list[tuple[float, float]]
"""(wall, CPU) seconds of the timed runs of one command in one checkout."""


def _rounds(
    checkouts: list[Checkout], commands: list[Callable[[Checkout], list[str]]], repeat: int
) -> list[list[Runs]]:
    """``runs[i][k]``: command ``i`` in checkout ``k``, ``repeat`` times, every round running
    each command in each checkout once (so all see the same load), after one untimed run
    each (it writes the bytecode caches and warms the page cache)."""
    for make_argv in commands:
        for c in checkouts:
            _run(make_argv(c), c.root)
    runs: list[list[Runs]] = [[[] for _ in checkouts] for _ in commands]
    for _ in range(repeat):
        for i, make_argv in enumerate(commands):
            for k, c in enumerate(checkouts):
                runs[i][k].append(_run(make_argv(c), c.root))
    return runs


def _median(runs: Runs) -> tuple[float, float]:
    return statistics.median(w for w, _ in runs), statistics.median(u for _, u in runs)


def _median_excess(runs: Runs, base: Runs) -> tuple[float, float]:
    """Median over the rounds of ``runs - base`` (each round's pair ran back to back)."""
    return _median([(w - bw, u - bu) for (w, u), (bw, bu) in zip(runs, base)])


def _gaitsym_modules(c: Checkout, args: list[str]) -> list[str]:
    """The gaitsym modules ``gaitsym ARGS`` imports (run once in a child that lists them):
    importing them alone is that command's import time."""
    with tempfile.NamedTemporaryFile("r") as out:
        probe = (
            "import json, runpy, sys\n"
            f"sys.argv = ['gaitsym', *{args!r}]\n"
            "try:\n    runpy.run_module('gaitsym.cli.main', run_name='__main__')\n"
            "except SystemExit:\n    pass\n"
            f"open({out.name!r}, 'w').write(json.dumps(sorted(m for m in sys.modules"
            " if m.split('.')[0] == 'gaitsym')))\n"
        )
        _run([c.python, "-c", probe], c.root)
        return list(json.loads(out.read()))


def _row(label: str, meds: list[tuple[float, float]], note: str = "") -> None:
    (wall, cpu), rest = meds[0], meds[1:]
    text = f"{label:44s} {wall:7.3f} s wall {cpu:7.3f} s CPU"
    for w, u in rest:
        text += f"   | other {w:7.3f} s wall {u:7.3f} s CPU, ratio {wall / w:4.2f} / {cpu / u:4.2f}"
    print(text + (f"   {note}" if note else ""), flush=True)


def _session_1_log(folder: Path) -> Path:
    """SIM01's session-1 log of the seed-1 study (126 s), as ``gaitsym simulate --subjects 5
    --seed 1 --logs SIM01:S1`` writes it."""
    from gaitsym.sim.protocol import run_session
    from gaitsym.sim.subject import draw_subject

    path = folder / "S1.mcap"
    run_session(draw_subject(0, 1), 1, path)
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--stats-repeat", type=int, default=3)
    ap.add_argument("--code", metavar="DIR", help="where this side's gaitsym is (default: here)")
    ap.add_argument("--against", metavar="DIR", help="another checkout to time interleaved")
    ap.add_argument("--against-python", metavar="PYTHON", help="its interpreter")
    ap.add_argument("--only", choices=("startup", "replay", "stats"), action="append")
    args = ap.parse_args()
    checkouts = [Checkout(Path(args.code).resolve() if args.code else ROOT, sys.executable)]
    if args.against:
        other = Path(args.against).resolve()
        py = str(Path(args.against_python).absolute()) if args.against_python else ""
        py = py or str(other / ".venv" / "bin" / "python")
        checkouts.append(Checkout(other, py))
    parts = set(args.only or ("startup", "replay", "stats"))

    def gaitsym(c: Checkout, *rest: str) -> list[str]:
        return [c.python, "-m", "gaitsym.cli.main", *rest]

    print(
        f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}; medians of "
        f"{args.repeat} fresh interpreters; this = {checkouts[0].root}"
        + (f"; other = {checkouts[1].root} ({checkouts[1].python})" if args.against else "")
    )
    module = "import gaitsym.control.oscillator as m; print(m.__file__)"
    for c in checkouts:
        out = subprocess.run([c.python, "-c", module], cwd=c.root, env=ENV, capture_output=True)
        print(f"  {c.root}: controller from {out.stdout.decode().strip()}")
    print(f"  study {COHORT}")
    if "startup" in parts:
        numpy_r, lib_r, help_r = _rounds(
            checkouts,
            [
                lambda c: [c.python, "-c", "import numpy"],
                lambda c: [c.python, "-c", "import numpy, gaitsym"],
                lambda c: gaitsym(c, "--help"),
            ],
            args.repeat,
        )
        _row("import numpy", [_median(r) for r in numpy_r])
        over = [_median_excess(r, n) for r, n in zip(lib_r, numpy_r)]
        _row("import gaitsym (over numpy, per round)", over, "(target <= 0.1 s)")
        _row("gaitsym --help", [_median(r) for r in help_r])
    if "replay" in parts:
        with tempfile.TemporaryDirectory() as log_dir:
            logs = [
                (_session_1_log(Path(log_dir)), "126 s S1 log", "(target <= 0.8 s)"),
                (MAIN_LOG, "421 s shipped S2 log", "(the README's main command)"),
            ]
            for log, what, _ in logs:
                print(f"  {what}: {log} ({log.stat().st_size / 1e6:.1f} MB)")
            for log, what, target in logs:
                replay_args = ["replay", str(log), "--quiet"]
                imports = {
                    c.root: "import " + ", ".join(_gaitsym_modules(c, replay_args))
                    for c in checkouts
                }
                replay_r, import_r = _rounds(
                    checkouts,
                    [
                        lambda c, a=replay_args: gaitsym(c, *a),
                        lambda c, i=imports: [c.python, "-c", i[c.root]],
                    ],
                    args.repeat,
                )
                replay_m = [_median(r) for r in replay_r]
                import_m = [_median(r) for r in import_r]
                share = ", ".join(f"{100 * i[0] / r[0]:.0f} %" for i, r in zip(import_m, replay_m))
                _row(f"gaitsym replay ({what})", replay_m, target)
                _row(
                    "  its imports (the modules it loads)",
                    import_m,
                    f"(share of the wall: {share})",
                )
    if "stats" in parts:
        with tempfile.TemporaryDirectory() as tmp:
            count = iter(range(10**6))

            def stats_argv(c: Checkout) -> list[str]:
                out = Path(tmp) / str(next(count))  # a fresh --out each run
                return gaitsym(c, "stats", "--subjects", str(COHORT), "--out", str(out), "--quiet")

            (stats_r,) = _rounds(checkouts, [stats_argv], args.stats_repeat)
        _row(
            "gaitsym stats --subjects data/cohort --out",
            [_median(r) for r in stats_r],
            f"(target <= 5 s; median of {args.stats_repeat})",
        )
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} at the end")


if __name__ == "__main__":
    main()
