"""A study's metrics: every trial analysed, per subject and condition (Table I's input).

:func:`compute_study` analyses every trial (one task per subject of
:mod:`gaitsym.execution`: in this process, in ``jobs`` worker processes or on a Dask cluster;
results are put back in a fixed order, so the output does not depend on where they ran) and
collects every per-trial failure into one error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from gaitsym._display import html_summary, long_table, short_repr
from gaitsym.analysis import metrics as _m
from gaitsym.analysis.conditions import DEFAULT_CONDITIONS, Conditions
from gaitsym.analysis.study.layout import (
    LEFT_OUT_CONDITION,
    LEFT_OUT_HPI,
    LEFT_OUT_LOG,
    BadTrial,
    Study,
    SubjectSpec,
)
from gaitsym.analysis.study.session import load_session, with_participation
from gaitsym.errors import GaitsymError, InputError
from gaitsym.vocabulary import AVERAGING, METRICS, PHASE_SOURCES, ProgressFn, quantity_unit


class BadTrialsError(InputError):
    """Trials that could not be analysed (``bad``: every one, each with its reason) in the
    study at ``source`` (its folder or manifest, as the message names it)."""

    def __init__(self, source: str, bad: tuple[BadTrial, ...]) -> None:
        self.source = source
        self.bad = bad
        if len(bad) == 1:
            text = f"study {source}: {bad[0].line()}; no table was computed"
        else:
            text = (
                f"study {source}: {len(bad)} trials could not be analysed; no table was "
                "computed:\n" + "\n".join(f"  {b.line()}" for b in bad)
            )
        super().__init__(text)


def _reason(exc: BaseException) -> str:
    """A trial's failure as one line: gaitsym's own message, or the unexpected exception."""
    if isinstance(exc, GaitsymError):
        return str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    import traceback

    where = ""
    for frame in reversed(traceback.extract_tb(exc.__traceback__)):
        parts = Path(frame.filename).with_suffix("").parts
        if "gaitsym" in parts:
            module = ".".join(parts[len(parts) - parts[::-1].index("gaitsym") - 1 :])
            where = f" in {module}.{frame.name}"
            break
    return (
        f"cannot be analysed ({type(exc).__name__}{where}: {exc}; an unexpected error in "
        "gaitsym on this file, please report it)"
    )


@dataclass(frozen=True)
class SubjectResult:
    """What :func:`compute_subject` found for one subject (problems collected, not raised).

    - ``subject``: its id; ``impaired_side``: ``"left"`` or ``"right"``;
    - ``details``: condition -> its metrics (:func:`gaitsym.analysis.metrics.condition_metrics`);
    - ``curves``: every trial's hip-angle cycles on the common phase grid, with subject,
      condition and role (impaired or healthy) columns; ``trials``: one row per trial (where it is, its impaired-side tau_hip);
    - ``bad``: the trials, conditions or logs that could not be used (:class:`BadTrial`);
      ``warnings``: cells computed but suspect, one line each.
    """

    subject: str
    impaired_side: str
    details: dict[str, dict[str, float]]  # condition -> metrics.condition_metrics(...)
    curves: pd.DataFrame  # phase_curves of every trial + condition column
    trials: pd.DataFrame  # one row per trial: where it is and its impaired-side tau_hip
    bad: tuple[BadTrial, ...] = ()
    warnings: tuple[str, ...] = ()


@dataclass(frozen=True)
class StudyResult:
    """Per subject x condition metrics (``table``: one row each, HPI included).

    - ``root``: the study's folder or manifest; ``phase_source``, ``averaging``: as computed
      (:func:`compute_study`); ``options``: every option that ran;
    - ``curves``: every trial's hip-angle cycles on the common phase grid (with subject,
      condition, side and role columns); ``trials``: one row per trial analysed;
    - ``session``: the :class:`~gaitsym.analysis.study.session.SessionData` of ``compute_study(session_subject=...)``, else
      None; ``conditions``: the conditions in order, with the reference of HPI.
    """

    root: str
    phase_source: str
    averaging: str
    table: pd.DataFrame
    curves: pd.DataFrame
    trials: pd.DataFrame
    session: Any = None  # SessionData of compute_study(session_subject=...)
    warnings: tuple[str, ...] = ()
    """Cells computed but suspect (see metrics.STRIDE_RATIO_LIMITS), one line each."""
    options: dict[str, Any] = field(default_factory=dict)
    conditions: Conditions = DEFAULT_CONDITIONS
    skipped: tuple[BadTrial, ...] = ()
    """What ``skip_bad_trials`` left out (empty otherwise)."""
    left_out: tuple[str, ...] = ()
    """Values of the table that are undefined and not passed to the statistics, one line per
    reason (e.g. the HPI of a subject without the reference condition)."""

    def values(self) -> pd.DataFrame:
        """The seven Table I metrics in the long format of :mod:`gaitsym.analysis.stats`
        (undefined values left out: :attr:`left_out` says which and why)."""
        return values_long(self.table)

    def skipped_records(self) -> list[dict[str, str]]:
        """:attr:`skipped` as the report's ``skipped`` entries."""
        return [b.to_dict() for b in self.skipped]

    def to_pandas(self) -> pd.DataFrame:
        """The metrics table in long format (docs/metrics.md, "Results as tables"): one row
        per subject, condition and quantity, columns ``subject, condition, impaired_side,
        quantity, value, unit``. The quantities are every numeric column of :attr:`table`
        in its order (the seven Table I metrics first among them); an undefined value is
        NaN here (:meth:`values`, the statistics' input, leaves it out)."""
        ids = ["subject", "condition", "impaired_side"]
        names = [
            c
            for c in self.table.columns
            if c not in ids and pd.api.types.is_numeric_dtype(self.table[c])
        ]
        return long_table(self.table, ids, names, quantity_unit)

    def _summary(self) -> list[tuple[str, Any]]:
        return [
            ("root", self.root),
            ("subjects", int(self.table["subject"].nunique()) if len(self.table) else 0),
            ("conditions", len(self.conditions)),
            ("rows", len(self.table)),
            ("trials", len(self.trials)),
            ("phase_source", self.phase_source),
            ("averaging", self.averaging),
            ("warnings", len(self.warnings)),
            ("skipped", len(self.skipped)),
        ]

    def __repr__(self) -> str:
        return short_repr("StudyResult", self._summary())

    def _repr_html_(self) -> str:
        cols = [c for c in ("subject", "condition", *METRICS) if c in self.table.columns]
        return html_summary(
            "StudyResult",
            self._summary(),
            [("metrics (Table I columns)", self.table.loc[:, cols])],
            [*self.warnings, *self.left_out],
            max_rows=40,
        )


