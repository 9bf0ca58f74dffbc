"""The study folder (docs/study-layout.md): every naming rule, discovery and validation.

:func:`discover_study` checks the whole folder first and raises **one**
:class:`~gaitsym.errors.InputError` with one line per problem (missing body mass or impaired
side, bad study.toml or protocol.json, missing session log, duplicate subject ids) before
anything is computed. What it does not use is not an error but is never dropped silently:
every file or folder it leaves out is a :class:`Unused` entry with the reason
(:attr:`Study.unused`), and every trial that is not a C3D file a :class:`BadTrial`
(:attr:`Study.bad`). A subject may lack conditions (unbalanced data). The conditions come
from study.toml (``[conditions]``, :mod:`gaitsym.analysis.conditions`) or the caller; the
paper's four are the default. :mod:`~gaitsym.analysis.study.manifest` builds the same
:class:`Study` from a table of trials.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gaitsym.analysis.conditions import (
    DEFAULT_CONDITIONS,
    Conditions,
    conditions_from_toml,
    resolve_conditions,
)
from gaitsym.errors import GaitsymError, InputError
from gaitsym.vocabulary import NO_IMPAIRED_SIDE, PHASE_SOURCES, SIDES

# --------------------------------------------------------------------------------------------
# Layout: every naming rule in one place (docs/study-layout.md)
# --------------------------------------------------------------------------------------------

STUDY_FILE = "study.toml"
"""Optional, at the study root: ``subjects = [...]`` lists the subject folders (else every
folder holding a subject file is a subject)."""
SUBJECT_FILE = "subject.toml"
"""In each subject folder: gaitsym.biomech.subject.load_subject keys."""
TRIALS_DIR = "trials"
"""``<subject>/trials/<CONDITION>/*.c3d``: the folder name is the condition."""
TRIAL_SUFFIX = ".c3d"
PROTOCOL_FILE = "protocol.json"
"""Optional: ``trials`` (file, condition, session, start_ns = log time of the C3D's first
frame, optional window_s / window_ns) and ``sessions`` ({"S1": {"log": path}}): the
synchronisation between session logs and motion capture."""
SESSION_KEY = "S{session}"
"""Key of a session in protocol.json's ``sessions`` map."""
SESSIONS_DIR = "sessions"
"""``<subject>/sessions/S<n>.mcap``: where ``gaitsym simulate`` writes the session logs
(protocol.json names each log's path, so a study may keep them elsewhere)."""
SIMULATION_FILE = "simulation.toml"
"""Simulated studies: every simulator parameter (not read by the statistics)."""
CONTROLLER_FILE = "controller.toml"
"""Simulated studies with a changed controller (not read by the statistics)."""
_C3D_KEY_BYTE = 0x50

LEFT_OUT_TRIAL = "trial"
LEFT_OUT_CONDITION = "condition"
LEFT_OUT_HPI = "HPI"
LEFT_OUT_LOG = "session log"
LEFT_OUT: tuple[str, ...] = (LEFT_OUT_TRIAL, LEFT_OUT_CONDITION, LEFT_OUT_HPI, LEFT_OUT_LOG)
"""What a :class:`BadTrial` takes out of the analysis when bad trials are skipped."""


@dataclass(frozen=True)
class Unused:
    """A file or folder of the study that is not used (``path``), and why (``reason``)."""

    path: str
    reason: str

    def line(self) -> str:
        """``<path>: not used: <reason>``."""
        return f"{self.path}: not used: {self.reason}"


@dataclass(frozen=True)
class BadTrial:
    """A trial (or a subject's condition, or its HPI) that cannot be analysed, and why.

    ``subject`` and ``condition`` name where it belongs, ``trial`` the file (empty when a
    whole condition is meant), ``reason`` says why, in one line.

    ``left_out`` (:data:`LEFT_OUT`) is what skipping it takes out: the trial, the subject's
    whole condition (e.g. no usable stride of a side over all its trials), the condition's
    HPI (no kinetics-usable stride of the impaired side), or a session log."""

    subject: str
    condition: str
    trial: str
    reason: str
    left_out: str = LEFT_OUT_TRIAL

    def line(self) -> str:
        """One line naming the trial (or the subject and condition) and the reason."""
        where = self.trial or f"subject {self.subject}, condition {self.condition}"
        return f"{where}: {self.reason}"

    def to_dict(self) -> dict[str, str]:
        """subject, condition, trial, left_out, reason (the report's ``skipped`` entry)."""
        return {
            "subject": self.subject,
            "condition": self.condition,
            "trial": self.trial,
            "left_out": self.left_out,
            "reason": self.reason,
        }


class StudyProblemsError(InputError):
    """The problems that stop a study (``message``: one line each) and what was found unused
    meanwhile (``unused``: :class:`Unused` entries)."""

    def __init__(self, message: str, unused: Sequence[Unused] = ()) -> None:
        super().__init__(message)
        self.unused = tuple(unused)


@dataclass(frozen=True)
class SessionSpec:
    """One session log of a subject: ``session`` (its number, 1 or 2 in the paper's protocol)
    and ``log`` (the MCAP file, None when the study lists the session without its log)."""

    session: int
    log: Path | None


@dataclass(frozen=True)
class TrialSpec:
    """One motion-capture trial (or a window of one) assigned to a condition.

    ``condition``: the condition's name; ``path``: the C3D file; ``rel``: how messages name
    it (relative to the subject folder, or as the manifest writes it); ``session``: the
    session it was recorded in (None: unknown); ``protocol_phase``: the protocol phase it
    records (protocol.json, empty when unknown)."""

    condition: str
    path: Path
    rel: str
    session: int | None = None
    start_ns: int | None = None
    """Log time (session clock, ns) of the C3D's first frame: the synchronisation."""
    window_s: tuple[float, float] | None = None
    """Only strides inside [start, end] seconds of C3D time belong to the condition."""
    protocol_phase: str = ""
    episode: int | None = None
    """The protocol episode the trial records (protocol.json ``protocol_phase``, ``episode``)."""


@dataclass(frozen=True)
class SubjectSpec:
    """One validated subject: the subject values (``subject``, a
    :class:`gaitsym.biomech.subject.Subject`), its ``trials`` (:class:`TrialSpec`) and its
    session logs (``sessions``, :class:`SessionSpec`).

    ``folder`` is the subject folder (folder layout) or the manifest's folder (``manifest``
    is then the manifest file)."""

    folder: Path
    subject: Any  # gaitsym.biomech.subject.Subject
    trials: tuple[TrialSpec, ...]
    sessions: tuple[SessionSpec, ...] = ()
    manifest: Path | None = None

    @property
    def id(self) -> str:
        return str(self.subject.id)

    @property
    def conditions(self) -> tuple[str, ...]:
        """The conditions this subject has trials of, in the study's order."""
        return tuple(dict.fromkeys(t.condition for t in self.trials))

    def where(self, condition: str) -> str:
        """How messages name this subject's condition: its folder, or the manifest."""
        if self.manifest is None:
            return str(self.folder / TRIALS_DIR / condition)
        return f"{self.manifest}: subject {self.id}, condition {condition}"

    def log_for(self, session: int | None) -> Path | None:
        for s in self.sessions:
            if s.session == session:
                return s.log
        return None


@dataclass(frozen=True)
class Study:
    """A validated study: its ``subjects`` (:class:`SubjectSpec`, folder-name or manifest
    order), its ``conditions``, what is not used (``unused``, :class:`Unused`) and the trials
    known to be bad before computing (``bad``, :class:`BadTrial`, e.g. not a C3D file).
    ``root`` is the study folder (for a manifest, the folder its relative paths are relative
    to); ``manifest`` the manifest file, or None for the folder layout."""

    root: Path
    subjects: tuple[SubjectSpec, ...]
    conditions: Conditions = DEFAULT_CONDITIONS
    unused: tuple[Unused, ...] = ()
    bad: tuple[BadTrial, ...] = ()
    manifest: Path | None = None
    notes: tuple[str, ...] = ()
    """Facts about the design worth saying (e.g. a condition without any trial)."""

    @property
    def source(self) -> str:
        """The folder, or the manifest file."""
        return str(self.manifest if self.manifest is not None else self.root)

    def n_per_condition(self) -> dict[str, int]:
        """Subjects with at least one trial of each condition (declared order)."""
        return {c: sum(c in s.conditions for s in self.subjects) for c in self.conditions}

    def complete_subjects(self) -> list[str]:
        """Subjects with trials of every condition."""
        return [s.id for s in self.subjects if set(self.conditions.order) <= set(s.conditions)]

    def to_dict(self) -> dict[str, Any]:
        """What will be used and what will not (``gaitsym study check --json``)."""
        bad = {b.trial for b in self.bad}
        return {
            "source": self.source,
            "layout": "manifest" if self.manifest is not None else "folder",
            "conditions": self.conditions.to_dict(),
            "subjects": [
                {
                    "id": s.id,
                    "impaired_side": s.subject.impaired_side,
                    "body_mass_kg": s.subject.body_mass_kg,
                    "trials": {
                        c: [str(t.path) for t in s.trials if t.condition == c] for c in s.conditions
                    },
                    "session_logs": [str(x.log) for x in s.sessions if x.log is not None],
                }
                for s in self.subjects
            ],
            "n_per_condition": self.n_per_condition(),
            "complete_subjects": self.complete_subjects(),
            "trials_used": sum(
                1 for s in self.subjects for t in s.trials if str(t.path) not in bad
            ),
            "unused": [{"path": u.path, "reason": u.reason} for u in self.unused],
            "bad_trials": [b.to_dict() for b in self.bad],
            "notes": list(self.notes),
        }


def _is_c3d(path: Path) -> str | None:
    """None if ``path`` looks like a C3D file, else why not (cheap: the header's key byte)."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(512)
    except OSError as exc:
        return f"cannot be read ({exc.strerror or exc})"
    if len(head) < 512:
        return f"is not a C3D file ({len(head)} bytes, a C3D header alone is 512)"
    if head[1] != _C3D_KEY_BYTE:
        return f"is not a C3D file (byte 2 is 0x{head[1]:02x}, expected 0x50)"
    return None


def read_study_toml(root: str | os.PathLike[str]) -> dict[str, Any]:
    """The parsed study.toml of a study folder ({} when there is none)."""
    import tomllib

    path = Path(root) / STUDY_FILE
    if not path.is_file():
        return {}
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise InputError(f"{path}: cannot be read as TOML ({exc}); fix it") from None
    return data


def declared_conditions(root: str | os.PathLike[str]) -> Conditions | None:
    """The conditions study.toml in ``root`` declares (``[conditions]``), or None."""
    return conditions_from_toml(read_study_toml(root), str(Path(root) / STUDY_FILE))


def _subject_folders(
    root: Path, data: dict[str, Any], problems: list[str], unused: list[Unused]
) -> list[Path]:
    study_file = root / STUDY_FILE
    listed = data.get("subjects")
    chosen: list[Path] | None = None
    if listed is not None:
        if not (isinstance(listed, list) and all(isinstance(s, str) for s in listed)):
            problems.append(f"{study_file}: 'subjects' must be a list of folder names")
        else:
            chosen = []
            for s in listed:
                if not (root / s).is_dir():
                    problems.append(f"{root / s}: subject folder listed in {STUDY_FILE} is missing")
                else:
                    chosen.append(root / s)
    out = []
    for p in sorted(root.iterdir()):
        if p.name.startswith("."):
            continue  # hidden files and folders (docs/study-layout.md)
        if p.is_file():
            if p.name in (STUDY_FILE, CONTROLLER_FILE):
                continue
            if p.suffix.lower() == TRIAL_SUFFIX:
                why = (
                    "wrong place: a trial goes in <subject>/"
                    f"{TRIALS_DIR}/<CONDITION>/ (or is listed in a manifest)"
                )
            else:
                why = "not part of the study layout (only study.toml and subject folders are read)"
            unused.append(Unused(str(p), why))
            continue
        if not p.is_dir():
            continue
        if chosen is not None:
            if p not in chosen:
                unused.append(Unused(str(p), f"not listed in {STUDY_FILE} 'subjects'"))
            continue
        if (p / SUBJECT_FILE).is_file():
            out.append(p)
        elif (p / TRIALS_DIR).is_dir():
            problems.append(f"{p}: has {TRIALS_DIR}/ but no {SUBJECT_FILE}; add the subject file")
        else:
            unused.append(Unused(str(p), f"not a subject folder (no {SUBJECT_FILE})"))
    return out if chosen is None else chosen


def _read_protocol(folder: Path, problems: list[str]) -> dict[str, Any] | None:
    path = folder / PROTOCOL_FILE
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        problems.append(f"{path}: cannot be read as JSON ({exc}); fix or remove it")
        return None
    if not isinstance(data, dict):
        problems.append(f"{path}: expected a JSON object with 'trials' and 'sessions'")
        return None
    return data


def _int_or_none(v: Any) -> int | None:
    return int(v) if isinstance(v, int) and not isinstance(v, bool) else None


def _check_subject(subject: Any, where: str | Path, problems: list[str]) -> None:
    """The subject values a study needs: body mass and an impaired side."""
    if subject.body_mass_kg is None:
        problems.append(f"{where}: body_mass_kg is missing (needed for the hip moments and HPI)")
    if subject.impaired_side not in SIDES:
        found = "missing" if subject.impaired_side is None else repr(subject.impaired_side)
        problems.append(
            f"{where}: impaired_side is {found}; a study's symmetry metrics need left or "
            f"right (the subject file accepts '{NO_IMPAIRED_SIDE}' only for single trials)"
        )


def _unused_under(folder: Path, used: set[Path], why: str, unused: list[Unused]) -> None:
    """One Unused line for ``folder`` when nothing under it is used, else one per unused
    file or folder inside it."""
    if not any(u == folder or folder in u.parents for u in used):
        unused.append(Unused(str(folder), why))
        return
    for p in sorted(folder.iterdir()):
        if p.name.startswith(".") or p in used:
            continue
        if p.is_dir():
            _unused_under(p, used, why, unused)
        else:
            unused.append(Unused(str(p), why))


def _subject_spec(
    folder: Path,
    conditions: Conditions,
    problems: list[str],
    unused: list[Unused],
    bad: list[BadTrial],
    need_logs: bool,
) -> SubjectSpec | None:
    from gaitsym.biomech.subject import load_subject

    n0 = len(problems)
    subject = None
    try:
        subject = load_subject(folder / SUBJECT_FILE)
    except GaitsymError as exc:
        problems.append(str(exc))
    if subject is not None:
        _check_subject(subject, folder / SUBJECT_FILE, problems)
    sid = str(subject.id) if subject is not None else folder.name
    protocol = _read_protocol(folder, problems)
    listed: dict[str, dict[str, Any]] = {}
    sessions: list[SessionSpec] = []
    used: set[Path] = {folder / SUBJECT_FILE, folder / PROTOCOL_FILE, folder / SIMULATION_FILE}
    if protocol is not None:
        for k, entry in enumerate(protocol.get("trials", []) or []):
            where = f"{folder / PROTOCOL_FILE}: trials[{k}]"
            if not isinstance(entry, dict) or not isinstance(entry.get("file"), str):
                problems.append(f"{where}: expected an object with a 'file'")
                continue
            if entry.get("condition") not in conditions:
                problems.append(
                    f"{where}: unknown condition {entry.get('condition')!r} (the conditions "
                    f"are {', '.join(conditions)})"
                )
                continue
            listed.setdefault(entry["file"], entry)
        for key, entry in sorted((protocol.get("sessions") or {}).items()):
            where = f"{folder / PROTOCOL_FILE}: sessions.{key}"
            try:
                number = int(str(key).lstrip("S"))
            except ValueError:
                problems.append(f"{where}: session keys are S1, S2, ...")
                continue
            log = entry.get("log") if isinstance(entry, dict) else None
            path = None
            if isinstance(log, str):
                path = folder / log
                if not path.is_file():
                    problems.append(f"{path}: session log listed in {PROTOCOL_FILE} is missing")
                    path = None
                else:
                    used.add(path)
            sessions.append(SessionSpec(number, path))
    trials: list[TrialSpec] = []
    tdir = folder / TRIALS_DIR
    seen: set[str] = set()
    if tdir.is_dir():
        used.add(tdir)
        for cdir in sorted(tdir.iterdir()):
            if cdir.name.startswith("."):
                continue
            if not cdir.is_dir():
                rel = cdir.relative_to(folder).as_posix()
                if rel in listed:
                    continue  # a protocol.json entry: handled below
                unused.append(
                    Unused(str(cdir), f"wrong place: a trial goes in {TRIALS_DIR}/<CONDITION>/")
                )
                continue
            if cdir.name not in conditions:
                unused.append(
                    Unused(
                        str(cdir),
                        f"unknown condition {cdir.name!r} (the conditions are "
                        f"{', '.join(conditions)}; declare the study's own in {STUDY_FILE} "
                        "[conditions])",
                    )
                )
                continue
            for f in sorted(cdir.iterdir()):
                if f.name.startswith("."):
                    continue
                if f.is_dir():
                    unused.append(
                        Unused(
                            str(f), "wrong place: folders inside a condition folder are not read"
                        )
                    )
                    continue
                if f.suffix.lower() != TRIAL_SUFFIX:
                    unused.append(
                        Unused(str(f), f"not a C3D file (a trial ends in {TRIAL_SUFFIX})")
                    )
                    continue
                rel = f.relative_to(folder).as_posix()
                seen.add(rel)
                trials.append(_trial_spec(cdir.name, f, rel, listed.get(rel), problems))
    for rel, entry in listed.items():  # windows of recordings kept outside trials/<COND>/
        if rel in seen:
            continue
        f = folder / rel
        if not f.is_file():
            problems.append(f"{f}: trial listed in {PROTOCOL_FILE} is missing")
            continue
        trials.append(_trial_spec(entry["condition"], f, rel, entry, problems))
    good: list[TrialSpec] = []
    for t in trials:
        used.add(t.path)
        why = _is_c3d(t.path)
        if not why and need_logs:
            log = None
            if t.session is not None:
                log = next((s.log for s in sessions if s.session == t.session), None)
            if t.start_ns is None or log is None:
                why = (
                    f"phase source 'controller' needs the trial's session log and start_ns in "
                    f"{PROTOCOL_FILE} (phase source 'mocap' needs neither)"
                )
        if why:
            bad.append(BadTrial(sid, t.condition, str(t.path), why))
        else:
            good.append(t)
    for p in sorted(folder.iterdir()):
        if p.name.startswith(".") or p in used or p == tdir:
            continue
        if p.is_dir():
            why = (
                f"session log not listed in {PROTOCOL_FILE} 'sessions'"
                if p.name == SESSIONS_DIR
                else "not part of the study layout"
            )
            _unused_under(p, used, why, unused)
        elif p.suffix.lower() == TRIAL_SUFFIX:
            unused.append(Unused(str(p), f"wrong place: a trial goes in {TRIALS_DIR}/<CONDITION>/"))
        else:
            unused.append(Unused(str(p), "not part of the study layout"))
    if len(problems) > n0 or subject is None:
        return None
    if not trials:
        unused.append(
            Unused(
                str(folder),
                f"subject {sid} has no trials of the conditions ({TRIALS_DIR}/<CONDITION>/*"
                f"{TRIAL_SUFFIX} with CONDITION one of {', '.join(conditions)})",
            )
        )
        return None
    good.sort(key=lambda t: (conditions.index(t.condition), t.rel, t.window_s or (0.0, 0.0)))
    return SubjectSpec(
        folder, subject, tuple(good), tuple(sorted(sessions, key=lambda s: s.session))
    )


def _trial_spec(
    condition: str, path: Path, rel: str, entry: dict[str, Any] | None, problems: list[str]
) -> TrialSpec:
    if entry is None:
        return TrialSpec(condition, path, rel)
    where = PROTOCOL_FILE
    if entry.get("condition") != condition:
        problems.append(
            f"{path}: lies in {TRIALS_DIR}/{condition}/ but {PROTOCOL_FILE} says "
            f"{entry.get('condition')!r}"
        )
    start_ns = _int_or_none(entry.get("start_ns"))
    session = _int_or_none(entry.get("session"))
    window = None
    if entry.get("window_s") is not None:
        w = entry["window_s"]
        if (
            isinstance(w, list)
            and len(w) == 2
            and all(isinstance(x, (int, float)) for x in w)
            and w[0] < w[1]
        ):
            window = (float(w[0]), float(w[1]))
        else:
            problems.append(
                f"{where}: {rel}: window_s must be [start, end] seconds with start < end"
            )
    elif entry.get("window_ns") is not None:
        w = entry["window_ns"]
        if start_ns is None:
            problems.append(f"{where}: {rel}: window_ns needs start_ns (the log time of frame 0)")
        elif (
            isinstance(w, list)
            and len(w) == 2
            and all(_int_or_none(x) is not None for x in w)
            and w[0] < w[1]
        ):
            window = ((w[0] - start_ns) * 1e-9, (w[1] - start_ns) * 1e-9)
        else:
            problems.append(f"{where}: {rel}: window_ns must be [start, end] log times (ns)")
    phase = str(entry["protocol_phase"]) if isinstance(entry.get("protocol_phase"), str) else ""
    return TrialSpec(
        condition, path, rel, session, start_ns, window, phase, _int_or_none(entry.get("episode"))
    )


def _conditions_arg(
    conditions: Conditions | Sequence[str] | None,
    reference: str | None,
    declared: Conditions | None,
    source: str,
) -> Conditions:
    if isinstance(conditions, Conditions):
        if reference is not None and reference != conditions.reference:
            return resolve_conditions(conditions.order, reference, dict(conditions.labels))
        return conditions
    return resolve_conditions(conditions, reference, declared=declared, source=source)


def finish_study(
    root: Path,
    subjects: Sequence[SubjectSpec],
    conditions: Conditions,
    problems: list[str],
    unused: Sequence[Unused],
    bad: Sequence[BadTrial],
    manifest: Path | None = None,
    notes: Sequence[str] = (),
) -> Study:
    """The checks every study gets, whatever its layout: unique subject ids, at least two
    subjects; one InputError listing every problem."""
    for c in conditions:
        if (
            subjects
            and not any(c in s.conditions for s in subjects)
            and not any(b.condition == c for b in bad)
        ):
            problems.append(
                f"condition {c} (one of the declared conditions {', '.join(conditions)}) has no "
                "trials in the study; declare the conditions the study has"
            )
    ids: dict[str, str] = {}
    for s in subjects:
        if s.id in ids and manifest is None:
            problems.append(
                f"{s.folder / SUBJECT_FILE}: subject id {s.id!r} also used by {ids[s.id]}"
            )
        ids[s.id] = str(s.folder)
    source = manifest if manifest is not None else root
    if problems:
        raise StudyProblemsError(_problem_text(source, problems), unused)
    if len(subjects) < 2:
        raise StudyProblemsError(
            f"{source}: {len(subjects)} subject(s) with trials of the conditions "
            f"({', '.join(conditions)}); the statistics need at least 2",
            unused,
        )
    return Study(
        root, tuple(subjects), conditions, tuple(unused), tuple(bad), manifest, tuple(notes)
    )


def discover_study(
    root: str | os.PathLike[str],
    phase_source: str = "mocap",
    conditions: Conditions | Sequence[str] | None = None,
    reference: str | None = None,
) -> Study:
    """Find and check every subject folder; one InputError listing every problem.

    ``conditions`` (names in order, or a :class:`Conditions`) and ``reference`` override the
    conditions study.toml declares (``[conditions]``); without either, study.toml's or the
    paper's four. Files and folders that are not used are listed in :attr:`Study.unused`,
    trials that are not C3D files in :attr:`Study.bad`; a subject may lack conditions.

    ``root``: the study folder (docs/study-layout.md). ``phase_source``: the gait phase the study will be computed with (``"mocap"``, default, or
    ``"controller"``: then every trial needs its session log and synchronisation, checked here).
    """
    if phase_source not in PHASE_SOURCES:
        raise InputError(
            f"phase source {phase_source!r}: expected one of {', '.join(PHASE_SOURCES)}"
        )
    path = Path(root)
    if not path.is_dir():
        raise InputError(
            f"{path}: study folder not found (expected a folder with one folder per subject)"
        )
    data = read_study_toml(path)
    declared = conditions_from_toml(data, str(path / STUDY_FILE))
    conds = _conditions_arg(conditions, reference, declared, "conditions")
    problems: list[str] = []
    unused: list[Unused] = []
    bad: list[BadTrial] = []
    folders = _subject_folders(path, data, problems, unused)
    if not folders and not problems:
        problems.append(f"{path}: no subject folder (a folder holding {SUBJECT_FILE}) found")
    subjects = []
    for f in folders:
        spec = _subject_spec(
            f, conds, problems, unused, bad, need_logs=phase_source == "controller"
        )
        if spec is not None:
            subjects.append(spec)
    return finish_study(path, subjects, conds, problems, unused, bad)


def _problem_text(root: Path | str, problems: Sequence[str]) -> str:
    if len(problems) == 1:
        return f"study {root}: {problems[0]}; nothing was computed"
    return f"study {root}: {len(problems)} problems; nothing was computed:\n" + "\n".join(
        f"  {p}" for p in problems
    )


def render_study_check(study: Study) -> str:
    """What a run on ``study`` will use and what it will not, as text (one fact per line):
    the conditions, each subject's trials per condition, n per condition, the complete
    subjects, then one line per unused file or folder and per bad trial, and the notes."""
    conds = study.conditions
    layout = "manifest" if study.manifest is not None else "folder layout"
    n_trials = sum(len(s.trials) for s in study.subjects)
    lines = [
        f"study {study.source} ({layout}): {len(study.subjects)} subjects, {len(conds)} "
        f"conditions, {n_trials} trials to analyse",
        f"conditions: {conds.describe()}",
    ]
    width = max(len(s.id) for s in study.subjects)
    cw = [max(len(c), 3) for c in conds]
    lines.append("trials per subject and condition:")
    lines.append("  " + " " * width + "  " + "  ".join(c.rjust(w) for c, w in zip(conds, cw)))
    for s in study.subjects:
        counts = [sum(t.condition == c for t in s.trials) for c in conds]
        cells = [(str(n) if n else "-").rjust(w) for n, w in zip(counts, cw)]
        logs = [str(x.log) for x in s.sessions if x.log is not None]
        tail = f"  session logs: {', '.join(logs)}" if logs else ""
        lines.append(f"  {s.id.ljust(width)}  " + "  ".join(cells) + tail)
    n = study.n_per_condition()
    lines.append("subjects per condition (n): " + ", ".join(f"{c} {n[c]}" for c in conds))
    complete = study.complete_subjects()
    lines.append(
        f"complete subjects (every condition; the repeated-measures tests use these): "
        f"{len(complete)} of {len(study.subjects)}"
    )
    few = [c for c in conds if n[c] < 2]
    for c in few:
        lines.append(
            f"condition {c}: {n[c]} subject(s); it will be reported and left out of the tests "
            "(they need at least 2)"
        )
    lines.append(f"not used: {len(study.unused)}")
    lines += [f"  {u.line()}" for u in study.unused]
    lines.append(f"bad trials: {len(study.bad)}")
    lines += [f"  {b.line()}" for b in study.bad]
    lines += [f"note: {x}" for x in study.notes]
    return "\n".join(lines) + "\n"
