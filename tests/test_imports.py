"""Import hygiene: a command or a script loads only what it uses (not timed: which modules
are in sys.modules after the import, in a fresh interpreter)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

HEAVY = ("scipy.stats", "pandas", "matplotlib", "pingouin", "pyarrow")
REPLAY_HEAVY = (*HEAVY, "scipy", "ezc3d", "dask", "distributed")
"""A verified replay of a gaitsym log without BO episodes (a session-1 log) needs
none of scipy, the C3D reader or the execution layer's Dask (a log with HIL episodes re-runs
the Bayesian optimiser, which uses scipy)."""


def _loaded_after(code: str, heavy: tuple[str, ...] = HEAVY) -> list[str]:
    """The ``heavy`` modules a fresh interpreter has loaded after running ``code``."""
    probe = (
        f"{code}\nimport sys, json\nprint(json.dumps([m for m in {heavy!r} if m in sys.modules]))"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True, cwd=REPO
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize(
    "code",
    [
        "import gaitsym",
        "import gaitsym.control",
        "from gaitsym.configfile import load_config; load_config()",
        "from gaitsym.control.controller import AANController, ControllerConfig; "
        "AANController(ControllerConfig(mode='hil'))",
        "import gaitsym.cli.main as m; m.build_parser()",  # gaitsym --help
        "import gaitsym.analysis.study.layout",  # the simulator's study-layout names
        "import gaitsym.cli.replay, gaitsym.replay; from gaitsym import replay_log",
        "import gaitsym.logs; from gaitsym import read_log",
    ],
)
def test_light_imports_load_no_heavy_library(code):
    assert _loaded_after(code) == []


def test_statistics_and_figures_load_pingouin_and_matplotlib_only_when_used():
    code = "import gaitsym.analysis.plots, gaitsym.analysis.stats, gaitsym.cli.stats"
    loaded = _loaded_after(code)
    assert "matplotlib" not in loaded and "pingouin" not in loaded


def _replay_code(log) -> str:
    """``gaitsym replay LOG`` run to the end in a fresh interpreter (the command, not only its
    imports: a module imported inside a function counts)."""
    return (
        "import contextlib, io, runpy, sys\n"
        f"sys.argv = ['gaitsym', 'replay', {str(log)!r}, '--quiet']\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n"
        "        runpy.run_module('gaitsym.cli.main', run_name='__main__')\n"
        "    except SystemExit as e:\n"
        "        assert e.code in (0, None), e.code\n"
    )


@pytest.mark.slow
def test_replay_of_a_log_without_bo_loads_no_heavy_library(tmp_path):
    from gaitsym.synthetic import record_synthetic_session

    log = tmp_path / "fixed.mcap"
    record_synthetic_session(log, duration_s=20.0)
    assert _loaded_after(_replay_code(log), REPLAY_HEAVY) == []


@pytest.mark.slow
def test_replay_of_the_shipped_hil_log_loads_scipy_and_nothing_else_heavy():
    """The shipped session-2 log re-runs the Bayesian optimiser (scipy: the GP's Cholesky
    factor, its hyper-parameter fit and the Sobol restarts of scipy.stats.qmc); still no
    pandas, figures, statistics, C3D reader or Dask."""
    logs = sorted((REPO / "data" / "cohort").glob("*/sessions/S2.mcap"))
    if not logs:
        pytest.skip("no session-2 log in data/cohort")
    heavy = tuple(m for m in REPLAY_HEAVY if not m.startswith("scipy"))
    assert _loaded_after(_replay_code(logs[0]), heavy) == []


def test_trial_analysis_loads_no_statistics_or_figures():
    """Analysing C3D trials (``gaitsym trial``) needs scipy.signal, not pingouin or
    matplotlib."""
    code = "import gaitsym.biomech.trial, gaitsym.analysis.metrics, gaitsym.cli.trial"
    assert _loaded_after(code, ("pingouin", "matplotlib", "seaborn", "xarray")) == []
