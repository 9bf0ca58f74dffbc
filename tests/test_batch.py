"""gaitsym batch replay and gaitsym sweep: inputs, grids, one row per item that agrees with a
single `gaitsym replay`, faults as rows, exit codes, byte-identical results for any number of
workers, resuming a killed run."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from gaitsym.batch import find_inputs, parse_grid
from gaitsym.cli.main import main
from gaitsym.errors import InputError


# ---------------------------------------------------------------------- inputs and grids
def _touch(path: Path, data: bytes = b"x") -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    return path


def test_folders_are_searched_for_logs_csv_and_rosbag2_folders(tmp_path):
    _touch(tmp_path / "a" / "s1.mcap")
    _touch(tmp_path / "a" / "deep" / "s2.MCAP")
    _touch(tmp_path / "a" / "other.csv")
    _touch(tmp_path / "a" / "notes.txt")  # not a log: not searched for
    _touch(tmp_path / "a" / ".hidden.mcap")
    _touch(tmp_path / "a" / "bag" / "metadata.yaml")
    _touch(tmp_path / "a" / "bag" / "bag_0.mcap")  # inside the bag: the bag is the input
    _touch(tmp_path / "a" / "out" / "x.csv")  # the batch's own output folder
    found = find_inputs([tmp_path / "a"], exclude=tmp_path / "a" / "out")
    rel = [os.path.relpath(p, tmp_path / "a") for p in found]
    assert rel == ["bag", "deep/s2.MCAP", "other.csv", "s1.mcap"]


def test_files_globs_and_duplicates(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _touch(Path("logs/s1.mcap"))
    _touch(Path("logs/s2.mcap"))
    _touch(Path("logs/readme.txt"))
    # a file named explicitly is an input whatever it is (it becomes a failed row if it is
    # not a log); the same file twice is one input; relative paths stay relative
    found = find_inputs(["logs/*.mcap", "logs/readme.txt", "logs/s1.mcap", "./logs/s2.mcap"])
    assert found == ["logs/readme.txt", "logs/s1.mcap", "logs/s2.mcap"]
    assert find_inputs(["**/s2.mcap"]) == ["logs/s2.mcap"]


@pytest.mark.parametrize(
    "arg, message",
    [("missing.mcap", "no such file or folder"), ("*.nothing", "matches no file")],
)
def test_inputs_that_do_not_exist_are_one_line_errors(tmp_path, monkeypatch, arg, message):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InputError, match=message):
        find_inputs([arg])


def test_an_empty_folder_is_an_error(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="no .mcap or .csv file"):
        find_inputs([tmp_path / "empty"])


def test_grid_values_lists_and_linspace():
    psi, n, side = parse_grid(
        ["oscillator.psi=10,20", "asymmetry.n_strides=2:6:3", "impaired_side=left,right"]
    )
    assert psi.key == "oscillator.psi" and psi.texts == ("10", "20") and psi.kind == "int"
    assert n.texts == ("2", "4", "6") and n.kind == "int"
    assert side.values == ("left", "right") and side.kind == "str"
    (lin,) = parse_grid(["oscillator.psi=10:20:7"])
    assert lin.kind == "float"
    assert np.array_equal(np.array(lin.values), np.linspace(10, 20, 7))  # as numpy spaces them
    assert [float(t) for t in lin.texts] == list(np.linspace(10, 20, 7))  # texts round-trip
    (m,) = parse_grid({"oscillator.psi": [12.5, 15]})
    assert m.texts == ("12.5", "15") and m.kind == "float"


@pytest.mark.parametrize(
    "specs, message",
    [
        (["oscillator.psi"], "expected KEY=V1,V2"),
        (["oscillator.psi=10,,20"], "an empty value"),
        (["oscillator.psi=1:2"], "start:stop:num"),
        (["oscillator.psi=1:2:0"], "num = '0'"),
        (["oscillator.psi=a:2:3"], "is not a number"),
        (["oscillator.psi=10,10"], "given twice"),
        (["oscillator.psi=10", "oscillator.psi=20"], "given twice"),
        ([], "at least one grid axis"),
    ],
)
def test_bad_grids_are_one_line_errors(specs, message):
    with pytest.raises(InputError, match=message):
        parse_grid(specs)


def test_bad_options_are_refused_before_anything_runs(tmp_path, capsys):
    log = _touch(tmp_path / "x.mcap", b"not read: the options are checked first")
    out = tmp_path / "out"
    assert main(["batch", "replay", str(log), "--out", str(out), "--set", "nope.key=1"]) == 2
    assert "not a configuration section" in capsys.readouterr().err
    argv = ["sweep", str(log), "--out", str(out), "--grid", "oscillator.psi=-1,10"]
    assert main(argv + ["--json"]) == 2
    err = json.loads(capsys.readouterr().out)["error"]
    assert err["exit_code"] == 2 and "psi" in err["message"]
    assert not out.exists()


def test_the_progress_bar_counts_items(monkeypatch, capsys):
    from gaitsym.cli._progress import ItemProgress
    from gaitsym.execution import Counts

    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    bar = ItemProgress("gaitsym batch replay")
    bar(Counts(16, 5, 1, 2))
    bar.close()
    assert "6/16: 5 done, 1 failed, 2 running" in capsys.readouterr().err
    monkeypatch.setattr(sys.stderr, "isatty", lambda: False)
    quiet = ItemProgress("gaitsym batch replay")
    quiet(Counts(16, 5, 1, 2))
    assert capsys.readouterr().err == ""


# ---------------------------------------------------------------------- real replays
@pytest.fixture
def logs(batch_logs):
    return batch_logs


def _replay_json(capsys, *argv: str) -> dict:
    main(["replay", *argv, "--json", "--quiet"])
    return json.loads(capsys.readouterr().out)


def _expected_row(j: dict) -> dict:
    """The documented row columns of a single replay's JSON (docs/scale-out.md)."""
    d, opt, asym = j["first_divergence"], j["optimization"], j["asymmetry"]
    return {
        "verdict": j["verdict"],
        "counterfactual": j["counterfactual"],
        "ticks": j["ticks"],
        "duration_s": j["duration_s"],
        "gap_ticks": j["gap_ticks"],
        "first_divergence_tick": None if d is None else d["tick"],
        "first_divergence_field": None if d is None else d["field"],
        "stride_frequency_left_hz": j["stride_frequency_hz"]["left"],
        "stride_frequency_right_hz": j["stride_frequency_hz"]["right"],
        "bo_episodes": len(j["episodes"]),
        "bo_converged": None if opt is None else opt["converged"],
        "bo_k_theta": None if opt is None else opt["k_theta"],
        "asymmetry_gait_cycles": asym["gait_cycles"],
        "mean_abs_e_theta_fle_deg": asym["mean_abs_e_theta_fle_deg"],
        "mean_abs_e_varphi_fle": asym["mean_abs_e_varphi_fle"],
        "mean_abs_e_theta_ex_deg": asym["mean_abs_e_theta_ex_deg"],
        "mean_abs_e_varphi_ex": asym["mean_abs_e_varphi_ex"],
    }


