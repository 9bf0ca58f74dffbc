"""What ``gaitsym stats --out DIR`` writes, as one library call.

:func:`write_outputs` writes the statistics report (:func:`gaitsym.analysis.stats.write_report`),
the Table I bar figure and, for a study computed from subject folders, the per-subject tables
(metrics.csv, trials.csv), the hip-angle figure and one subject's session-2 figures (its
episodes and the GP/EI landscapes over region A). Every file is written atomically, and only
once all of them are ready.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gaitsym.analysis import plots
from gaitsym.analysis.stats import StatsReport, write_report
from gaitsym.analysis.study import Study, StudyResult, session_landscapes
from gaitsym.errors import GaitsymError
from gaitsym.fileio import output_folder, write_bytes_atomic, write_text_atomic

SESSION = 2
"""The session whose log is drawn over its episodes (session 2 holds the optimisation)."""


@dataclass(frozen=True)
class WrittenOutputs:
    """The files :func:`write_outputs` wrote, in order, and what it left out and why."""

    files: tuple[Path, ...]
    notes: tuple[str, ...] = ()


def default_session_subject(study: Study) -> str | None:
    """The first subject of ``study`` with a session-2 log (whose session figures are drawn),
    or None when no subject has one."""
    logged = [s.id for s in study.subjects if s.log_for(SESSION) is not None]
    return logged[0] if logged else None


def _csv_text(frame) -> str:
    return frame.to_csv(index=False, float_format="%.10g")


def _study_outputs(
    out: Path, result: StudyResult, landscape_episodes: Sequence[int] | None
) -> tuple[list[tuple[str, str]], list[plots.FigureSpec], list[str]]:
    """The study's tables (file name, CSV text), its figures and the notes on what is left out."""
    tables = [("metrics.csv", _csv_text(result.table)), ("trials.csv", _csv_text(result.trials))]
    notes: list[str] = []
    figures = [
        plots.FigureSpec(
            out / "hip_angles",
            plots.hip_angle_figure,
            (result.curves, result.phase_source),
            {"conditions": result.conditions},
        )
    ]
    session = result.session
    if session is None and result.options.get("use_logs", True):
        notes.append(f"no session-{SESSION} log in the study; session figures skipped")
    if session is not None:
        title = f"{session.subject}, session {session.session}"
        tables.append(("session_episodes.csv", _csv_text(session.trace)))
        figures.append(
            plots.FigureSpec(
                out / "session_episodes", plots.session_figure, (session.trace,), {"title": title}
            )
        )
        try:
            scapes = session_landscapes(session, landscape_episodes)
        except GaitsymError as exc:
            if landscape_episodes is not None:
                raise
            notes.append(f"{exc}; landscapes skipped")
        else:
            figures.append(
                plots.FigureSpec(
                    out / "bo_landscapes",
                    plots.landscape_figure,
                    (scapes,),
                    {"title": f"{title}: GP objective and EI over region A"},
                    cost=3.0,  # about three times the hip-angle figure's (data/cohort)
                )
            )
    return tables, figures, notes


def _table1_figure(out: Path, report: StatsReport) -> plots.FigureSpec:
    return plots.FigureSpec(
        out / "table1_bars",
        plots.table1_bar_figure,
        (report.summary, report.posthoc, report.values),
        {"alpha": report.alpha, "conditions": report.conditions},
    )


def write_outputs(
    out_dir: str | os.PathLike[str],
    report: StatsReport | Callable[[], StatsReport],
    result: StudyResult | None = None,
    *,
    landscape_episodes: Sequence[int] | None = None,
    jobs: int = 1,
) -> WrittenOutputs:
    """Write the report, its figure and (with ``result``) the study's tables and figures into
    ``out_dir`` (created if needed).

    ``report`` may also be a function that returns the report: it is then called in this
    process while the study's figures render in the worker processes, so that the statistics
    and the figures overlap (``gaitsym stats`` does this). Every file is written only once all
    are ready: an error (in the statistics, in a figure) leaves ``out_dir`` as it was.

    ``landscape_episodes``: the HIL episodes whose landscapes are drawn (default: first GP,
    middle and last episode); an episode that has none is an InputError, while without the
    option a log without landscapes only skips the figure (said in ``notes``). ``jobs``:
    figures rendered in that many worker processes (the bytes do not depend on it).
    """
    out = output_folder(out_dir, option="out")
    tables, figures, notes = (
        ([], [], []) if result is None else _study_outputs(out, result, landscape_episodes)
    )
    done: dict[str, Any] = {}

    def statistics() -> None:  # in this process, while the study's figures render
        done["report"] = report() if callable(report) else report
        done["table1"] = _table1_figure(out, done["report"]).render()

    rendered = plots.render_figures(figures, jobs=jobs, meanwhile=statistics)
    files = list(write_report(done["report"], out))
    files += [write_text_atomic(out / name, text) for name, text in tables]
    files += [write_bytes_atomic(p, data) for f in [done["table1"], *rendered] for p, data in f]
    return WrittenOutputs(tuple(files), tuple(notes))
