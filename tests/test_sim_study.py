"""gaitsym simulate: the study folder layout, determinism, refusals, interrupted runs."""

from __future__ import annotations

import hashlib
import json
import os
import tomllib

import pytest

from gaitsym.biomech.c3d import read_c3d
from gaitsym.biomech.subject import load_subject
from gaitsym.cli.main import main
from gaitsym.errors import InputError
from gaitsym.sim import study as study_mod
from gaitsym.sim.study import StudyOptions, parse_log_spec, simulate_study

pytestmark = pytest.mark.slow  # end to end: simulated sessions and studies

ARGS = ["simulate", "--subjects", "1", "--seed", "5", "--trial-cycles", "3", "--quiet"]


def digests(root):
    out = {}
    for dirpath, _, files in os.walk(root):
        for f in files:
            p = os.path.join(dirpath, f)
            out[os.path.relpath(p, root)] = hashlib.sha256(open(p, "rb").read()).hexdigest()
    return out


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("study") / "cohort"
    assert main(ARGS + ["--out", str(out)]) == 0
    return out


def test_layout_is_the_documented_one(study_dir):
    study = tomllib.loads((study_dir / "study.toml").read_text())
    assert study["simulated"] is True and study["subjects"] == ["SIM01"]
    subj = study_dir / "SIM01"
    s = load_subject(subj / "subject.toml")
    assert (
        s.body_mass_kg > 40 and s.left.leg_length_mm > 700 and s.impaired_side in ("left", "right")
    )
    assert (subj / "sessions" / "S1.mcap").is_file() and (subj / "sessions" / "S2.mcap").is_file()
    counts = {
        c: len(list((subj / "trials" / c).glob("*.c3d")))
        for c in ("NORMAL", "IMPAIRED", "ASSISTED_PREDEFINED", "ASSISTED_OPTIMAL")
    }
    assert counts == {"NORMAL": 5, "IMPAIRED": 5, "ASSISTED_PREDEFINED": 5, "ASSISTED_OPTIMAL": 3}
    protocol = json.loads((subj / "protocol.json").read_text())
    assert {t["file"] for t in protocol["trials"]} == {
        str(p.relative_to(subj)) for p in (subj / "trials").rglob("*.c3d")
    }
    trial = read_c3d(subj / protocol["trials"][0]["file"])
    assert trial.point_rate_hz == 120 and trial.analog_rate_hz == 1200 and len(trial.plates) == 2
    assert trial.subject["Bodymass"] == pytest.approx(s.body_mass_kg)
    assert not list(study_dir.glob(".*"))  # no temporary folder left


def test_same_arguments_give_byte_identical_files_and_force_replaces(study_dir, capsys):
    before = digests(study_dir)
    assert main(ARGS + ["--out", str(study_dir)]) == 2  # not empty
    assert "not empty" in capsys.readouterr().err
    assert main(ARGS + ["--out", str(study_dir), "--force"]) == 0
    assert digests(study_dir) == before


@pytest.mark.parametrize(
    "extra, message, flag",
    [
        (
            ["--subjects", "0", "--seed", "1"],
            "subjects = 0: expected an integer from 1 to 99",
            "--subjects",
        ),
        (["--subjects", "2", "--seed", "-3"], "seed = -3: expected an integer >= 0", "--seed"),
        (
            ["--subjects", "1", "--seed", "1", "--trial-cycles", "25"],
            "trial_cycles = 25:",
            "--trial-cycles",
        ),
    ],
)
def test_nonsensical_parameters_are_one_line_errors(tmp_path, capsys, extra, message, flag):
    assert main(["simulate", "--out", str(tmp_path / "x"), "--quiet"] + extra) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
    assert err.endswith(f"(option {flag})")  # the CLI names the flag of the parameter


def test_unknown_option_is_refused(tmp_path, capsys):
    argv = ["simulate", "--subjects", "1", "--seed", "1", "--out", str(tmp_path), "--speed", "2"]
    assert main(argv) == 2
    assert "unrecognized arguments: --speed 2" in capsys.readouterr().err


def test_a_file_as_output_folder_is_refused(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["simulate", "--subjects", "1", "--seed", "1", "--out", str(f), "--quiet"]) == 2
    assert "not a folder" in capsys.readouterr().err


def test_an_interrupted_run_leaves_nothing_that_looks_complete(tmp_path, monkeypatch):
    calls = []
    real = study_mod.run_session

    def failing(subject, session, path, *a, **k):
        calls.append(session)
        if session == 2:
            raise KeyboardInterrupt
        return real(subject, session, path, *a, **k)

    monkeypatch.setattr(study_mod, "run_session", failing)
    out = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):
        simulate_study(out, StudyOptions(subjects=1, seed=2, trial_cycles=2))
    assert calls == [1, 2]
    assert list(out.iterdir()) == []  # no subject folder, no study.toml, no temporary folder