@pytest.mark.slow
def test_batch_replay_rows_faults_exit_code_and_jobs_invariance(logs, tmp_path, capsys):
    one, two = tmp_path / "one", tmp_path / "two"
    argv = ["batch", "replay", str(logs), "--quiet", "--impaired-side", "right"]
    assert main(argv + ["--out", str(one), "--json"]) == 1  # one input failed
    printed = json.loads(capsys.readouterr().out)
    assert set(printed) >= {"items", "done", "failed", "skipped", "results"}
    assert (printed["items"], printed["done"], printed["failed"], printed["skipped"]) == (
        6,
        5,
        1,
        0,
    )
    assert main(argv + ["--out", str(two), "--jobs", "2", "--timings"]) == 1
    capsys.readouterr()
    assert (one / "results.parquet").read_bytes() == (two / "results.parquet").read_bytes()
    assert (one / "batch.json").read_bytes() == (two / "batch.json").read_bytes()
    assert len(pd.read_csv(two / "timings.csv")) == 6  # timings only in their own file

    rows = pd.read_parquet(one / "results.parquet").set_index("input")
    by_name = {Path(p).name: r for p, r in rows.iterrows()}
    assert list(rows.index) == sorted(rows.index)
    assert by_name["notes.mcap"]["status"] == "failed"
    assert "not an MCAP file" in by_name["notes.mcap"]["error"]
    assert pd.isna(by_name["notes.mcap"]["ticks"])
    cut = by_name["s0_cut.mcap"]
    assert cut["status"] == "damaged" and "recovered" in cut["error"] and cut["ticks"] > 0
    assert by_name["other_system.csv"]["verdict"] == "open-loop"
    # each ok row says what a single `gaitsym replay` of that input says
    for name in ("s1.mcap", "other_system.csv", "s0_cut.mcap"):
        j = _replay_json(capsys, str(logs / name), "--impaired-side", "right")
        row = by_name[name]
        for col, want in _expected_row(j).items():
            got = row[col]
            assert (pd.isna(got) and want is None) or got == want, (name, col, got, want)
    assert by_name["s1.mcap"]["status"] == "ok" and by_name["s1.mcap"]["impaired_side"] == "right"

    # existing results: refused without --resume or --force; --force replaces them
    assert main(argv + ["--out", str(one)]) == 2
    assert "pass --resume to complete it or --force" in capsys.readouterr().err
    good = [str(logs / "s1.mcap"), str(logs / "s2.mcap")]
    assert main(["batch", "replay", *good, "--out", str(one), "--force", "--quiet"]) == 0
    assert len(pd.read_parquet(one / "results.parquet")) == 2
    capsys.readouterr()