def _load_control(log: Path) -> tuple[pd.DataFrame, Any]:
    """(ticks DataFrame, spring curve) of a session log."""
    from gaitsym.configfile import config_from_session
    from gaitsym.control.sea import SpringCurve
    from gaitsym.logs import TOPIC_CONTROLLER_TICK, TOPIC_SESSION_INFO, read_log

    data = read_log(log, topics=[TOPIC_CONTROLLER_TICK, TOPIC_SESSION_INFO])
    if TOPIC_CONTROLLER_TICK not in data.topics:
        raise InputError(
            f"{log}: no {TOPIC_CONTROLLER_TICK} messages (the controller phase and exo "
            "torque come from them)"
        )
    ticks = data.topics[TOPIC_CONTROLLER_TICK].to_pandas()
    cfg = config_from_session(data.session_info, str(log))
    spring = (
        None if cfg is None else SpringCurve(cfg.sea.spring_alpha_rad, cfg.sea.spring_torque_nm)
    )
    keep = ["stamp_ns", "varphi_left", "varphi_right", "alpha_rad"]
    return ticks[[c for c in keep if c in ticks.columns]], spring


def compute_subject(
    spec: SubjectSpec,
    phase_source: str = "mocap",
    averaging: str = "strides",
    n_s: int = 3,
    use_logs: bool = True,
    model: str = "filtered",
) -> SubjectResult:
    """Analyse every trial of one subject and compute its per-condition metrics.

    Failures are collected in ``SubjectResult.bad`` (one :class:`BadTrial` each, never
    raised): a trial that cannot be read or analysed (whatever the exception), a trial
    without a usable stride, a condition without a usable stride of a side over all its
    trials, a condition without a kinetics-usable stride of the impaired side (its HPI), a
    session log that cannot be read. What is left is computed.

    ``spec``: the subject (from :func:`~gaitsym.analysis.study.layout.discover_study` or a
    manifest). ``phase_source``, ``averaging``, ``n_s``, ``use_logs`` and ``model``: as in
    :func:`compute_study`.
    """
    from gaitsym.biomech.trial import analyse_trial

    bad: list[BadTrial] = []
    controls: dict[int, tuple[pd.DataFrame, Any]] = {}
    need = phase_source == "controller" or use_logs
    if need:
        for s in spec.sessions:
            if s.log is None or not any(t.session == s.session for t in spec.trials):
                continue
            try:
                controls[s.session] = _load_control(s.log)
            except Exception as exc:  # named, never raised unnamed
                bad.append(BadTrial(spec.id, "", str(s.log), _reason(exc), LEFT_OUT_LOG))
    conds = spec.conditions
    peaks: dict[str, list[pd.DataFrame]] = {c: [] for c in conds}
    curves: dict[str, list[pd.DataFrame]] = {c: [] for c in conds}
    trial_rows: list[dict[str, Any]] = []
    warnings: list[str] = []
    for t in spec.trials:
        label = t.rel if t.window_s is None else f"{t.rel}[{t.window_s[0]:g}-{t.window_s[1]:g} s]"
        try:
            res = analyse_trial(t.path, subject=spec.subject, model=model)
            warnings += [f"{t.path}: {w}" for w in res.warnings]
            if t.window_s is not None:
                res = _window(res, t.window_s)
            control = None
            if t.session in controls and t.start_ns is not None:
                ticks, spring = controls[t.session]
                control = trial_control(ticks, spring, t.start_ns, res.n_frames / res.point_rate_hz)
            pk = _m.stride_peaks(
                res, phase_source, control, trial_id=label, body_mass_kg=spec.subject.body_mass_kg
            )
            cv = _m.phase_curves(res, phase_source, control, trial_id=label)
        except Exception as exc:  # every failure is named with its trial
            reason = _reason(exc)
            reason = (
                reason.replace(f"{t.path}: ", "", 1) if reason.startswith(str(t.path)) else reason
            )
            bad.append(BadTrial(spec.id, t.condition, str(t.path), reason))
            continue
        if pk.empty:
            n_strides = int(len(res.strides))
            bad.append(
                BadTrial(
                    spec.id,
                    t.condition,
                    str(t.path),
                    f"no usable stride ({n_strides} stride(s) found between its gait events, "
                    "none usable: check its gait events)"
                    if n_strides
                    else "no usable stride (no complete stride between the gait events found)",
                )
            )
            continue
        peaks[t.condition].append(pk)
        curves[t.condition].append(cv)
        kin = pk[(pk.side == spec.subject.impaired_side) & pk["kinetics_usable"].astype(bool)]
        trial_rows.append(
            {
                "subject": spec.id,
                "trial": label,
                "condition": t.condition,
                "session": t.session,
                "protocol_phase": t.protocol_phase,
                "episode": t.episode,
                "tau_hip_nm_per_kg": float(kin["peak_flexion_moment_nm_per_kg"].mean())
                if len(kin)
                else math.nan,
                "tau_hip_human_nm_per_kg": (
                    float(kin["peak_flexion_moment_human_nm_per_kg"].mean())
                    if len(kin)
                    else math.nan
                ),
                "strides": int(len(pk)),
                "kinetic_strides_imp": int(len(kin)),
            }
        )
    details: dict[str, dict[str, float]] = {}
    side = spec.subject.impaired_side
    healthy = "right" if side == "left" else "left"
    all_curves = []
    for cond in conds:
        if not peaks[cond]:
            continue
        p = pd.concat(peaks[cond], ignore_index=True)
        c = pd.concat(curves[cond], ignore_index=True)
        where = spec.where(cond)
        lacking = [
            f"no usable stride of the {role} ({sd}) side in any trial of the condition"
            for role, sd in (("healthy", healthy), ("impaired", side))
            if not (p.side == sd).any()
        ]
        if lacking:
            bad += [BadTrial(spec.id, cond, "", why, LEFT_OUT_CONDITION) for why in lacking]
            continue
        try:
            d = _m.condition_metrics(p, c, side, averaging=averaging, n_s=n_s)
        except Exception as exc:  # named with its condition
            bad.append(BadTrial(spec.id, cond, "", _reason(exc), LEFT_OUT_CONDITION))
            continue
        if not math.isfinite(d["tau_hip_nm_per_kg"]):
            bad.append(
                BadTrial(
                    spec.id,
                    cond,
                    "",
                    f"no kinetics-usable stride of the impaired ({side}) side (each needs its "
                    "strike and foot off on one force plate, no crossover); HPI cannot be "
                    "computed",
                    LEFT_OUT_HPI,
                )
            )
        details[cond] = d
        ratio = d["stride_s_hlth"] / d["stride_s_imp"]
        lo, hi = _m.STRIDE_RATIO_LIMITS
        if not lo <= ratio <= hi:
            warnings.append(
                f"{where}: median stride {d['stride_s_hlth']:.3f} s healthy vs {d['stride_s_imp']:.3f} s "
                f"impaired (ratio {ratio:.2f}, expected {lo}-{hi}): gait events split or merged strides; "
                "TAP and SI_TOA of this condition are not trustworthy (check the trial's gait events)"
            )
        c = c.copy()
        c.insert(0, "condition", cond)
        c.insert(0, "subject", spec.id)
        c["role"] = np.where(c["side"] == side, "impaired", "healthy")
        all_curves.append(c)
    cur = pd.concat(all_curves, ignore_index=True) if all_curves else pd.DataFrame()
    return SubjectResult(
        spec.id, side, details, cur, pd.DataFrame(trial_rows), tuple(bad), tuple(warnings)
    )


