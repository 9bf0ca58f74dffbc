"""A study from a table of trials (a manifest), for files that are not in gaitsym's folders.

One row per trial; columns (docs/study-layout.md, "The manifest"):

* required: ``subject``, ``condition``, ``path`` (relative to the manifest's folder, or
  absolute);
* optional, per subject (a value given on one of the subject's rows is enough; values given
  on several rows must agree): ``body_mass_kg``, ``height_m``, ``impaired_side``
  (left/right), ``leg_length_left_mm``, ``leg_length_right_mm``, ``knee_width_left_mm``,
  ``knee_width_right_mm``, ``ankle_width_left_mm``, ``ankle_width_right_mm``,
  ``marker_diameter_mm``, ``inter_asis_distance_mm``, ``session_log``;
* optional, per trial: ``start_ns`` (the session-log time of the C3D's first frame, which
  synchronises the trial with ``session_log``).

:func:`study_from_manifest` checks every row before anything is computed and raises one
:class:`~gaitsym.errors.InputError` with one line per problem, each naming its row (CSV line
numbers for :func:`read_manifest`, the DataFrame's index otherwise).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import pandas as pd

from gaitsym.analysis.conditions import Conditions
from gaitsym.analysis.study.layout import (
    STUDY_FILE,
    BadTrial,
    SessionSpec,
    Study,
    SubjectSpec,
    TrialSpec,
    Unused,
    _conditions_arg,
    _is_c3d,
    declared_conditions,
    finish_study,
)
from gaitsym.errors import InputError
from gaitsym.vocabulary import PHASE_SOURCES, SIDES

MANIFEST_REQUIRED: tuple[str, ...] = ("subject", "condition", "path")
"""Columns every manifest has."""

MANIFEST_SUBJECT_COLUMNS: tuple[str, ...] = (
    "body_mass_kg",
    "height_m",
    "impaired_side",
    "leg_length_left_mm",
    "leg_length_right_mm",
    "knee_width_left_mm",
    "knee_width_right_mm",
    "ankle_width_left_mm",
    "ankle_width_right_mm",
    "marker_diameter_mm",
    "inter_asis_distance_mm",
    "session_log",
)
"""Optional per-subject columns (given once per subject is enough)."""

MANIFEST_TRIAL_COLUMNS: tuple[str, ...] = ("start_ns",)
"""Optional per-trial columns."""

_SESSION = 1  # a manifest's session log is the subject's session 1


def _text(v: Any) -> str:
    return "" if v is None or (isinstance(v, float) and math.isnan(v)) else str(v).strip()


def read_manifest(path: str | os.PathLike[str]) -> pd.DataFrame:
    """Read the manifest CSV at ``path`` as text (index = the file's line numbers, header =
    line 1).

    Column names are matched without case and surrounding spaces; the checks are
    :func:`study_from_manifest`'s."""
    path = Path(path)
    if not path.is_file():
        raise InputError(
            f"{path}: manifest not found; expected a CSV with columns "
            f"{', '.join(MANIFEST_REQUIRED)} (docs/study-layout.md)"
        )
    _check_field_counts(path)
    try:
        frame = pd.read_csv(
            path,
            dtype=str,
            keep_default_na=False,
            skip_blank_lines=False,
            encoding="utf-8-sig",
            index_col=False,
        )
    except pd.errors.EmptyDataError:
        raise InputError(
            f"{path}: the manifest is empty; expected a header {','.join(MANIFEST_REQUIRED)} "
            "and one row per trial"
        ) from None
    except (pd.errors.ParserError, UnicodeDecodeError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"{path}: not a readable CSV ({first}); save it as UTF-8 CSV") from None
    frame.columns = [str(c).strip().lower() for c in frame.columns]
    frame.index = frame.index + 2
    blank = (frame.apply(lambda col: col.str.strip()) == "").all(axis=1)
    frame = frame[~blank]
    frame.attrs["index_is_line"] = True
    frame.attrs["source"] = str(path)
    return frame


def _check_field_counts(path: Path) -> None:
    """Rows with more fields than the header would lose data: one problem line each."""
    import csv

    try:
        with open(path, encoding="utf-8-sig", newline="") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError, csv.Error):
        return  # pandas reports it
    if not rows:
        return
    width = len(rows[0])
    long = [
        f"line {i}: {len(r)} fields, the header has {width}"
        for i, r in enumerate(rows[1:], start=2)
        if len(r) > width and any(x.strip() for x in r[width:])
    ]
    if long:
        raise InputError(f"{path}: " + "; ".join(long) + "; fix the rows or the header")


