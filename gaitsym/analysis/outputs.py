"""What ``gaitsym stats --out DIR`` writes, as one library call.

:func:`write_outputs` writes the statistics report (:func:`gaitsym.analysis.stats.write_report`),
the Table I bar figure and, for a study computed from subject folders, the per-subject tables
(metrics.csv, trials.csv), the hip-angle figure and one subject's session-2 figures (its
episodes and the GP/EI landscapes over region A). Every file is written atomically.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from gaitsym.analysis import plots
from gaitsym.analysis.stats import StatsReport, write_report
from gaitsym.analysis.study import Study, StudyResult, session_landscapes
from gaitsym.errors import GaitsymError
from gaitsym.fileio import write_text_atomic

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


def _csv(path: Path, frame) -> Path:
    return write_text_atomic(path, frame.to_csv(index=False, float_format="%.10g"))


def write_outputs(
    out_dir: str | os.PathLike[str],
    report: StatsReport,
    result: StudyResult | None = None,
    *,
    landscape_episodes: Sequence[int] | None = None,
    jobs: int = 1,
) -> WrittenOutputs:
    """Write the report, its figure and (with ``result``) the study's tables and figures into
    ``out_dir`` (created if needed).

    ``landscape_episodes``: the HIL episodes whose landscapes are drawn (default: first GP,
    middle and last episode); an episode that has none is an InputError, while without the
    option a log without landscapes only skips the figure (said in ``notes``). ``jobs``:
    figures rendered in that many worker processes (the bytes do not depend on it).
    """
    out = Path(out_dir)
    files = list(write_report(report, out))
    notes: list[str] = []
    figures = [
        plots.FigureSpec(
            out / "table1_bars",
            plots.table1_bar_figure,
            (report.summary, report.posthoc, report.values),
            {"alpha": report.alpha, "conditions": report.conditions},
            cost=2.0,  # rendering takes about twice the hip-angle figure's (data/cohort)
        )
    ]
    if result is not None:
        files += [_csv(out / "metrics.csv", result.table), _csv(out / "trials.csv", result.trials)]
        figures.append(
            plots.FigureSpec(
                out / "hip_angles",
                plots.hip_angle_figure,
                (result.curves, result.phase_source),
                {"conditions": report.conditions},
            )
        )
        session = result.session
        if session is None and result.options.get("use_logs", True):
            notes.append(f"no session-{SESSION} log in the study; session figures skipped")
        if session is not None:
            title = f"{session.subject}, session {session.session}"
            files.append(_csv(out / "session_episodes.csv", session.trace))
            figures.append(
                plots.FigureSpec(
                    out / "session_episodes",
                    plots.session_figure,
                    (session.trace,),
                    {"title": title},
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
                        cost=3.0,  # about three times the hip-angle figure's
                    )
                )
    files += plots.save_figures(figures, jobs=jobs)
    return WrittenOutputs(tuple(files), tuple(notes))