def trial_control(
    ticks: pd.DataFrame, spring: Any, start_ns: int, duration_s: float, margin_s: float = 2.0
) -> pd.DataFrame:
    """:func:`gaitsym.analysis.metrics.controller_phase_frame` of the ticks around one trial (its
    duration +- ``margin_s``), so the cost does not grow with the session's length.

    ``ticks``: the session log's controller ticks; ``spring``: its SEA spring curve (for the
    exoskeleton torque); ``start_ns``: the log time of the trial's first frame (ns);
    ``duration_s``: the trial's length (s)."""
    margin = int(margin_s * 1e9)
    stamp = ticks["stamp_ns"].to_numpy()
    i0, i1 = np.searchsorted(stamp, [start_ns - margin, start_ns + int(duration_s * 1e9) + margin])
    return _m.controller_phase_frame(
        ticks.iloc[i0:i1], start_ns, _m.spring_torque(spring) if spring is not None else None
    )


def _window(res: Any, window_s: tuple[float, float]) -> Any:
    """The trial restricted to the strides inside ``window_s`` (C3D seconds)."""
    from dataclasses import replace

    st = res.strides
    inside = (st["start_s"] >= window_s[0]) & (st["end_s"] <= window_s[1])
    return replace(res, strides=st[inside].reset_index(drop=True))


