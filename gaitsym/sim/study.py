"""Write a simulated study: one folder per subject in the layout of docs/study-layout.md.

Each subject folder is assembled under ``DIR/.<id>.partial`` and renamed into place when
every file in it is complete; ``study.toml`` is written last. An interrupted run therefore
leaves no subject folder and no study.toml that look complete.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from gaitsym._version import __version__
from gaitsym.analysis.study.layout import (
    PROTOCOL_FILE,
    SESSION_KEY,
    SESSIONS_DIR,
    STUDY_FILE,
    SUBJECT_FILE,
    TRIALS_DIR,
)
from gaitsym.control.config import config_to_dict, parse_override
from gaitsym.control.controller import ControllerConfig
from gaitsym.errors import InputError
from gaitsym.execution import Counts, TasksFailed, run_tasks
from gaitsym.fileio import write_folder_atomic, write_text_atomic
from gaitsym.sim.mocap import POINT_RATE_HZ, MocapNoise, simulate_capture, write_c3d
from gaitsym.sim.protocol import (
    PROTOCOL_KEYS,
    SessionResult,
    controller_config,
    run_session,
)
from gaitsym.sim.subject import SubjectParams, draw_subjects
from gaitsym.vocabulary import CONDITIONS

SIMULATION_FILE = "simulation.toml"
"""In each simulated subject folder: the generator and the subject model's parameters."""
CONTROLLER_FILE = "controller.toml"
"""The controller settings of a study simulated with a changed controller (``--set``/``--config``)."""
LOG_CHOICES = ("all", "first", "first-s1", "none")
MAX_SUBJECTS = 999
"""The largest simulated study (subject ids SIM01 ... SIM999; a subject's draw depends only on
the seed and its index, so a larger study begins with the subjects of a smaller one)."""
TRIAL_MARGIN_S = 0.3
"""Capture this much before and after the trial's gait cycles (complete strides at both ends)."""


@dataclass(frozen=True)
class StudyOptions:
    subjects: int
    seed: int
    trial_cycles: int = 10
    """Gait cycles per C3D trial: the last ``trial_cycles`` of each episode of a condition
    (10 = the controller's evaluation window of an episode)."""
    logs: str = "all"
    """Which session logs to keep: "all", "first" (the first subject's), "first-s1" (the first
    subject's session 1 only) or "none". The trials are written either way."""
    controller: ControllerConfig | None = None
    """The controller every subject walks with (default: the defaults). Its impaired side, mode
    and HIL seed are replaced per subject (``gaitsym.sim.protocol.PROTOCOL_KEYS``)."""

    def __post_init__(self) -> None:
        if not (isinstance(self.subjects, int) and 1 <= self.subjects <= MAX_SUBJECTS):
            raise InputError(
                f"subjects = {self.subjects}: expected an integer from 1 to {MAX_SUBJECTS}",
                option="subjects",
            )
        if not (isinstance(self.seed, int) and 0 <= self.seed < 2**63):
            raise InputError(f"seed = {self.seed}: expected an integer >= 0", option="seed")
        per_episode = (self.controller or ControllerConfig()).hil.cycles_per_episode
        if not (isinstance(self.trial_cycles, int) and 1 <= self.trial_cycles <= per_episode):
            raise InputError(
                f"trial_cycles = {self.trial_cycles}: expected an integer from 1 to {per_episode} "
                f"(an episode has {per_episode} gait cycles)",
                option="trial_cycles",
            )
        if self.logs not in LOG_CHOICES:
            raise InputError(
                f"logs = {self.logs!r}: expected one of {', '.join(LOG_CHOICES)}", option="logs"
            )


def check_output_folder(out: Path, force: bool) -> None:
    """Refuse a non-empty or non-writable output folder (unless ``force``)."""
    if out.exists() and not out.is_dir():
        raise InputError(
            f"{out}: exists and is not a folder; choose another output folder", option="out"
        )
    if out.is_dir() and any(out.iterdir()) and not force:
        raise InputError(
            f"{out}: folder is not empty; choose an empty folder or force the replacement of "
            "the study in it",
            option="force",
        )
    parent = out if out.is_dir() else out.parent
    while not parent.exists():
        parent = parent.parent
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(
            f"{out}: cannot write there (permission denied); choose another output folder",
            option="out",
        )


