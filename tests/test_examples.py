"""Every script in examples/ uses only the public API, runs (in a temporary output folder)
and writes what it says.

The public API is what tests/public_api.py defines (``gaitsym``'s and every sub-package's
``__all__``), checked on the script's syntax tree. Examples that need data/cohort are
skipped while it is absent.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.public_api import private_uses

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
COHORT = ROOT / "data" / "cohort"

# script -> (needs data/cohort, files it must write into the output folder)
EXPECTED = {
    "table1_from_cohort.py": (
        True,
        (
            "table1.md",
            "table1.tex",
            "metrics.csv",
            "table1_bars.png",
            "table1_bars.pdf",
            "hip_angles.png",
        ),
    ),
    "replay_session.py": (True, ("replay.png", "replay.pdf")),
    "tutorial.py": (True, ("table1.md",)),
    "objective_landscape.py": (False, ("landscape.csv", "landscape.png", "landscape.pdf")),
}


def test_every_example_is_listed():
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(EXPECTED)


@pytest.mark.parametrize("script", sorted(EXPECTED))
def test_example_uses_only_the_public_api(script):
    path = EXAMPLES / script
    assert private_uses(path.read_text(encoding="utf-8"), str(path)) == []


@pytest.mark.slow  # end to end: replays, simulated sessions and studies
@pytest.mark.parametrize("script", sorted(EXPECTED))
def test_example_runs(script, tmp_path):
    needs_cohort, files = EXPECTED[script]
    if needs_cohort and not (COHORT / "study.toml").exists():
        pytest.skip(f"data/cohort absent ({COHORT}); create it with gaitsym simulate")
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / script), "", str(out)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    for name in files:
        assert (out / name).stat().st_size > 0, name
    if script == "tutorial.py":  # Table I of data/cohort, as the golden file has it
        golden = ROOT / "tests" / "golden" / "cohort_table1.md"
        assert (out / "table1.md").read_text(encoding="utf-8") == golden.read_text(encoding="utf-8")
        assert "verdict match" in proc.stdout
