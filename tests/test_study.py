"""gaitsym.analysis.study: the folder is validated as a whole (every problem at once, with paths),
then computed identically with one or several worker processes; the simulated cohort
end to end with a golden table."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from gaitsym.analysis import study as S
from gaitsym.errors import InputError
from gaitsym.vocabulary import CONDITIONS, METRICS
from tests.shared import SHARED

REAL = SHARED / "data" / "real" / "c3d" / "gaitalytics" / "treadmill_events.c3d"
COHORT = Path(__file__).resolve().parents[1] / "data" / "cohort"
GOLDEN = Path(__file__).resolve().parent / "golden" / "cohort_metrics.csv"

SUBJECT = """id = "{id}"
{mass}height_m = 1.7
impaired_side = "{side}"
"""


def _fake_c3d(path: Path) -> None:
    """A file with a C3D header's key byte (enough for the structural check)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"\x02\x50" + bytes(510))


def _subject(
    root: Path,
    sid: str,
    *,
    mass: float | None = 60.0,
    side: str = "right",
    conditions=CONDITIONS,
    make=_fake_c3d,
) -> Path:
    folder = root / sid
    folder.mkdir(parents=True)
    (folder / S.SUBJECT_FILE).write_text(
        SUBJECT.format(
            id=sid, side=side, mass=f"body_mass_kg = {mass}\n" if mass is not None else ""
        )
    )
    for c in conditions:
        make(folder / S.TRIALS_DIR / c / f"{sid}_{c}_01.c3d")
    return folder


def test_every_problem_reported_at_once(tmp_path):
    _subject(tmp_path, "A", mass=None)  # missing mass
    b = _subject(tmp_path, "B", conditions=CONDITIONS[:3])  # missing ASSISTED_OPTIMAL
    (b / S.TRIALS_DIR / "ASSISTED").mkdir()  # unknown condition folder
    bad = b / S.TRIALS_DIR / "NORMAL" / "B_NORMAL_02.c3d"
    bad.write_text("not a c3d file at all\n")  # unreadable as C3D
    _subject(tmp_path, "C", side="none")
    (tmp_path / "D" / S.TRIALS_DIR).mkdir(parents=True)  # trials but no subject file
    with pytest.raises(InputError) as err:
        S.discover_study(tmp_path)
    lines = str(err.value).splitlines()
    text = str(err.value)
    # B's missing condition is kept (unbalanced data), its unknown folder and non-C3D trial
    # are not problems but unused / bad (tests/test_study_design.py); the three subject
    # problems stop it, and B, the only usable subject, leaves a declared condition empty
    assert "4 problems" in lines[0] and "nothing was computed" in lines[0]
    assert len(lines) == 5
    assert "condition ASSISTED_OPTIMAL (one of the declared conditions" in text
    assert f"{tmp_path / 'A' / 'subject.toml'}: body_mass_kg is missing" in text
    assert "impaired_side is 'none'; a study's symmetry metrics need left or right" in text
    assert f"{tmp_path / 'D'}: has trials/ but no subject.toml" in text


def test_protocol_json_problems_and_controller_needs_logs(tmp_path):
    a = _subject(tmp_path, "A")
    _subject(tmp_path, "B")
    (a / S.PROTOCOL_FILE).write_text(
        json.dumps(
            {
                "trials": [
                    {
                        "file": "trials/NORMAL/A_NORMAL_01.c3d",
                        "condition": "IMPAIRED",
                        "session": 1,
                        "start_ns": 0,
                    },
                    {"file": "recordings/missing.c3d", "condition": "NORMAL"},
                    {"file": "trials/IMPAIRED/A_IMPAIRED_01.c3d", "condition": "WALKING"},
                ],
                "sessions": {"S1": {"log": "sessions/S1.mcap"}},
            }
        )
    )
    with pytest.raises(InputError) as err:
        S.discover_study(tmp_path)
    text = str(err.value)
    assert "says 'IMPAIRED'" in text
    assert "recordings/missing.c3d: trial listed in protocol.json is missing" in text
    assert "unknown condition 'WALKING'" in text
    assert "sessions/S1.mcap: session log listed in protocol.json is missing" in text
    # no protocol.json: with the controller phase every trial is a bad trial (no session log,
    # no start_ns), each listed with the reason; the mocap phase needs neither
    (a / S.PROTOCOL_FILE).unlink()
    ctl = S.discover_study(tmp_path, phase_source="controller")
    n_trials = len(list(tmp_path.glob("*/trials/*/*.c3d")))
    assert len(ctl.bad) == n_trials > 0
    assert all(
        "phase source 'controller' needs the trial's session log" in b.reason for b in ctl.bad
    )
    with pytest.raises(S.BadTrialsError, match="phase source 'controller' needs"):
        S.compute_study(ctl, phase_source="controller")
    assert len(S.discover_study(tmp_path).subjects) == 2