def _clear_previous(out: Path) -> None:
    """With --force: remove a previous study's files (study.toml first, then its folders)."""
    study = out / STUDY_FILE
    if study.exists():
        study.unlink()
    if (out / CONTROLLER_FILE).exists():
        (out / CONTROLLER_FILE).unlink()
    for p in sorted(out.iterdir()):
        if p.is_dir() and (
            p.name.startswith(".SIM") or (p.name.startswith("SIM") and (p / SUBJECT_FILE).exists())
        ):
            shutil.rmtree(p)


def subject_toml(subject: SubjectParams) -> dict[str, object]:
    """The lab's subject file (the keys gaitsym.biomech.subject.load_subject reads)."""
    side = {
        "leg_length_mm": round(subject.leg_length_m * 1000.0, 1),
        "knee_width_mm": round(subject.knee_width_m * 1000.0, 1),
        "ankle_width_mm": round(subject.ankle_width_m * 1000.0, 1),
    }
    return {
        "id": subject.subject_id,
        "body_mass_kg": subject.body_mass_kg,
        "height_m": subject.height_m,
        "impaired_side": subject.impaired_side,
        "marker_diameter_mm": 14.0,
        "inter_asis_distance_mm": round(subject.asis_width_m * 1000.0, 1),
        "left": dict(side),
        "right": dict(side),
    }


def _trial_window(result: SessionResult, episode, cycles: int) -> tuple[int, int]:
    """(start_ns, n_frames) of the last ``cycles`` gait cycles of ``episode`` (+ margins)."""
    ts = result.true_state
    t = ts["t_ns"]
    phase = ts["phase_imp"]
    end_tick = min(episode.end_tick, len(t) - 1)
    p_end = math.floor(phase[end_tick])
    p_start = p_end - cycles
    i0 = int(np.searchsorted(phase, p_start))
    t0 = t[i0] * 1e-9 - TRIAL_MARGIN_S
    t1 = t[end_tick] * 1e-9 + TRIAL_MARGIN_S
    t0 = max(t0, t[0] * 1e-9)
    t1 = min(t1, t[-1] * 1e-9 - 0.01)
    start_ns = int(round(t0 * POINT_RATE_HZ)) * int(round(1e9 / POINT_RATE_HZ))
    start_ns = max(start_ns, int(t[0]))
    n_frames = int((t1 - start_ns * 1e-9) * POINT_RATE_HZ)
    return start_ns, n_frames


def _log_name(session: int) -> str:
    return SESSION_KEY.format(session=session) + ".mcap"