def _positive(text: str) -> float | None:
    try:
        v = float(text)
    except ValueError:
        return None
    return v if math.isfinite(v) and v > 0 else None


def study_from_manifest(
    manifest: pd.DataFrame | str | os.PathLike[str],
    conditions: Conditions | Sequence[str] | None = None,
    reference: str | None = None,
    *,
    root: str | os.PathLike[str] | None = None,
    phase_source: str = "mocap",
) -> Study:
    """A :class:`~gaitsym.analysis.study.layout.Study` from a manifest (a CSV path or a
    DataFrame with the columns of this module's docstring).

    ``conditions`` (names in order, or a :class:`~gaitsym.analysis.conditions.Conditions`)
    and ``reference``: the study's design; without them, the ``[conditions]`` of a study.toml
    in the manifest's folder, else the paper's four. ``root``: the folder relative paths are
    relative to (default: the manifest file's folder, or the working folder for a
    DataFrame). Every problem is collected into one InputError naming its row; columns that
    are not manifest columns are listed in :attr:`Study.unused`, trials that are not C3D
    files in :attr:`Study.bad`.

    ``manifest``: the table (or its CSV file). ``phase_source``: the gait phase the study will be computed with (``"mocap"``, default, or
    ``"controller"``: then every trial needs its session log and synchronisation, checked here).
    """
    if phase_source not in PHASE_SOURCES:
        raise InputError(
            f"phase source {phase_source!r}: expected one of {', '.join(PHASE_SOURCES)}"
        )
    if not isinstance(manifest, pd.DataFrame):
        manifest = read_manifest(manifest)
    source = str(manifest.attrs.get("source", "manifest"))
    file = Path(source) if "source" in manifest.attrs else None
    base = Path(root) if root is not None else (file.parent if file is not None else Path("."))
    declared = declared_conditions(base) if conditions is None and reference is None else None
    conds = _conditions_arg(conditions, reference, declared, source)
    frame = manifest.copy()
    frame.columns = [str(c).strip().lower() for c in frame.columns]
    missing = [c for c in MANIFEST_REQUIRED if c not in frame.columns]
    if missing:
        raise InputError(
            f"{source}: missing column(s) {', '.join(missing)}; a manifest needs "
            f"{', '.join(MANIFEST_REQUIRED)} (found {', '.join(map(str, frame.columns)) or 'none'})"
        )
    if len(frame) == 0:
        raise InputError(f"{source}: no rows; expected one row per trial")
    row_word = "line" if manifest.attrs.get("index_is_line") else "row"
    known = set(MANIFEST_REQUIRED) | set(MANIFEST_SUBJECT_COLUMNS) | set(MANIFEST_TRIAL_COLUMNS)
    unused = [
        Unused(f"{source}: column {c!r}", f"not a manifest column ({', '.join(sorted(known))})")
        for c in frame.columns
        if c not in known
    ]
    problems: list[str] = []
    bad: list[BadTrial] = []
    cells = {c: frame[c].map(_text) for c in frame.columns if c in known}
    first: dict[str, Any] = {}  # subject -> first row label (manifest order of subjects)
    per_subject: dict[str, dict[str, tuple[str, Any]]] = {}
    rows: dict[str, list[tuple[Any, TrialSpec]]] = {}
    seen: dict[tuple[str, str, str], Any] = {}
    side_reported: set[str] = set()
    for idx in frame.index:
        at = f"{row_word} {idx}"
        subj, cond, rel = (cells[c][idx] for c in MANIFEST_REQUIRED)
        empty = [c for c, v in zip(MANIFEST_REQUIRED, (subj, cond, rel)) if not v]
        if empty:
            problems.append(f"{at}: empty {', '.join(empty)}")
            continue
        if cond not in conds:
            problems.append(
                f"{at}: unknown condition {cond!r} (the conditions are {', '.join(conds)}; "
                "declare the study's own)"
            )
            continue
        path = Path(rel) if Path(rel).is_absolute() else base / rel
        if not path.is_file():
            problems.append(
                f"{at}: path {rel!r} does not exist ({path}; relative paths are relative to {base})"
            )
            continue
        key = (subj, cond, str(path.resolve()))
        if key in seen:
            problems.append(
                f"{at}: duplicate of {row_word} {seen[key]} (subject {subj}, condition {cond}, "
                f"path {rel})"
            )
            continue
        seen[key] = idx
        first.setdefault(subj, idx)
        mine = per_subject.setdefault(subj, {})
        for col in MANIFEST_SUBJECT_COLUMNS:
            text = cells[col][idx] if col in cells else ""
            if not text:
                continue
            value: Any
            if col == "impaired_side":
                value = text.lower()
                if value not in SIDES:
                    problems.append(f"{at}: impaired_side {text!r}; expected left or right")
                    side_reported.add(subj)
                    continue
            elif col == "session_log":
                log = Path(text) if Path(text).is_absolute() else base / text
                if not log.is_file():
                    problems.append(f"{at}: session_log {text!r} does not exist ({log})")
                    continue
                value = log
            else:
                value = _positive(text)
                if value is None:
                    problems.append(f"{at}: {col} {text!r} is not a positive number")
                    continue
            if col in mine and mine[col][1] != value:
                problems.append(
                    f"{at}: {col} {text!r} differs from {row_word} {mine[col][0]} for subject "
                    f"{subj} ({mine[col][1]}); give one value per subject"
                )
                continue
            mine.setdefault(col, (idx, value))
        start_ns = None
        text = cells["start_ns"][idx] if "start_ns" in cells else ""
        if text:
            try:
                start_ns = int(text)
            except ValueError:
                problems.append(f"{at}: start_ns {text!r} is not an integer (nanoseconds)")
        rows.setdefault(subj, []).append(
            (idx, TrialSpec(cond, path, rel, _SESSION if start_ns is not None else None, start_ns))
        )
    subjects = []
    for subj in first:
        spec = _manifest_subject(subj, per_subject.get(subj, {}), rows[subj], conds, base, file)
        if spec.subject.impaired_side not in SIDES and subj not in side_reported:
            problems.append(
                f"subject {subj}: impaired_side is not given on any row (column "
                "impaired_side, left or right: the symmetry metrics need it)"
            )
        good = []
        for t in spec.trials:
            why = _is_c3d(t.path)
            if (
                not why
                and phase_source == "controller"
                and (t.start_ns is None or not spec.sessions)
            ):
                why = (
                    "phase source 'controller' needs the subject's session_log and the trial's "
                    "start_ns (phase source 'mocap' needs neither)"
                )
            if why:
                bad.append(BadTrial(subj, t.condition, str(t.path), why))
            else:
                good.append(t)
        subjects.append(replace(spec, trials=tuple(good)))
    notes = [
        f"subject {s.id}: body_mass_kg not given; each trial's C3D PROCESSING Bodymass is used"
        for s in subjects
        if s.subject.body_mass_kg is None
    ]
    return finish_study(base, subjects, conds, problems, unused, bad, file or Path(source), notes)