@pytest.mark.slow
def test_a_sweep_is_one_row_per_log_and_combination_each_a_single_replay(logs, tmp_path, capsys):
    two_logs = [str(logs / "s1.mcap"), str(logs / "s2.mcap")]
    out = tmp_path / "sweep"
    grid = ["--grid", "oscillator.form=paper,robust", "--grid", "asymmetry.n_strides=2,4"]
    assert main(["sweep", *two_logs, *grid, "--out", str(out), "--jobs", "2", "--quiet"]) == 0
    capsys.readouterr()
    rows = pd.read_parquet(out / "results.parquet")
    assert len(rows) == 8
    assert list(rows.columns[:3]) == ["input", "oscillator.form", "asymmetry.n_strides"]
    assert rows[["input", "oscillator.form", "asymmetry.n_strides"]].values.tolist() == [
        [log, form, n] for log in sorted(two_logs) for form in ("paper", "robust") for n in (2, 4)
    ]
    assert rows["counterfactual"].all() and (rows["status"] == "ok").all()
    for _, row in rows.iterrows():
        j = _replay_json(
            capsys,
            row["input"],
            "--set",
            f"oscillator.form={row['oscillator.form']}",
            "--set",
            f"asymmetry.n_strides={row['asymmetry.n_strides']}",
        )
        for col, want in _expected_row(j).items():
            got = row[col]
            assert (pd.isna(got) and want is None) or got == want, (row["input"], col)
    # the grid changed the estimation: the four combinations of a log differ
    assert rows.groupby("input")["mean_abs_e_varphi_fle"].nunique().min() == 4


@pytest.mark.slow
def test_resume_after_a_killed_run_completes_only_the_missing_items(logs, tmp_path, capsys):
    inputs = tmp_path / "inputs"
    inputs.mkdir()
    for i in range(8):
        shutil.copy(logs / f"s{i % 3}.mcap", inputs / f"run{i}.mcap")
    complete = tmp_path / "complete"
    assert main(["batch", "replay", str(inputs), "--out", str(complete), "--quiet"]) == 0
    capsys.readouterr()

    killed = tmp_path / "killed"
    cmd = [sys.executable, "-m", "gaitsym.cli.main", "batch", "replay", str(inputs)]
    proc = subprocess.Popen(
        cmd + ["--out", str(killed), "--quiet"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    journal = killed / "results.journal.jsonl"
    deadline = time.monotonic() + 300
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if journal.exists() and len(journal.read_text().splitlines()) >= 3:
                os.killpg(proc.pid, signal.SIGKILL)  # as a scheduler or power cut would
                break
            time.sleep(0.02)
    finally:
        proc.wait()
    assert proc.returncode == -signal.SIGKILL, "the run finished before it could be killed"
    # every finished item is in the journal (results.parquet is rewritten every 25 items)
    rows_at_kill = len(journal.read_text().splitlines())
    assert 3 <= rows_at_kill < 8
    assert json.loads((killed / "batch.json").read_text())["complete"] is False
    assert main(["batch", "replay", str(inputs), "--out", str(killed), "--quiet"]) == 2
    assert "pass --resume" in capsys.readouterr().err  # an unfinished run is not overwritten

    argv = ["batch", "replay", str(inputs), "--out", str(killed), "--quiet", "--resume"]
    assert main(argv + ["--json", "--timings"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["skipped"] == rows_at_kill and printed["done"] == 8 - rows_at_kill
    assert len(pd.read_csv(killed / "timings.csv")) == 8 - rows_at_kill  # only those ran
    assert (killed / "results.parquet").read_bytes() == (complete / "results.parquet").read_bytes()
    assert json.loads((killed / "batch.json").read_text())["complete"] is True
    assert not journal.exists()
    # resuming a complete run runs nothing; resuming with other options is refused
    assert main(argv + ["--json"]) == 0
    assert json.loads(capsys.readouterr().out)["skipped"] == 8
    assert main(argv + ["--set", "oscillator.psi=12"]) == 2
    assert "other options (overrides differ)" in capsys.readouterr().err