def write_subject(
    subject: SubjectParams,
    folder: Path,
    options: StudyOptions,
    keep_logs: tuple[int, ...],
    progress: Callable[[str], None] | None = None,
) -> dict[str, object]:
    """Simulate both sessions of ``subject`` and write its complete folder at ``folder``."""
    tmp = folder.parent / f".{folder.name}.partial"
    if tmp.exists():
        shutil.rmtree(tmp)
    (tmp / SESSIONS_DIR).mkdir(parents=True)
    try:
        write_text_atomic(tmp / SUBJECT_FILE, tomli_w.dumps(subject_toml(subject)))
        write_text_atomic(
            tmp / SIMULATION_FILE,
            tomli_w.dumps(
                {
                    "generator": f"gaitsym {__version__} simulate",
                    "simulated": True,
                    "parameters": subject.to_dict(),
                }
            ),
        )
        results = []
        for session in (1, 2):
            if progress:
                progress(f"{subject.subject_id} session {session}")
            path = tmp / SESSIONS_DIR / _log_name(session)
            results.append(
                run_session(subject, session, path, controller_config(subject, options.controller))
            )
        rng = np.random.default_rng([subject.seed, subject.index, 3])
        trials: list[dict[str, Any]] = []
        for result in results:
            for ep in result.episodes:
                if not ep.condition:
                    continue
                cond_dir = tmp / TRIALS_DIR / ep.condition
                cond_dir.mkdir(parents=True, exist_ok=True)
                k = sum(tr["condition"] == ep.condition for tr in trials) + 1
                name = f"{subject.subject_id}_{ep.condition}_{k:02d}.c3d"
                start_ns, n_frames = _trial_window(result, ep, options.trial_cycles)
                cap = simulate_capture(subject, result.true_state, start_ns, n_frames)
                write_c3d(
                    cond_dir / name,
                    subject,
                    cap,
                    rng,
                    MocapNoise(),
                    description=f"{subject.subject_id} {ep.condition} {ep.protocol_phase} episode {ep.index}",
                )
                trials.append(
                    {
                        "condition": ep.condition,
                        "file": f"{TRIALS_DIR}/{ep.condition}/{name}",
                        "session": ep.session,
                        "protocol_phase": ep.protocol_phase,
                        "episode": ep.index,
                        "hil_episode": ep.hil_episode,
                        "start_ns": start_ns,
                        "n_frames": n_frames,
                    }
                )
        s2 = results[1]
        hil = [h.to_dict() for h in s2.hil_history]
        protocol: dict[str, Any] = {
            "subject": subject.subject_id,
            "sessions": {
                SESSION_KEY.format(session=r.session): {
                    "log": f"{SESSIONS_DIR}/{_log_name(r.session)}"
                    if r.session in keep_logs
                    else None,
                    "ticks": r.ticks,
                }
                for r in results
            },
            "episodes": [e.to_dict() for r in results for e in r.episodes],
            "trials": trials,
            "hil": {
                "stop_reason": s2.stop_reason,
                "cycles_s2_2_s2_3": s2.hil_cycles,
                "optimum_k_theta": hil[-1]["k_theta"] if hil else None,
                "optimum_k_varphi": hil[-1]["k_varphi"] if hil else None,
            },
        }
        write_text_atomic(
            tmp / PROTOCOL_FILE, json.dumps(protocol, indent=1, default=_jsonable) + "\n"
        )
        for r in results:
            if r.session not in keep_logs:
                (tmp / SESSIONS_DIR / _log_name(r.session)).unlink()
        if not keep_logs:
            (tmp / SESSIONS_DIR).rmdir()
        if folder.exists():
            shutil.rmtree(folder)
        os.replace(tmp, folder)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return {
        "subject": subject.subject_id,
        "hil_cycles": s2.hil_cycles,
        "stop_reason": s2.stop_reason,
        "k_theta": protocol["hil"]["optimum_k_theta"],
        "k_varphi": protocol["hil"]["optimum_k_varphi"],
    }


def study_controller(config: ControllerConfig) -> dict[str, Any]:
    """The controller settings shared by a study's subjects (what ``--config`` reads back):
    everything but the per-subject ``PROTOCOL_KEYS``."""
    data = config_to_dict(config)
    for key in PROTOCOL_KEYS:
        table, name = _table_of(data, key)
        del table[name]
    return data


def _table_of(data: dict[str, Any], key: str) -> tuple[Any, str]:
    """The table of ``data`` that holds ``key`` ("section.name" or "name"; None when a section
    is missing) and the key's last part."""
    *sections, name = key.split(".")
    table: Any = data
    for part in sections:
        table = table.get(part) if isinstance(table, dict) else None
    return table, name


_PROTOCOL_KEY_OWNER = {
    "impaired_side": "each simulated subject has its own impaired side",
    "mode": "the protocol commands the mode of every sub-session",
    "hil.seed": "it is derived per subject from the study's seed",
}


def load_study_controller(
    path: str | os.PathLike | None, overrides: list[str]
) -> tuple[ControllerConfig, list[str]]:
    """The controller of a study from a TOML file (``--config``) and ``key=value`` overrides
    (``--set``). An override of one of the ``PROTOCOL_KEYS`` is an InputError; the ones the file
    sets are returned (they are replaced per subject, so the caller can say they are ignored)."""
    from gaitsym.configfile import load_config

    for item in overrides:
        key = ".".join(parse_override(item)[0])
        if key in PROTOCOL_KEYS:
            raise InputError(
                f"override {item}: {key} is not a setting of a simulated study "
                f"({_PROTOCOL_KEY_OWNER[key]}); remove it"
            )
    config = load_config(path, overrides)
    ignored = []
    if path is not None:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
        for key in PROTOCOL_KEYS:
            table, name = _table_of(data, key)
            if isinstance(table, dict) and name in table:
                ignored.append(key)
    return config, ignored


