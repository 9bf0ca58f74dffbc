"""Issue 13: a study's own design. Conditions declared as data (and every bad declaration one
line naming its key), the manifest (every bad row one line naming its row), each kind of
unused file or folder one warning line with its reason, each kind of bad trial named with
its reason, and the three-condition study built from the shared real C3D files."""

from __future__ import annotations

import json
import math
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import scipy.stats

from gaitsym.analysis import study as S
from gaitsym.analysis.conditions import (
    DEFAULT_CONDITIONS,
    conditions_from_toml,
    make_conditions,
    resolve_conditions,
)
from gaitsym.errors import InputError
from gaitsym.vocabulary import CONDITION_LABELS, CONDITIONS, REFERENCE_CONDITION
from tests.shared import need

LAB = ("BASELINE", "EXO_OFF", "EXO_AAN")


def _fake_c3d(path: Path) -> None:
    """A file with a C3D header's key byte (enough for the structural checks)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"\x02\x50" + bytes(510))


def _folder_study(root: Path, conditions=LAB, subjects=("A", "B"), declare=True) -> Path:
    root.mkdir(parents=True, exist_ok=True)
    if declare:
        (root / "study.toml").write_text(
            textwrap.dedent(
                f"""\
                [conditions]
                order = {list(conditions)!r}
                reference = "{conditions[0]}"
                """
            ).replace("'", '"')
        )
    for sid in subjects:
        (root / sid).mkdir()
        (root / sid / "subject.toml").write_text(
            f'id = "{sid}"\nbody_mass_kg = 60\nimpaired_side = "left"\n'
        )
        for c in conditions:
            _fake_c3d(root / sid / "trials" / c / f"{sid}_{c}.c3d")
    return root


# ------------------------------------------------------------------ conditions as data


def test_default_is_the_papers_design():
    assert DEFAULT_CONDITIONS.order == CONDITIONS
    assert DEFAULT_CONDITIONS.reference == REFERENCE_CONDITION
    assert {c: DEFAULT_CONDITIONS.label(c) for c in CONDITIONS} == CONDITION_LABELS
    assert conditions_from_toml({}, "study.toml") is None
    # the list form gaitsym simulate writes is the order alone
    legacy = conditions_from_toml({"conditions": list(CONDITIONS)}, "study.toml")
    assert legacy == DEFAULT_CONDITIONS


def test_study_toml_declaration(tmp_path):
    root = _folder_study(tmp_path / "s")
    (root / "study.toml").write_text(
        '[conditions]\norder = ["BASELINE", "EXO_OFF", "EXO_AAN"]\nreference = "EXO_OFF"\n'
        'labels = { BASELINE = "Baseline", EXO_AAN = "Exo, assist-as-needed" }\n'
    )
    st = S.discover_study(root)
    assert st.conditions.order == LAB and st.conditions.reference == "EXO_OFF"
    assert [st.conditions.label(c) for c in LAB] == ["Baseline", "EXO_OFF", "Exo, assist-as-needed"]
    # the caller overrides the order and the reference; declared labels are kept
    st2 = S.discover_study(
        root, conditions=["EXO_AAN", "BASELINE", "EXO_OFF"], reference="BASELINE"
    )
    assert st2.conditions.order == ("EXO_AAN", "BASELINE", "EXO_OFF")
    assert st2.conditions.label("BASELINE") == "Baseline"
    assert [t.condition for t in st2.subjects[0].trials] == ["EXO_AAN", "BASELINE", "EXO_OFF"]


@pytest.mark.parametrize(
    "toml, message",
    [
        (
            'order = ["BASELINE"]',
            "[conditions] order: 1 condition(s) (BASELINE); a comparison needs at least 2",
        ),
        (
            'order = ["A", "B"]\nreference = "C"',
            "[conditions] reference 'C' is not among the conditions (A, B)",
        ),
        ('order = ["A", "A", "B"]', "[conditions] order: condition(s) listed twice: A"),
        (
            'order = ["A", "B"]\nlabels = { C = "x" }',
            "[conditions] labels: 'C' is not among the conditions",
        ),
        ('order = ["A", "B C"]', "[conditions] order: 'B C' is not a condition name"),
        ('order = ["A", "B"]\ncolour = 1', "unknown key(s) colour in [conditions]"),
        ('reference = "A"', "[conditions] needs 'order'"),
    ],
)
def test_bad_declarations_are_one_line_naming_the_key(tmp_path, toml, message):
    root = _folder_study(tmp_path / "s")
    (root / "study.toml").write_text("[conditions]\n" + toml + "\n")
    with pytest.raises(InputError) as err:
        S.discover_study(root)
    text = str(err.value)
    assert "\n" not in text and message in text and "study.toml" in text


def test_caller_keys_name_the_flags():
    with pytest.raises(InputError) as err:
        resolve_conditions(["A"], None, source="command line", keys={"order": "--conditions"})
    assert str(err.value).startswith("command line: --conditions: 1 condition(s)")
    with pytest.raises(InputError, match=r"--reference 'Z' is not among the conditions \(A, B\)"):
        resolve_conditions(["A", "B"], "Z", keys={"reference": "--reference"})
    # the library's own messages name no flag
    with pytest.raises(InputError) as err:
        make_conditions(["A", "B"], "Z")
    assert "--" not in str(err.value)
    # reference default: the paper's when present, else the first
    assert resolve_conditions(["IMPAIRED", "NORMAL"]).reference == "NORMAL"
    assert resolve_conditions(["X", "Y"]).reference == "X"


def test_metrics_table_hpi_of_the_reference_and_the_gaps():
    from gaitsym.analysis import metrics as M

    base = {"tau_hip_nm_per_kg": 0.5, "tau_hip_human_nm_per_kg": float("nan")}
    details = {
        ("P1", "BASELINE"): base,
        ("P1", "EXO_AAN"): {**base, "tau_hip_nm_per_kg": 0.75},
        ("P2", "EXO_AAN"): base,  # no reference condition
    }
    t = M.metrics_table(details, "BASELINE").set_index(["subject", "condition"])
    assert t.loc[("P1", "BASELINE"), "HPI"] == 1.0 and t.loc[("P1", "EXO_AAN"), "HPI"] == 1.5
    assert math.isnan(t.loc[("P2", "EXO_AAN"), "HPI"])
    gaps = M.hpi_gaps(t.reset_index(), "BASELINE")
    assert len(gaps) == 1 and gaps[0].startswith("subject P2 has no BASELINE (reference)")
    # no subject has the paper's NORMAL: said, not a silent NaN
    with pytest.raises(InputError, match="no subject has the reference condition 'NORMAL'"):
        M.metrics_table(details)
    # ... unless its trials were there and left out (skip_bad_trials): every HPI undefined
    t = M.metrics_table(details, reference_skipped=True)
    assert t["HPI"].isna().all() and len(t) == 3


# ------------------------------------------------------------------ unbalanced folder studies


def test_subject_missing_a_condition_is_kept(tmp_path):
    root = _folder_study(tmp_path / "s", subjects=("A", "B", "C"))
    for f in (root / "C" / "trials" / "EXO_OFF").iterdir():
        f.unlink()
    (root / "C" / "trials" / "EXO_OFF").rmdir()
    st = S.discover_study(root)
    assert [s.id for s in st.subjects] == ["A", "B", "C"]
    assert st.n_per_condition() == {"BASELINE": 3, "EXO_OFF": 2, "EXO_AAN": 3}
    assert st.complete_subjects() == ["A", "B"]
    text = S.render_study_check(st)
    assert "subjects per condition (n): BASELINE 3, EXO_OFF 2, EXO_AAN 3" in text
    assert (
        "complete subjects (every condition; the repeated-measures tests use these): 2 of 3" in text
    )


def test_declared_condition_without_trials_is_a_problem(tmp_path):
    root = _folder_study(tmp_path / "s", declare=False, conditions=CONDITIONS[:3])
    with pytest.raises(InputError) as err:
        S.discover_study(root)  # the paper's four by default; no subject has ASSISTED_OPTIMAL
    assert "condition ASSISTED_OPTIMAL (one of the declared conditions" in str(err.value)
    assert len(S.discover_study(root, conditions=CONDITIONS[:3]).subjects) == 2


# ------------------------------------------------------------------ unused: one line each


def _add_root_c3d(root):
    _fake_c3d(root / "loose.c3d")
    return root / "loose.c3d", "wrong place: a trial goes in <subject>/trials/<CONDITION>/"


def _add_root_file(root):
    (root / "notes.txt").write_text("x")
    return root / "notes.txt", "not part of the study layout"


def _add_folder_without_subject_file(root):
    (root / "misc").mkdir()
    return root / "misc", "not a subject folder (no subject.toml)"


def _add_subject_without_trials(root):
    (root / "Z").mkdir()
    (root / "Z" / "subject.toml").write_text(
        'id = "Z"\nbody_mass_kg = 60\nimpaired_side = "left"\n'
    )
    return root / "Z", "subject Z has no trials of the conditions"


def _add_file_under_trials(root):
    _fake_c3d(root / "A" / "trials" / "x.c3d")
    return root / "A" / "trials" / "x.c3d", "wrong place: a trial goes in trials/<CONDITION>/"


def _add_unknown_condition(root):
    _fake_c3d(root / "A" / "trials" / "EXO_TYPO" / "t.c3d")
    return (
        root / "A" / "trials" / "EXO_TYPO",
        "unknown condition 'EXO_TYPO' (the conditions are BASELINE, EXO_OFF, EXO_AAN",
    )


def _add_not_c3d(root):
    (root / "A" / "trials" / "BASELINE" / "events.csv").write_text("x")
    return root / "A" / "trials" / "BASELINE" / "events.csv", "not a C3D file"


def _add_folder_in_condition(root):
    _fake_c3d(root / "A" / "trials" / "BASELINE" / "old" / "t.c3d")
    return (
        root / "A" / "trials" / "BASELINE" / "old",
        "wrong place: folders inside a condition folder",
    )


def _add_c3d_in_subject_folder(root):
    _fake_c3d(root / "A" / "static.c3d")
    return root / "A" / "static.c3d", "wrong place: a trial goes in trials/<CONDITION>/"


def _add_unlisted_session_log(root):
    (root / "A" / "sessions").mkdir()
    (root / "A" / "sessions" / "S1.mcap").write_bytes(b"x")
    return root / "A" / "sessions", "session log not listed in protocol.json 'sessions'"


def _add_unlisted_subject(root):
    text = (root / "study.toml").read_text()
    (root / "study.toml").write_text('subjects = ["A", "B"]\n' + text)
    (root / "C").mkdir()
    (root / "C" / "subject.toml").write_text(
        'id = "C"\nbody_mass_kg = 60\nimpaired_side = "left"\n'
    )
    return root / "C", "not listed in study.toml 'subjects'"


@pytest.mark.parametrize(
    "add",
    [
        _add_root_c3d,
        _add_root_file,
        _add_folder_without_subject_file,
        _add_subject_without_trials,
        _add_file_under_trials,
        _add_unknown_condition,
        _add_not_c3d,
        _add_folder_in_condition,
        _add_c3d_in_subject_folder,
        _add_unlisted_session_log,
        _add_unlisted_subject,
    ],
)
def test_each_kind_of_unused_item_gives_one_line(tmp_path, add):
    root = _folder_study(tmp_path / "s")
    assert S.discover_study(root).unused == ()
    path, reason = add(root)
    st = S.discover_study(root)
    assert len(st.unused) == 1, st.unused
    assert st.unused[0].path == str(path)
    assert reason in st.unused[0].reason
    assert st.unused[0].line().startswith(f"{path}: not used: ")
    assert st.unused[0].line() in S.render_study_check(st)


def test_not_a_c3d_is_a_bad_trial_found_before_computing(tmp_path):
    root = _folder_study(tmp_path / "s")
    bad = root / "B" / "trials" / "EXO_OFF" / "B_EXO_OFF.c3d"
    bad.write_text("a text file named .c3d\n")
    st = S.discover_study(root)
    assert [(b.subject, b.condition, b.trial) for b in st.bad] == [("B", "EXO_OFF", str(bad))]
    assert "is not a C3D file" in st.bad[0].reason
    assert st.n_per_condition()["EXO_OFF"] == 1
    with pytest.raises(S.BadTrialsError) as err:
        S.compute_study(st)
    assert str(bad) in str(err.value) and "--" not in str(err.value)


# ------------------------------------------------------------------ the manifest


def _manifest(
    tmp_path: Path, rows: list[str], header="subject,condition,path,body_mass_kg,impaired_side"
) -> Path:
    for name in ("a.c3d", "b.c3d", "c.c3d"):
        _fake_c3d(tmp_path / "data" / name)
    path = tmp_path / "trials.csv"
    path.write_text("\n".join([header, *rows]) + "\n")
    return path


GOOD = [
    "P1,BASELINE,data/a.c3d,60,left",
    "P1,EXO_OFF,data/b.c3d,,",
    "P1,EXO_AAN,data/c.c3d,,",
    "P2,BASELINE,data/a.c3d,70,right",
    "P2,EXO_AAN,data/c.c3d,70,",
]


def test_manifest_study(tmp_path):
    st = S.study_from_manifest(_manifest(tmp_path, GOOD), LAB, "BASELINE")
    assert [s.id for s in st.subjects] == ["P1", "P2"]
    p1, p2 = st.subjects
    assert p1.subject.body_mass_kg == 60 and p1.subject.impaired_side == "left"  # given once
    assert p2.subject.impaired_side == "right"
    assert [t.condition for t in p1.trials] == list(LAB)
    assert p1.trials[0].path == tmp_path / "data" / "a.c3d"
    assert st.n_per_condition() == {"BASELINE": 2, "EXO_OFF": 1, "EXO_AAN": 2}
    assert (
        "condition EXO_OFF: 1 subject(s); it will be reported and left out"
        in S.render_study_check(st)
    )
    # a study.toml beside the manifest declares the conditions when the caller does not
    (tmp_path / "study.toml").write_text(
        '[conditions]\norder = ["BASELINE", "EXO_OFF", "EXO_AAN"]\n'
    )
    assert S.study_from_manifest(tmp_path / "trials.csv").conditions.order == LAB
    # the library call with a pandas DataFrame (the docs' example)
    frame = pd.DataFrame(
        {
            "subject": ["P1", "P1", "P2", "P2"],
            "condition": ["BASELINE", "EXO_AAN", "BASELINE", "EXO_AAN"],
            "path": [str(tmp_path / "data" / n) for n in ("a.c3d", "c.c3d", "a.c3d", "b.c3d")],
            "body_mass_kg": [60.0, None, 70.0, None],
            "impaired_side": ["left", None, "right", "right"],
        }
    )
    st = S.study_from_manifest(frame, conditions=["BASELINE", "EXO_AAN"], reference="BASELINE")
    assert st.conditions.order == ("BASELINE", "EXO_AAN") and len(st.subjects) == 2


def test_manifest_without_session_logs_under_the_controller_phase_has_bad_trials(tmp_path):
    # no session_log, no start_ns: every trial is a bad trial with the reason (exit 2 in the
    # CLI, or skipped), not a problem that stops the study from loading
    st = S.study_from_manifest(
        _manifest(tmp_path, GOOD), LAB, "BASELINE", phase_source="controller"
    )
    assert len(st.bad) == len(GOOD) and not any(s.trials for s in st.subjects)
    assert all(
        "phase source 'controller' needs the subject's session_log" in b.reason for b in st.bad
    )
    assert {(b.subject, b.condition) for b in st.bad} == {tuple(r.split(",")[:2]) for r in GOOD}


def test_manifest_unknown_column_is_a_warning(tmp_path):
    st = S.study_from_manifest(
        _manifest(
            tmp_path,
            [r + ",x" for r in GOOD],
            "subject,condition,path,body_mass_kg,impaired_side,notes",
        ),
        LAB,
    )
    assert len(st.unused) == 1 and "column 'notes'" in st.unused[0].path
    assert "not a manifest column" in st.unused[0].reason


@pytest.mark.parametrize(
    "rows, header, message",
    [
        (
            GOOD + ["P2,EXO_OF,data/b.c3d,,"],
            None,
            "line 7: unknown condition 'EXO_OF' (the conditions are BASELINE, EXO_OFF, EXO_AAN",
        ),
        (
            GOOD + ["P1,EXO_OFF,data/b.c3d,,"],
            None,
            "line 7: duplicate of line 3 (subject P1, condition EXO_OFF, path data/b.c3d)",
        ),
        (
            GOOD + ["P2,EXO_OFF,data/missing.c3d,,"],
            None,
            "line 7: path 'data/missing.c3d' does not exist",
        ),
        (
            GOOD,
            "subject,condition,file,body_mass_kg,impaired_side",
            "missing column(s) path; a manifest needs subject, condition, path",
        ),
        (
            GOOD + ["P2,EXO_OFF,data/b.c3d,71,"],
            None,
            "line 7: body_mass_kg '71' differs from line 5 for subject P2",
        ),
        (
            GOOD + ["P2,EXO_OFF,data/b.c3d,heavy,"],
            None,
            "line 7: body_mass_kg 'heavy' is not a positive number",
        ),
        (
            GOOD + ["P3,EXO_OFF,data/b.c3d,60,"],
            None,
            "subject P3: impaired_side is not given on any row",
        ),
        (
            GOOD + ["P3,EXO_OFF,data/b.c3d,60,up"],
            None,
            "line 7: impaired_side 'up'; expected left or right",
        ),
        (GOOD + [",EXO_OFF,data/b.c3d,60,left"], None, "line 7: empty subject"),
    ],
)
def test_manifest_bad_rows_one_line_each(tmp_path, rows, header, message):
    path = _manifest(tmp_path, rows, header or "subject,condition,path,body_mass_kg,impaired_side")
    with pytest.raises(InputError) as err:
        S.study_from_manifest(path, LAB, "BASELINE")
    text = str(err.value)
    assert "\n" not in text, text
    assert message in text and str(path) in text


# ------------------------------------------------------------------ bad trials, one by one


def _one_trial_subject(
    tmp_path: Path, file: Path, *, side: str = "right", window=None
) -> S.SubjectSpec:
    from gaitsym.biomech.subject import Subject

    trial = S.TrialSpec("BASELINE", file, file.name, window_s=window)
    return S.SubjectSpec(
        tmp_path, Subject(id="P1", body_mass_kg=55.3, impaired_side=side), (trial,)
    )


def _nan_event_c3d(tmp_path: Path) -> Path:
    import ezc3d

    c = ezc3d.c3d(str(need("gaitalytics/treadmill_events.c3d")))
    times = np.array(c["parameters"]["EVENT"]["TIMES"]["value"], dtype=float)
    times[1, 2] = np.nan
    c["parameters"]["EVENT"]["TIMES"]["value"] = times
    out = tmp_path / "nan_events.c3d"
    c.write(str(out))
    return out


def test_bad_trial_damaged_file(tmp_path):
    bad = tmp_path / "damaged.c3d"
    head = need("gaitalytics/treadmill_events.c3d").read_bytes()[:4096]
    bad.write_bytes(head)  # a real header, the rest cut off
    res = S.compute_subject(_one_trial_subject(tmp_path, bad))
    assert len(res.bad) == 1 and res.bad[0].trial == str(bad) and res.bad[0].left_out == "trial"
    assert res.bad[0].reason and res.details == {}


@pytest.mark.slow
def test_nan_in_event_times_is_named_and_the_trial_still_used(tmp_path):
    """The C3D reader ignores the NaN stored events with a warning (docs/biomechanics.md);
    the study names the trial in that warning instead of dropping it silently."""
    nan = _nan_event_c3d(tmp_path)
    res = S.compute_subject(_one_trial_subject(tmp_path, nan))
    assert res.bad == () and res.details
    assert any(str(nan) in w and "NaN" in w for w in res.warnings)


@pytest.mark.slow
def test_bad_trial_no_usable_stride(tmp_path):
    static = need("biomechzoo/HC002D02.c3d")  # a static standing trial: no strides
    res = S.compute_subject(_one_trial_subject(tmp_path, static))
    assert [b.reason.split(" (")[0] for b in res.bad] == ["no usable stride"]


@pytest.mark.slow
def test_bad_condition_no_usable_stride_of_a_side(tmp_path):
    from gaitsym.biomech.trial import analyse_trial

    real = need("gaitalytics/treadmill_events.c3d")
    st = analyse_trial(real).strides
    st = st[st["usable"].astype(bool)]
    left = st[st.side == "left"].iloc[0]
    window = (float(left["start_s"]) - 1e-3, float(left["end_s"]) + 1e-3)
    right = st[st.side == "right"]
    assert not ((right.start_s >= window[0]) & (right.end_s <= window[1])).any()
    res = S.compute_subject(_one_trial_subject(tmp_path, real, side="right", window=window))
    assert [(b.left_out, b.reason) for b in res.bad] == [
        ("condition", "no usable stride of the impaired (right) side in any trial of the condition")
    ]


@pytest.mark.slow
def test_bad_condition_no_kinetics_for_hpi(tmp_path):
    stairs = need("pyCGM/Movement_trial.c3d")  # the left leg has no kinetics-usable stride
    res = S.compute_subject(_one_trial_subject(tmp_path, stairs, side="left"))
    assert [b.left_out for b in res.bad] == ["HPI"]
    assert "no kinetics-usable stride of the impaired (left) side" in res.bad[0].reason
    assert "BASELINE" in res.details  # the other metrics are kept when skipped


# ------------------------------------------------------------------ the three-condition study


def _real_manifest(root: Path, *, drop: tuple[str, str] | None = None) -> Path:
    """Four subjects x three conditions from the shared real C3D files (subjects reuse them)."""
    tread = need("gaitalytics/treadmill_events.c3d")
    child = need("biomechzoo/HC002D06.c3d")
    stairs = need("pyCGM/Movement_trial.c3d")
    design = {
        ("P1", "right", 55.3): (tread, child, stairs),
        ("P2", "left", 30.0): (child, tread, tread),
        ("P3", "right", 70.0): (stairs, tread, child),
        ("P4", "right", 60.0): (tread, stairs, child),
    }
    root.mkdir(parents=True, exist_ok=True)
    rows = ["subject,condition,path,body_mass_kg,impaired_side"]
    for (sid, side, mass), files in design.items():
        first = True
        for cond, f in zip(LAB, files):
            if drop == (sid, cond):
                continue
            rows.append(f"{sid},{cond},{f},{mass if first else ''},{side if first else ''}")
            first = False
    (root / "study.toml").write_text(
        '[conditions]\norder = ["BASELINE", "EXO_OFF", "EXO_AAN"]\nreference = "BASELINE"\n'
        'labels = { BASELINE = "Baseline", EXO_OFF = "Exo, no assistance", '
        'EXO_AAN = "Exo, assist-as-needed" }\n'
    )
    (root / "trials.csv").write_text("\n".join(rows) + "\n")
    return root / "trials.csv"


def _run_stats(capsys, *argv):
    from gaitsym.cli.main import main

    code = main(["stats", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def _check_run(out_dir: Path, n_expected: dict[str, int]):
    doc = json.loads((out_dir / "stats.json").read_text())
    values = pd.read_csv(out_dir / "values.csv")
    # Table I: three rows, declared order and labels (markdown, CSV and LaTeX)
    md = (out_dir / "stats.md").read_text()
    csv_rows = (out_dir / "table1.csv").read_text().splitlines()[1:]
    labels = ["Baseline", "Exo, no assistance", "Exo, assist-as-needed"]
    assert [
        r.rsplit('"', 1)[0].strip('"') if r.startswith('"') else r.split(",")[0] for r in csv_rows
    ] == labels
    tex = [x for x in (out_dir / "table1.tex").read_text().splitlines() if x.endswith(r"\\")][1:]
    assert [x.split(" & ")[0] for x in tex] == labels
    assert [c["name"] for c in doc["conditions"]] == list(LAB) and doc["reference"] == "BASELINE"
    assert {c["name"]: c["n"] for c in doc["conditions"]} == n_expected
    for m in ("SAP_fle", "TAP_ex", "SI_TOA", "HPI"):
        groups = [
            values[(values.metric == m) & (values.condition == c)].value.to_numpy() for c in LAB
        ]
        assert [len(g) for g in groups] == list(n_expected.values())
        kw = next(t for t in doc["tests"] if t["metric"] == m and t["test"] == "kruskal")
        ref = scipy.stats.kruskal(*groups)
        assert kw["statistic"] == pytest.approx(ref.statistic, rel=1e-10)
        assert kw["p"] == pytest.approx(ref.pvalue, rel=1e-10)
    hpi = values[(values.metric == "HPI") & (values.condition == "BASELINE")].value
    np.testing.assert_allclose(hpi, 1.0)
    row = next(t for t in doc["table"] if t["metric"] == "HPI" and t["condition"] == "BASELINE")
    assert row["mean"] == pytest.approx(1.0) and row["sd"] == pytest.approx(0.0)
    return doc, values, md


@pytest.mark.slow
def test_three_condition_manifest_study(tmp_path, capsys):
    manifest = _real_manifest(tmp_path / "lab")
    code, out, err = _run_stats(
        capsys, "--manifest", str(manifest), "--out", str(tmp_path / "out"), "--quiet"
    )
    assert code == 0, err
    rows = [x for x in out.splitlines() if x.startswith("| ") and "Experimental" not in x]
    assert [r.split("|")[1].strip() for r in rows] == [
        "Baseline",
        "Exo, no assistance",
        "Exo, assist-as-needed",
    ]
    assert "| n " not in out  # balanced: no n column
    _check_run(tmp_path / "out", {"BASELINE": 4, "EXO_OFF": 4, "EXO_AAN": 4})


@pytest.mark.slow
def test_three_condition_study_with_a_subject_missing_a_condition(tmp_path, capsys):
    from tests.test_stats import reference_tukey_kramer_ranks

    manifest = _real_manifest(tmp_path / "lab", drop=("P4", "EXO_OFF"))
    code, out, err = _run_stats(
        capsys, "--manifest", str(manifest), "--out", str(tmp_path / "out"), "--quiet"
    )
    assert code == 0, err
    assert "| n " in out and "n = BASELINE 4, EXO_OFF 3, EXO_AAN 4" in out
    doc, values, md = _check_run(tmp_path / "out", {"BASELINE": 4, "EXO_OFF": 3, "EXO_AAN": 4})
    assert "complete subjects only: 3 of 4 have all 3 conditions (P4 left out)" in md
    for m in ("SAP_fle", "SI_ROM"):
        groups = {
            c: list(values[(values.metric == m) & (values.condition == c)].value) for c in LAB
        }
        want = reference_tukey_kramer_ranks(groups)
        got = {
            (p["a"], p["b"]): p["p"]
            for p in doc["posthoc"]
            if p["metric"] == m and p["method"] == "tukey-kramer-ranks"
        }
        assert list(got) == list(want)
        for pair, p in want.items():
            assert got[pair] == pytest.approx(p, abs=1e-7)
    fr = next(t for t in doc["tests"] if t["metric"] == "SAP_fle" and t["test"] == "friedman")
    assert fr["n"] == 3


@pytest.mark.slow
def test_bad_trials_stop_or_are_skipped(tmp_path, capsys):
    manifest = _real_manifest(tmp_path / "lab")
    damaged = tmp_path / "damaged.c3d"  # a real header, the rest cut off (a bad trial)
    damaged.write_bytes(need("gaitalytics/treadmill_events.c3d").read_bytes()[:4096])
    stairs = need("pyCGM/Movement_trial.c3d")
    text = manifest.read_text().replace(f"P1,EXO_AAN,{stairs}", f"P1,EXO_AAN,{damaged}")
    assert str(damaged) in text
    manifest.write_text(text)
    code, out, err = _run_stats(capsys, "--manifest", str(manifest), "--quiet")
    assert code == 2 and out == ""
    assert f"{damaged}: truncated C3D file" in err
    assert "Traceback" not in err and "internal error" not in err
    assert "rerun with --skip-bad-trials" in err
    code, out, err = _run_stats(
        capsys,
        "--manifest",
        str(manifest),
        "--quiet",
        "--skip-bad-trials",
        "--out",
        str(tmp_path / "o"),
    )
    assert code == 3, err
    assert f"skipped (trial): {damaged}: truncated C3D file" in err
    doc = json.loads((tmp_path / "o" / "stats.json").read_text())
    assert [(s["subject"], s["condition"], s["trial"]) for s in doc["skipped"]] == [
        ("P1", "EXO_AAN", str(damaged))
    ]
    assert str(damaged) in (tmp_path / "o" / "stats.md").read_text()
    assert {c["name"]: c["n"] for c in doc["conditions"]}["EXO_AAN"] == 3


def test_undefined_values_are_named_not_dropped_silently():
    from gaitsym.analysis.study.compute import _left_out, values_long
    from gaitsym.analysis.study.layout import BadTrial

    nan = float("nan")
    table = pd.DataFrame(
        [
            {"subject": "P1", "condition": "BASELINE", "tau_hip_nm_per_kg": 0.5, "HPI": 1.0},
            {"subject": "P1", "condition": "EXO_AAN", "tau_hip_nm_per_kg": nan, "HPI": nan},
            {"subject": "P2", "condition": "EXO_AAN", "tau_hip_nm_per_kg": 0.4, "HPI": nan},
        ]
    )
    for m in ("SAP_fle", "TAP_fle", "SAP_ex", "TAP_ex", "SI_ROM", "SI_TOA"):
        table[m] = 1.0
    table.loc[2, "SI_TOA"] = nan
    bad = (BadTrial("P1", "EXO_AAN", "", "no kinetics-usable stride", "HPI"),)
    lines = _left_out(table, "BASELINE", bad)
    assert lines[0].startswith("subject P2 has no BASELINE (reference) condition")
    assert "subject P1, condition EXO_AAN: HPI left out (no kinetics-usable stride" in lines[1]
    assert "subject P2, condition EXO_AAN: SI_TOA is undefined" in lines[2]
    assert len(lines) == 3
    v = values_long(table)
    assert len(v) == 3 * 7 - 3 and np.isfinite(v["value"]).all()