def _task(args: tuple) -> Any:
    if args[0] == "session":
        return load_session(args[1], args[2])
    return compute_subject(*args)


LOG_BYTE_COST = 0.1
"""The time to read a byte of session log relative to analysing a byte of C3D trial (on
data/cohort the 25.2-MB session-2 log reads in ~0.74 s, a subject's 4.8-4.9 MB of trials
analyse in 1.0-1.35 s): :func:`compute_study` sends its tasks longest first by this estimate."""


def _size(path: Path | None) -> int:
    try:
        return 0 if path is None else path.stat().st_size
    except OSError:  # a missing file is found (and reported) by the task itself
        return 0


def _task_cost(args: tuple) -> float:
    """The estimated time of a :func:`_task`, in bytes of C3D (:data:`LOG_BYTE_COST`)."""
    if args[0] == "session":
        return LOG_BYTE_COST * _size(args[1].log_for(args[2]))
    spec, use_logs = args[0], args[4]
    logs = sum(_size(s.log) for s in spec.sessions) if use_logs else 0
    return sum(_size(t.path) for t in spec.trials) + LOG_BYTE_COST * logs


def compute_study(
    study: Study,
    *,
    phase_source: str = "mocap",
    averaging: str = "strides",
    n_s: int = 3,
    jobs: int = 1,
    use_logs: bool = True,
    session_subject: str | None = None,
    session: int = 2,
    skip_bad_trials: bool = False,
    progress: ProgressFn | None = None,
    model: str = "filtered",
    scheduler: str | None = None,
) -> StudyResult:
    """Metrics of every subject x condition.

    The subjects are tasks of :func:`gaitsym.execution.run_tasks`: in this process
    (``jobs=1``), in ``jobs`` local worker processes, or on the Dask cluster at ``scheduler``.

    Trials that cannot be analysed (:attr:`Study.bad` and what :func:`compute_subject`
    finds) raise one :class:`BadTrialsError` listing every one, unless ``skip_bad_trials``:
    then the rest is computed and :attr:`StudyResult.skipped` lists what was left out. HPI is
    relative to ``study.conditions.reference``. With ``session_subject``, that subject's
    session log is also read (in the same worker pool) into ``StudyResult.session``
    (:func:`load_session` with the participation).

    Parameters
    ----------
    study
        The study (:func:`gaitsym.analysis.study.load_study`).
    phase_source
        The gait phase of TAP and SI_TOA: ``"mocap"`` (each leg's heel strikes, default) or
        ``"controller"`` (the logged corrected phase varphi, eq. 14; needs the session logs):
        docs/metrics.md.
    averaging
        ``"strides"`` (the mean over every stride, default) or ``"rolling"`` (running means
        over ``n_s`` consecutive strides, eqs. 15-16): docs/metrics.md.
    n_s
        The strides of the rolling mean (N_s, default 3).
    jobs
        Local worker processes (1 = in this process).
    use_logs
        Default True: read the session logs also for the mocap phase, for the exoskeleton's
        torque behind the human-only hip moment (HPI_human) and the episode of each trial.
    session_subject
        A subject whose session log ``session`` is read for the session figures.
    session
        The session of ``session_subject`` (1 or 2; default 2).
    skip_bad_trials
        Compute the rest when trials cannot be analysed instead of raising.
    progress
        ``progress(tasks_finished, tasks)`` (:data:`gaitsym.vocabulary.ProgressFn`; one
        task per subject, plus one for the session log).
    model
        The processing model of every trial (:func:`gaitsym.biomech.trial.analyse_trial`:
        ``"filtered"`` default, or ``"pig"``; docs/biomechanics.md).
    scheduler
        The address of a Dask scheduler to run the subjects on instead of ``jobs``.
    """
    if phase_source not in PHASE_SOURCES:
        raise InputError(
            f"phase source {phase_source!r}: expected one of {', '.join(PHASE_SOURCES)}"
        )
    if averaging not in AVERAGING:
        raise InputError(f"averaging {averaging!r}: expected one of {', '.join(AVERAGING)}")
    if not (isinstance(jobs, int) and jobs >= 1):
        raise InputError(f"jobs = {jobs!r}: expected an integer >= 1", option="jobs")
    tasks: list[tuple] = [
        (s, phase_source, averaging, n_s, use_logs, model) for s in study.subjects
    ]
    if session_subject is not None:
        chosen = [s for s in study.subjects if s.id == session_subject]
        if not chosen:
            raise InputError(
                f"subject {session_subject!r} is not in {study.source} (subjects: "
                f"{', '.join(s.id for s in study.subjects)})"
            )
        if chosen[0].log_for(session) is None:
            raise InputError(
                f"{chosen[0].folder}: no log of session {session} for the session figures"
            )
        tasks.insert(0, ("session", chosen[0], session))
    from gaitsym.execution import run_tasks

    if jobs > 1 or scheduler is not None:
        # imported once here: forked workers inherit the modules instead of importing each
        import gaitsym.biomech.trial
        import gaitsym.control.config
        import gaitsym.logs  # noqa: F401

    # longest first, so that no long task starts last and keeps one worker busy alone
    order = sorted(range(len(tasks)), key=lambda i: -_task_cost(tasks[i]))
    outcomes = run_tasks(
        _task,
        [tasks[i] for i in order],
        jobs=jobs,
        scheduler=scheduler,
        raise_errors=True,
        progress=progress,
    )
    results: list[Any] = [None] * len(tasks)
    for i, outcome in zip(order, outcomes):
        results[i] = outcome.value
    session_data = None
    if session_subject is not None:
        session_data = results.pop(0)
    bad = tuple(study.bad) + tuple(b for r in results if r is not None for b in r.bad)
    if bad and not skip_bad_trials:
        raise BadTrialsError(study.source, bad)
    details = {(r.subject, c): d for r in results if r is not None for c, d in r.details.items()}
    if not details:
        raise InputError(f"study {study.source}: no trial could be analysed; nothing to compute")
    reference = study.conditions.reference
    table = _m.metrics_table(
        details, reference, reference_skipped=any(b.condition == reference for b in bad)
    )
    table.insert(
        2,
        "impaired_side",
        table["subject"].map({r.subject: r.impaired_side for r in results if r is not None}),
    )
    curves = pd.concat(
        [r.curves for r in results if r is not None and len(r.curves)], ignore_index=True
    )
    trials = pd.concat(
        [r.trials for r in results if r is not None and len(r.trials)], ignore_index=True
    )
    if session_data is not None:
        session_data = with_participation(session_data, trials)
    warns = tuple(w for r in results if r is not None for w in r.warnings)
    return StudyResult(
        str(study.source),
        phase_source,
        averaging,
        table,
        curves,
        trials,
        session_data,
        warns,
        {
            "n_s": n_s,
            "use_logs": use_logs,
            "phase_grid_points": _m.PHASE_GRID_POINTS,
            "model": model,
        },
        study.conditions,
        bad,
        tuple(_left_out(table, reference, bad)),
    )