def _jsonable(x):
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating,)):
        return float(x)
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, tuple):
        return list(x)
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")


@dataclass(frozen=True)
class SubjectFiles:
    """What simulating one subject produced: its summary and its folder's files."""

    subject_id: str
    summary: dict[str, object]
    files: tuple[tuple[str, bytes], ...]
    """(path relative to the subject folder, bytes) of every file, sorted by path."""


def simulate_subject(task: tuple[SubjectParams, StudyOptions, tuple[int, ...]]) -> SubjectFiles:
    """The task of one subject: simulate it into a private temporary folder and return the
    folder's files (the caller writes them: a worker needs no access to the study folder)."""
    subject, options, keep = task
    with tempfile.TemporaryDirectory(prefix="gaitsym-subject-") as tmp:
        folder = Path(tmp) / subject.subject_id
        summary = write_subject(subject, folder, options, keep)
        files = tuple(
            (p.relative_to(folder).as_posix(), p.read_bytes())
            for p in sorted(folder.rglob("*"))
            if p.is_file()
        )
    return SubjectFiles(subject.subject_id, summary, files)


def simulate_study(
    out: str | Path,
    options: StudyOptions,
    force: bool = False,
    progress: Callable[[Counts], None] | None = None,
    *,
    jobs: int = 1,
    scheduler: str | None = None,
) -> list[dict[str, object]]:
    """Simulate ``options.subjects`` subjects into ``out`` (docs/study-layout.md).

    Each subject is a task of :func:`gaitsym.execution.run_tasks` (``jobs`` local worker
    processes or the Dask ``scheduler``; 1 = in this process); this process writes each
    subject's folder as it arrives, and ``study.toml`` when every subject is in, so the folder's
    bytes do not depend on where the subjects ran. ``progress`` gets the subjects' counts.
    When subjects fail the others are still written and the error lists the failed ones
    (no study.toml).
    """
    out = Path(out)
    check_output_folder(out, force)
    try:
        out.mkdir(parents=True, exist_ok=True)
        if force:
            _clear_previous(out)
    except OSError as exc:
        raise InputError(
            f"{out}: cannot prepare the folder ({exc.strerror or exc}); choose another output "
            "folder",
            option="out",
        ) from None
    subjects = draw_subjects(options.subjects, options.seed)
    tasks = []
    for i, subject in enumerate(subjects):
        keep = {
            "all": (1, 2),
            "first": (1, 2) if i == 0 else (),
            "first-s1": (1,) if i == 0 else (),
            "none": (),
        }[options.logs]
        tasks.append((subject, options, keep))

    def install(outcome) -> None:
        if outcome.value is not None:
            done: SubjectFiles = outcome.value
            write_folder_atomic(out / done.subject_id, done.files)

    outcomes = run_tasks(
        simulate_subject,
        tasks,
        jobs=jobs,
        scheduler=scheduler,
        progress=progress,
        on_outcome=install,
    )
    failed = [(subjects[o.index].subject_id, o.error) for o in outcomes if not o.ok]
    if failed:
        raise TasksFailed(
            f"{len(failed)} of {len(subjects)} subjects failed ("
            + "; ".join(f"{sid}: {err}" for sid, err in failed)
            + f"); the others are in {out}, without study.toml (the study is incomplete)"
        )
    summaries = [o.value.summary for o in outcomes if o.value is not None]
    study = {
        "generator": f"gaitsym {__version__} simulate",
        "simulated": True,
        "seed": options.seed,
        "trial_cycles": options.trial_cycles,
        "logs": options.logs,
        "conditions": list(CONDITIONS),
        "subjects": [s.subject_id for s in subjects],
    }
    if options.controller is not None:
        write_text_atomic(
            out / CONTROLLER_FILE, tomli_w.dumps(study_controller(options.controller))
        )
        study["controller"] = CONTROLLER_FILE
    write_text_atomic(out / STUDY_FILE, tomli_w.dumps(study))
    return summaries