def test_unknown_phase_source_and_missing_folder(tmp_path):
    with pytest.raises(InputError, match="phase source"):
        S.discover_study(tmp_path, phase_source="imu")
    with pytest.raises(InputError, match="study folder not found"):
        S.discover_study(tmp_path / "nope")


def _real_study(root: Path) -> Path:
    """Two 'subjects' whose four conditions all link to the real treadmill trial (with
    opposite impaired sides): a study that can be computed without the simulator."""
    if not REAL.exists():
        pytest.skip(f"shared data absent: {REAL}")

    def link(path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.symlink_to(REAL)

    for sid, side in (("R1", "right"), ("R2", "left")):
        folder = root / sid
        folder.mkdir(parents=True)
        # mass and anthropometrics from the file's PROCESSING parameters (55.3 kg)
        (folder / S.SUBJECT_FILE).write_text(
            f'id = "{sid}"\nbody_mass_kg = 55.3\nimpaired_side = "{side}"\n'
        )
        for c in CONDITIONS:
            link(folder / S.TRIALS_DIR / c / f"{sid}_{c}.c3d")
    return root


@pytest.mark.slow
def test_compute_jobs_do_not_change_the_result(tmp_path):
    study = S.discover_study(_real_study(tmp_path))
    one = S.compute_study(study, jobs=1)
    two = S.compute_study(study, jobs=2)
    pd.testing.assert_frame_equal(one.table, two.table)
    t = one.table.set_index(["subject", "condition"])
    assert list(t.index.get_level_values(0).unique()) == ["R1", "R2"]
    assert list(t.loc["R1"].index) == list(CONDITIONS)
    # the same walking as both sides: R2's SAP is R1's with the sign flipped; HPI = 1
    np.testing.assert_allclose(t.loc["R1", "SAP_fle"], -t.loc["R2", "SAP_fle"])
    np.testing.assert_allclose(t["HPI"], 1.0)
    v = one.values()
    assert list(v.columns) == ["subject", "condition", "metric", "value"]
    assert len(v) == 2 * 4 * len(METRICS)


@pytest.mark.slow
def test_window_of_a_recording(tmp_path):
    root = _real_study(tmp_path)
    # R1 NORMAL: the first 6 s of the recording only, given in protocol.json
    (root / "R1" / S.PROTOCOL_FILE).write_text(
        json.dumps(
            {
                "trials": [
                    {
                        "file": "trials/NORMAL/R1_NORMAL.c3d",
                        "condition": "NORMAL",
                        "window_s": [0.0, 6.0],
                    }
                ]
            }
        )
    )
    res = S.compute_study(S.discover_study(root))
    t = res.table.set_index(["subject", "condition"])
    assert t.loc[("R1", "NORMAL"), "strides_hlth"] < t.loc[("R1", "IMPAIRED"), "strides_hlth"]


# ------------------------------------------------------------------ the simulated cohort


def _cohort():
    if not (COHORT / "study.toml").exists():
        pytest.skip(
            f"data/cohort absent ({COHORT}); create it with gaitsym simulate (docs/study-layout.md)"
        )
    return COHORT


def _cohort_result(phase_source="mocap"):
    return S.compute_study(
        S.discover_study(_cohort(), phase_source), phase_source=phase_source, jobs=2
    )


@pytest.mark.slow
def test_cohort_end_to_end_plausible():
    res = _cohort_result()
    t = res.table
    assert len(t) == 4 * len(set(t.subject))
    from gaitsym.analysis import stats

    report = stats.analyze(res.values())
    summary = report.summary.set_index(["condition", "metric"])["mean"]
    assert summary.index.get_level_values(0).nunique() == 4
    assert summary.index.get_level_values(1).nunique() == 7
    assert abs(summary[("NORMAL", "SAP_fle")]) < 3.0
    assert summary[("IMPAIRED", "SAP_fle")] > summary[("NORMAL", "SAP_fle")] + 2.0
    assert summary[("NORMAL", "SI_TOA")] > 0.95
    assert summary[("IMPAIRED", "SI_TOA")] < summary[("NORMAL", "SI_TOA")]
    assert summary[("NORMAL", "HPI")] == pytest.approx(1.0)
    assert all(0.3 < summary[(c, "HPI")] < 3.0 for c in CONDITIONS)


def test_the_longest_tasks_are_sent_first(monkeypatch):
    """On data/cohort SIM03's subject task (its trials and its 25-MB log) is the longest and
    the session figures' log read alone the shortest: sent first and last, so that no long
    task starts when the other worker is about to fall idle."""
    import gaitsym.execution

    class Sent(Exception):
        pass

    def record(fn, items, **options):
        raise Sent([("session" if t[0] == "session" else t[0].id) for t in items])

    monkeypatch.setattr(gaitsym.execution, "run_tasks", record)
    study = S.discover_study(_cohort())
    with pytest.raises(Sent) as sent:
        S.compute_study(study, session_subject="SIM03")
    order = sent.value.args[0]
    assert order[0] == "SIM03" and order[-1] == "session" and len(order) == 6


@pytest.mark.slow
def test_cohort_golden_table():
    res = _cohort_result()
    cols = ["subject", "condition"] + list(METRICS) + ["HPI_human"]
    got = res.table[cols].round(6)
    if os.environ.get("GAITSYM_UPDATE_GOLDEN"):
        GOLDEN.parent.mkdir(exist_ok=True)
        got.to_csv(GOLDEN, index=False)
    if not GOLDEN.exists():
        pytest.skip(
            f"golden file absent: {GOLDEN} (write it with GAITSYM_UPDATE_GOLDEN=1 pytest "
            "tests/test_study.py::test_cohort_golden_table)"
        )
    want = pd.read_csv(GOLDEN)
    pd.testing.assert_frame_equal(got.reset_index(drop=True), want, check_dtype=False, atol=1e-6)
    # and Table I as printed (4 rows x 7 metrics, mean +- SD)
    from gaitsym.analysis import stats

    table1 = stats.render_table1(stats.analyze(res.values()).summary, fmt="markdown")
    golden_t1 = GOLDEN.with_name("cohort_table1.md")
    if os.environ.get("GAITSYM_UPDATE_GOLDEN"):
        golden_t1.write_text(table1)
    assert table1 == golden_t1.read_text()
    assert (
        len([x for x in table1.splitlines() if x.startswith("| ") and "Experimental" not in x]) == 4
    )


def test_cohort_controller_phase_source_runs_on_the_logged_trials():
    """data/cohort ships one session log (SIM03's session 2, data/README.md): with the
    controller phase every trial without its log is a bad trial, listed with its reason, and
    the trials the log covers are analysed."""
    cohort = _cohort()
    logged = {p.parent.parent.name for p in cohort.glob("*/sessions/S*.mcap")}
    study = S.discover_study(cohort, "controller")
    n_trials = len(list(cohort.glob("*/trials/*/*.c3d")))
    assert all("phase source 'controller' needs" in b.reason for b in study.bad)
    if len(list(cohort.glob("*/sessions/S*.mcap"))) == 10:  # a cohort with every log
        assert not study.bad
        res = _cohort_result("controller")
        assert np.isfinite(res.table[list(METRICS)].to_numpy()).all()
        return
    assert {b.subject for b in study.bad} == {s.id for s in study.subjects}  # all lack a log
    usable = sum(len(s.trials) for s in study.subjects)
    assert usable + len(study.bad) == n_trials and usable > 0
    assert {s.id for s in study.subjects if s.trials} <= logged


@pytest.mark.slow
def test_cohort_controller_phase_source_skipping_the_unlogged_trials():
    """The spatial metrics do not depend on the gait phase: SAP and SI_ROM of the logged
    trials under the controller phase equal the golden mocap-phase values; the temporal ones
    are computed (finite), and HPI is undefined (NORMAL, its reference, has no log)."""
    study = S.discover_study(_cohort(), "controller")
    if not study.bad:
        pytest.skip("this cohort has every log (the test above covers it)")
    res = S.compute_study(study, phase_source="controller", skip_bad_trials=True, jobs=2)
    assert len(res.skipped) == len(study.bad)
    got = res.table.set_index(["subject", "condition"])
    want = pd.read_csv(GOLDEN).set_index(["subject", "condition"]).loc[got.index]
    for m in ("SAP_fle", "SAP_ex", "SI_ROM"):
        np.testing.assert_allclose(got[m], want[m], atol=1e-6, err_msg=m)
    assert np.isfinite(got[["TAP_fle", "TAP_ex", "SI_TOA"]].to_numpy()).all()
    assert got["HPI"].isna().all() and "NORMAL" not in set(got.index.get_level_values(1))


@pytest.mark.slow
def test_cohort_stride_warnings_are_the_inconsistent_cells():
    res = _cohort_result()
    t = res.table
    ratio = t["stride_s_hlth"] / t["stride_s_imp"]
    bad = t[(ratio < 0.8) | (ratio > 1.25)]
    assert len(res.warnings) == len(bad)
    for w, (_, r) in zip(res.warnings, bad.iterrows()):
        assert f"{r['subject']}/trials/{r['condition']}" in w
    for w in res.warnings:
        print(w)


# ------------------------------------------------------------------ a session log over episodes


@pytest.fixture(scope="module")
def synthetic_hil_log(tmp_path_factory):
    """A 150 s synthetic walking session in mode hil (6 HIL episodes), recorded through the
    real loop (gaitsym.synthetic: a waveform, not a person)."""
    from gaitsym.synthetic import record_synthetic_session

    path = tmp_path_factory.mktemp("log") / "S2.mcap"
    record_synthetic_session(path, duration_s=150.0, atomic=True)
    return path


@pytest.mark.slow
def test_session_trace_and_landscapes_from_a_log(synthetic_hil_log, tmp_path):
    from gaitsym.analysis import plots
    from gaitsym.biomech.subject import Subject
    from gaitsym.logs import TOPIC_BO_EPISODE, read_log

    spec = S.SubjectSpec(
        tmp_path,
        Subject(id="SYN01", body_mass_kg=60.0, impaired_side="left"),
        (),
        (S.SessionSpec(2, synthetic_hil_log),),
    )
    sd = S.load_session(spec, 2)
    bo = read_log(synthetic_hil_log, topics=[TOPIC_BO_EPISODE]).topics[TOPIC_BO_EPISODE].to_pandas()
    tr = sd.trace
    # one row per HIL episode (no protocol.json: the ticks' episode numbers), gains = the BO log's
    assert list(tr["hil_episode"]) == list(range(len(tr)))
    assert len(tr) >= len(bo)
    done = tr.iloc[: len(bo)]
    np.testing.assert_allclose(done["k_theta"], bo["k_theta"])
    np.testing.assert_allclose(done["k_varphi"], bo["k_varphi"])
    np.testing.assert_allclose(done["objective"], bo["objective"])
    # 20 gait cycles per episode (the first also holds the start-up cycles)
    assert (tr["gait_cycles"].iloc[1 : len(bo)] == 20).all() and tr["gait_cycles"].iloc[0] >= 20
    scapes = S.session_landscapes(sd, [int(bo["episode"].iloc[-1])], grid_points=21)
    ls = scapes[0]["landscape"]
    assert ls.mean.shape == (21, 21) and np.all(ls.ei >= 0)
    assert len(scapes[0]["y"]) == len(bo)
    paths = plots.save_figures(
        [
            plots.FigureSpec(tmp_path / "session", plots.session_figure, (tr,)),
            plots.FigureSpec(tmp_path / "bo", plots.landscape_figure, (scapes,), cost=3.0),
        ],
        jobs=2,
    )
    # the costlier figure is started first; the files still come back in the given order
    assert [p.name for p in paths] == ["session.png", "session.pdf", "bo.png", "bo.pdf"]
    with pytest.raises(InputError, match="no BO landscape"):
        S.session_landscapes(sd, [999])
