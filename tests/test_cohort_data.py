"""The shipped data/cohort: within its size budget, and its session-2 log replays bit for bit
with the Bayesian optimisation's optimum the simulator recorded (data/README.md)."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pytest

from gaitsym.sim.study import parse_log_spec

DATA = Path(__file__).resolve().parents[1] / "data"
COHORT = DATA / "cohort"
MAX_DATA_BYTES = 48 * 2**20
"""data/ stays within 48 MiB (issue 16): the C3D trials and one subject's session-2 log."""


def _cohort() -> Path:
    if not (COHORT / "study.toml").exists():
        pytest.skip(f"data/cohort absent ({COHORT}); create it with gaitsym simulate")
    return COHORT


def _shipped_logs(cohort: Path) -> dict[str, tuple[int, ...]]:
    """subject -> sessions whose log protocol.json lists (and the folder holds)."""
    out = {}
    for protocol in sorted(cohort.glob("*/protocol.json")):
        sessions = json.loads(protocol.read_text())["sessions"]
        kept = tuple(
            int(key[1:])
            for key, entry in sorted(sessions.items())
            if entry["log"] is not None and (protocol.parent / entry["log"]).is_file()
        )
        if kept:
            out[protocol.parent.name] = kept
    return out


def test_data_stays_within_its_budget():
    total = sum(p.stat().st_size for p in DATA.rglob("*") if p.is_file())
    assert total <= MAX_DATA_BYTES, f"data/ holds {total / 2**20:.1f} MiB (budget 48 MiB)"


def test_the_shipped_logs_are_the_ones_study_toml_names():
    """study.toml's ``logs`` says which logs a re-run of gaitsym simulate keeps: exactly the
    shipped ones, among them a session-2 log (the HIL optimisation)."""
    cohort = _cohort()
    study = tomllib.loads((cohort / "study.toml").read_text())
    assert _shipped_logs(cohort) == parse_log_spec(study["logs"], len(study["subjects"]))
    assert any(2 in sessions for sessions in _shipped_logs(cohort).values())
    on_disk = {p.relative_to(cohort).as_posix() for p in cohort.glob("*/sessions/*.mcap")}
    listed = {
        f"{subject}/sessions/S{s}.mcap"
        for subject, sessions in _shipped_logs(cohort).items()
        for s in sessions
    }
    assert on_disk == listed


@pytest.mark.slow
def test_the_shipped_session_2_log_replays_match_with_the_recorded_optimum():
    """The replayed BO trace stops where the simulator's own HIL history (protocol.json,
    written while the log was recorded) says it did, and the replay matches bit for bit."""
    from gaitsym.replay import replay_log

    cohort = _cohort()
    subject = next(s for s, sessions in _shipped_logs(cohort).items() if 2 in sessions)
    protocol = json.loads((cohort / subject / "protocol.json").read_text())
    result = replay_log(cohort / subject / protocol["sessions"]["S2"]["log"])
    assert result.verdict == "match" and result.first_divergence is None
    assert result.ticks == protocol["sessions"]["S2"]["ticks"]
    opt = result.optimization
    assert opt is not None and opt.converged
    assert opt.gait_cycles == protocol["hil"]["cycles_s2_2_s2_3"]
    assert (opt.k_theta, opt.k_varphi) == (
        protocol["hil"]["optimum_k_theta"],
        protocol["hil"]["optimum_k_varphi"],
    )
    hil_episodes = {e["hil_episode"] for e in protocol["episodes"] if e["hil_episode"] >= 0}
    assert len(result.episodes) == len(hil_episodes)


@pytest.mark.slow
def test_a_shipped_subject_is_what_gaitsym_simulate_makes_today():
    """data/README.md says study.toml's arguments regenerate the folder byte for byte: one
    subject without a log (SIM04, the quickest: 160 cycles of optimisation) is simulated
    again with them and must equal the shipped folder file for file. This catches a change to
    the simulator, the controller, the C3D writer or the protocol record that data/cohort was
    not regenerated for (the whole folder: `gaitsym simulate` with study.toml's arguments)."""
    from gaitsym.sim.study import StudyOptions, draw_subjects, simulate_subject

    cohort = _cohort()
    study = tomllib.loads((cohort / "study.toml").read_text())
    assert "controller" not in study  # the default controller (else: load_study_controller)
    options = StudyOptions(
        subjects=len(study["subjects"]),
        seed=study["seed"],
        trial_cycles=study["trial_cycles"],
        logs=study["logs"],
    )
    subject = next(
        s for s in draw_subjects(options.subjects, options.seed) if s.subject_id == "SIM04"
    )
    assert "SIM04" not in _shipped_logs(cohort)  # no log: the cheap subject to re-simulate
    made = dict(simulate_subject((subject, options, ())).files)
    folder = cohort / "SIM04"
    shipped = {p.relative_to(folder).as_posix(): p for p in folder.rglob("*") if p.is_file()}
    assert sorted(made) == sorted(shipped)
    differ = [name for name, path in sorted(shipped.items()) if path.read_bytes() != made[name]]
    assert not differ, (
        f"{len(differ)} file(s) of data/cohort/SIM04 differ from a fresh simulation (first: "
        f"{differ[0]}): regenerate data/cohort with the command in data/README.md"
    )