def _left_out(table: pd.DataFrame, reference: str, bad: tuple[BadTrial, ...]) -> list[str]:
    """One line per reason a Table I value of ``table`` is undefined (not passed on)."""
    gaps = _m.hpi_gaps(table, reference)
    ref = table[table["condition"] == reference]
    ok = set(ref.loc[np.isfinite(ref["tau_hip_nm_per_kg"].to_numpy(dtype=float)), "subject"])
    no_ref = set(table["subject"]) - ok
    hpi_bad = {(b.subject, b.condition) for b in bad if b.left_out == LEFT_OUT_HPI}
    out = list(gaps)
    for _, r in table.iterrows():
        for m in METRICS:
            if math.isfinite(float(r[m])):
                continue
            if m == "HPI" and (r["subject"] in no_ref or (r["subject"], r["condition"]) in hpi_bad):
                if (r["subject"], r["condition"]) in hpi_bad and r["subject"] not in no_ref:
                    out.append(
                        f"subject {r['subject']}, condition {r['condition']}: HPI left out (no "
                        "kinetics-usable stride of the impaired side)"
                    )
                continue
            out.append(
                f"subject {r['subject']}, condition {r['condition']}: {m} is undefined (not a "
                "finite number) and left out"
            )
    return out


def values_long(table: pd.DataFrame) -> pd.DataFrame:
    """The seven Table I metrics of a metrics ``table`` (:attr:`StudyResult.table`) as
    long-format rows (subject, condition, metric, value), in the order of :mod:`gaitsym.analysis.stats`; undefined (non-finite)
    values are left out (:attr:`StudyResult.left_out` names them)."""
    rows = [
        (r["subject"], r["condition"], m, float(r[m]))
        for m in METRICS
        for _, r in table.iterrows()
        if math.isfinite(float(r[m]))
    ]
    return pd.DataFrame(rows, columns=["subject", "condition", "metric", "value"])
