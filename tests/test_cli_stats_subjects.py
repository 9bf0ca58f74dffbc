"""``gaitsym stats --subjects DIR``: problems printed at once, Table I and the --out files
from a study folder, --jobs and --format invariance, the session figures on data/cohort."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gaitsym.cli.main import main
from gaitsym.vocabulary import CONDITIONS
from tests.shared import SHARED

REAL = SHARED / "data" / "real" / "c3d" / "gaitalytics" / "treadmill_events.c3d"
COHORT = Path(__file__).resolve().parents[1] / "data" / "cohort"


def run(capsys, *argv):
    code = main(["stats", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def _study(root: Path) -> Path:
    """Three 'subjects' whose every condition links to the real treadmill trial."""
    if not REAL.exists():
        pytest.skip(f"shared data absent: {REAL}")
    for sid, side in (("R1", "right"), ("R2", "left"), ("R3", "right")):
        (root / sid).mkdir(parents=True)
        (root / sid / "subject.toml").write_text(
            f'id = "{sid}"\nbody_mass_kg = 55.3\nimpaired_side = "{side}"\n'
        )
        for c in CONDITIONS:
            p = root / sid / "trials" / c / f"{sid}_{c}.c3d"
            p.parent.mkdir(parents=True)
            p.symlink_to(REAL)
    return root


def test_every_problem_printed(tmp_path, capsys):
    a = tmp_path / "A" / "trials" / "ASSISTED"
    a.mkdir(parents=True)
    (tmp_path / "A" / "subject.toml").write_text('id = "A"\nimpaired_side = "left"\n')
    (tmp_path / "B" / "trials").mkdir(parents=True)
    code, out, err = run(capsys, "--subjects", str(tmp_path))
    assert code == 2 and out == ""
    lines = err.splitlines()
    # the unknown condition folder is a warning line (not used), the problems one error
    assert any(
        x.startswith("gaitsym stats: warning: ")
        and "trials/ASSISTED: not used: unknown condition 'ASSISTED'" in x
        for x in lines
    )
    first = next(i for i, x in enumerate(lines) if "error:" in x)
    assert lines[first].startswith("gaitsym stats: error: study ") and "2 problems" in lines[first]
    assert any("body_mass_kg is missing" in x for x in lines)
    assert any("B: has trials/ but no subject.toml" in x for x in lines)


def test_no_input_and_both_inputs(tmp_path, capsys):
    code, _, err = run(capsys)
    assert code == 2 and "--subjects DIR" in err
    assert main(["stats", "--subjects", str(tmp_path), "--values", "x.csv"]) == 2
    assert "not allowed with argument --subjects" in capsys.readouterr().err


@pytest.mark.slow
def test_study_to_table_and_out_files(tmp_path, capsys):
    root = _study(tmp_path / "study")
    out_dir = tmp_path / "out"
    code, out, err = run(capsys, "--subjects", str(root), "--out", str(out_dir), "--quiet")
    assert code == 0, err
    rows = [x for x in out.splitlines() if x.startswith("| ") and "Experimental" not in x]
    assert len(rows) == 4 and "NORMAL" in rows[0]
    for name in (
        "table1.csv",
        "table1.tex",
        "stats.json",
        "stats.md",
        "values.csv",
        "metrics.csv",
        "trials.csv",
        "table1_bars.png",
        "table1_bars.pdf",
        "hip_angles.png",
        "hip_angles.pdf",
    ):
        assert (out_dir / name).stat().st_size > 0, name
    assert "no session-2 log" in err
    report = json.loads((out_dir / "stats.json").read_text())
    cells = {(c["condition"], c["metric"]) for c in report["table"]}
    assert len(cells) == 28
    assert {c["n"] for c in report["table"]} == {3}


@pytest.mark.slow
def test_jobs_and_repeat_give_the_same_bytes(tmp_path, capsys):
    root = _study(tmp_path / "study")
    outs = []
    for jobs in ("1", "2"):
        d = tmp_path / f"out{jobs}"
        code, out, err = run(
            capsys,
            "--subjects",
            str(root),
            "--jobs",
            jobs,
            "--format",
            "json",
            "--out",
            str(d),
            "--quiet",
        )
        assert code == 0, err
        outs.append((out, {p.name: p.read_bytes() for p in sorted(d.iterdir())}))
    assert outs[0][0] == outs[1][0]
    assert outs[0][1] == outs[1][1]


def test_controller_source_needs_the_logs(tmp_path, capsys):
    root = _study(tmp_path / "study")
    code, _, err = run(capsys, "--subjects", str(root), "--phase-source", "controller")
    assert code == 2 and "phase source 'controller' needs" in err


@pytest.mark.slow
def test_cohort_session_figures(tmp_path, capsys):
    if not (COHORT / "study.toml").exists():
        pytest.skip(f"data/cohort absent ({COHORT}); create it with gaitsym simulate")
    out_dir = tmp_path / "out"
    code, out, err = run(
        capsys, "--subjects", str(COHORT), "--jobs", "2", "--out", str(out_dir), "--quiet"
    )
    assert code == 0, err
    assert (out_dir / "hip_angles.png").stat().st_size > 0
    if not list(COHORT.glob("*/sessions/S2.mcap")):
        # a cohort without a session-2 log (data/cohort ships SIM03's): the figures are skipped
        assert "no session-2 log in the study; session figures skipped" in err
        return
    for name in (
        "session_episodes.png",
        "session_episodes.pdf",
        "session_episodes.csv",
        "bo_landscapes.png",
        "bo_landscapes.pdf",
    ):
        assert (out_dir / name).stat().st_size > 0, name