def test_options_validate_themselves():
    with pytest.raises(InputError, match="logs = "):
        StudyOptions(subjects=1, seed=1, logs="some")


@pytest.mark.parametrize(
    "logs, message",
    [
        ("SIM03", "SUBJECT:SESSION"),
        ("SIM01:S3", "sessions S1, S2"),
        ("SIM04:S2", "subject 'SIM04' is not in a study of 3 subject"),
        ("SIM01:S1,,SIM02:S2", "SUBJECT:SESSION"),
    ],
)
def test_a_log_list_names_known_subjects_and_sessions(logs, message):
    with pytest.raises(InputError, match=message):
        StudyOptions(subjects=3, seed=1, logs=logs)


def test_log_choices_name_subjects_and_sessions():
    assert parse_log_spec("all", 2) == {"SIM01": (1, 2), "SIM02": (1, 2)}
    assert parse_log_spec("first-s1", 2) == {"SIM01": (1,)}
    assert parse_log_spec("none", 2) == {}
    assert parse_log_spec("SIM02:S2, SIM01:S1,SIM02:S1", 3) == {"SIM01": (1,), "SIM02": (1, 2)}


def test_a_controller_change_reaches_every_subject_is_recorded_and_reproduces(tmp_path, capsys):
    """--set changes the controller of the study: the protocol follows the changed episode
    length, the log carries the changed configuration (and replays with it), controller.toml
    records it, and --config controller.toml reproduces the study byte for byte."""
    from gaitsym.control.config import from_toml
    from gaitsym.logs import LogReader
    from gaitsym.replay import replay_log

    args = [
        "simulate",
        "--subjects",
        "1",
        "--seed",
        "5",
        "--trial-cycles",
        "3",
        "--logs",
        "first-s1",
        "--quiet",
    ]
    first = tmp_path / "short"
    assert main(args + ["--set", "hil.cycles_per_episode=10", "--out", str(first)]) == 0
    printed = capsys.readouterr().out
    hil_cycles = int(printed.split("HIL optimisation ")[1].split()[0])
    study = tomllib.loads((first / "study.toml").read_text())
    recorded = from_toml((first / study["controller"]).read_text())
    assert recorded.hil.cycles_per_episode == 10
    protocol = json.loads((first / "SIM01" / "protocol.json").read_text())
    s2_2_3 = [e for e in protocol["episodes"] if e["protocol_phase"] in ("S2-2", "S2-3")]
    assert hil_cycles == protocol["hil"]["cycles_s2_2_s2_3"] == 10 * len(s2_2_3)
    assert f"optimum K_theta {protocol['hil']['optimum_k_theta']:.3f} N m/deg" in printed
    # an episode is 10 of the subject's strides (1.0-1.3 s each), not the default 20
    normal = [
        (e["end_ns"] - e["start_ns"]) * 1e-9
        for e in protocol["episodes"]
        if e["condition"] == "NORMAL"
    ]
    assert len(normal) == 5 and all(9.0 < d < 14.0 for d in normal)
    log = first / "SIM01" / "sessions" / "S1.mcap"
    with LogReader(log) as reader:
        logged = from_toml(reader.read_session_info()["controller_config_toml"])
    side = tomllib.loads((first / "SIM01" / "subject.toml").read_text())["impaired_side"]
    assert logged.hil.cycles_per_episode == 10 and logged.impaired_side == side
    assert replay_log(log).verdict == "match"
    again = tmp_path / "again"
    assert main(args + ["--config", str(first / study["controller"]), "--out", str(again)]) == 0
    assert digests(again) == digests(first)