def _manifest_subject(
    subj: str,
    values: dict[str, tuple[Any, Any]],
    rows: list[tuple[Any, TrialSpec]],
    conds: Conditions,
    base: Path,
    file: Path | None,
) -> SubjectSpec:
    from gaitsym.biomech.subject import SideAnthropometry, Subject

    def v(col: str) -> Any:
        return values[col][1] if col in values else None

    sides = {
        s: SideAnthropometry(
            leg_length_mm=v(f"leg_length_{s}_mm"),
            knee_width_mm=v(f"knee_width_{s}_mm"),
            ankle_width_mm=v(f"ankle_width_{s}_mm"),
        )
        for s in SIDES
    }
    subject = Subject(
        id=subj,
        body_mass_kg=v("body_mass_kg"),
        height_m=v("height_m"),
        impaired_side=v("impaired_side"),
        marker_diameter_mm=v("marker_diameter_mm"),
        inter_asis_distance_mm=v("inter_asis_distance_mm"),
        left=sides["left"],
        right=sides["right"],
        source=str(file or "manifest"),
    )
    trials = sorted((t for _, t in rows), key=lambda t: (conds.index(t.condition), t.rel))
    log = v("session_log")
    sessions = (SessionSpec(_SESSION, log),) if log is not None else ()
    return SubjectSpec(base, subject, tuple(trials), sessions, file or Path("manifest"))


__all__ = [
    "MANIFEST_REQUIRED",
    "MANIFEST_SUBJECT_COLUMNS",
    "MANIFEST_TRIAL_COLUMNS",
    "STUDY_FILE",
    "read_manifest",
    "study_from_manifest",
]