@pytest.mark.parametrize("key", ["impaired_side=right", "mode=fixed", "hil.seed=3"])
def test_settings_the_simulator_owns_are_refused(tmp_path, capsys, key):
    out = tmp_path / "x"
    assert (
        main(
            [
                "simulate",
                "--subjects",
                "1",
                "--seed",
                "1",
                "--set",
                key,
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip()
    assert (
        key.split("=")[0] in err and "not a setting of a simulated study" in err and "\n" not in err
    )
    assert not out.exists()


def test_a_config_file_with_per_subject_settings_is_used_without_them(tmp_path):
    from gaitsym.sim.study import load_study_controller

    f = tmp_path / "c.toml"
    f.write_text('mode = "fixed"\nimpaired_side = "right"\n[oscillator]\npsi = 12.0\n')
    config, ignored = load_study_controller(f, ["sync.k_phi=8"])
    assert config.oscillator.psi == 12.0 and config.sync.k_phi == 8.0
    assert ignored == ["impaired_side", "mode"]
    with pytest.raises(InputError, match="trial_cycles = 15"):
        StudyOptions(
            subjects=1,
            seed=1,
            trial_cycles=15,
            controller=load_study_controller(None, ["hil.cycles_per_episode=12"])[0],
        )


FAST = ["--trial-cycles", "3", "--quiet"]
FAST += ["--set", "hil.cycles_per_episode=5", "--set", "hil.eval_cycles=3"]


def test_subjects_as_tasks_give_the_same_bytes_for_any_number_of_workers(tmp_path, capsys):
    """Three subjects in this process and in two worker processes: byte-identical folders
    (every log, C3D, subject and protocol file, study.toml)."""
    folders = {}
    for jobs in ("1", "2"):
        out = tmp_path / f"jobs{jobs}"
        argv = ["simulate", "--subjects", "3", "--seed", "11", "--logs", "first", "--out"]
        assert main(argv + [str(out), "--jobs", jobs] + FAST) == 0
        folders[jobs] = digests(out)
    capsys.readouterr()
    assert folders["1"] == folders["2"]
    tops = {p.split(os.sep)[0] for p in folders["1"]}
    assert tops == {"SIM01", "SIM02", "SIM03", "study.toml", "controller.toml"}
    assert "SIM01/sessions/S2.mcap" in folders["1"] and "SIM02/sessions/S1.mcap" not in folders["1"]


def test_a_log_list_keeps_exactly_those_logs_and_study_toml_records_it(tmp_path, capsys):
    """--logs SIM02:S2: only that log is kept (listed in SIM02's protocol.json, the others
    null), study.toml records the list, and the other files are those of --logs none."""
    folders = {}
    for logs in ("SIM02:S2", "none"):
        out = tmp_path / logs.replace(":", "_")
        argv = ["simulate", "--subjects", "2", "--seed", "11", "--logs", logs, "--out", str(out)]
        assert main(argv + FAST + ["--json"]) == 0
        folders[logs] = digests(out)
        printed = capsys.readouterr().out
    # --json: one summary per subject, as its protocol.json records the optimisation
    doc = json.loads(printed)
    assert doc["out"] == str(tmp_path / "none") and [s["subject"] for s in doc["subjects"]] == [
        "SIM01",
        "SIM02",
    ]
    for summary in doc["subjects"]:
        hil = json.loads((tmp_path / "none" / summary["subject"] / "protocol.json").read_text())
        assert (summary["k_theta"], summary["k_varphi"]) == (
            hil["hil"]["optimum_k_theta"],
            hil["hil"]["optimum_k_varphi"],
        )
    kept = tmp_path / "SIM02_S2"
    assert [p for p in folders["SIM02:S2"] if p.endswith(".mcap")] == [
        os.path.join("SIM02", "sessions", "S2.mcap")
    ]
    assert tomllib.loads((kept / "study.toml").read_text())["logs"] == "SIM02:S2"
    sessions = json.loads((kept / "SIM02" / "protocol.json").read_text())["sessions"]
    assert (sessions["S1"]["log"], sessions["S2"]["log"]) == (None, "sessions/S2.mcap")
    same = {p for p in folders["none"] if not p.endswith(("protocol.json", "study.toml"))}
    assert {p: folders["none"][p] for p in same} == {p: folders["SIM02:S2"][p] for p in same}
    assert (
        folders["none"]["SIM01/protocol.json".replace("/", os.sep)]
        == folders["SIM02:S2"]["SIM01/protocol.json".replace("/", os.sep)]
    )


def test_a_failed_subject_is_named_the_others_are_written_and_no_study_toml(
    tmp_path, monkeypatch, capsys
):
    real = study_mod.run_session

    def failing(subject, session, path, *a, **k):
        if subject.subject_id == "SIM01":
            raise RuntimeError("the plant diverged")
        return real(subject, session, path, *a, **k)

    monkeypatch.setattr(study_mod, "run_session", failing)
    out = tmp_path / "partial"
    argv = ["simulate", "--subjects", "2", "--seed", "3", "--logs", "none", "--out", str(out)]
    assert main(argv + FAST) == 1
    err = capsys.readouterr().err.strip()
    assert "1 of 2 subjects failed (SIM01: internal error: RuntimeError: the plant diverged" in err
    assert "\n" not in err
    assert sorted(p.name for p in out.iterdir()) == ["SIM02"]  # no study.toml, no temp folder
