"""``gaitsym stats``: Table I, the section IV-E statistics and the results figures.

Argument parsing and printing only; the work is done by :mod:`gaitsym.analysis.study`,
:mod:`gaitsym.analysis.metrics`, :mod:`gaitsym.analysis.stats` and :mod:`gaitsym.analysis.plots` (imported inside
:func:`run` so ``gaitsym --help`` stays fast).
"""

from __future__ import annotations

import argparse
import os
import sys

from gaitsym.cli._execution import add_execution_options, execution, positive_int
from gaitsym.vocabulary import AVERAGING, PHASE_SOURCES, TABLE_FORMATS


def _episodes(text: str) -> list[int]:
    try:
        out = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated HIL episode numbers, found {text!r}"
        ) from None
    if not out:
        raise argparse.ArgumentTypeError("expected at least one episode number")
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``gaitsym stats``."""
    src = parser.add_argument_group("input (one of)").add_mutually_exclusive_group()
    src.add_argument(
        "--values",
        metavar="FILE.csv",
        help="long-format CSV with columns subject,condition,metric,value (e.g. metrics "
        "exported from Visual3D); conditions: the paper's NORMAL, IMPAIRED, "
        "ASSISTED_PREDEFINED, ASSISTED_OPTIMAL unless --conditions; metrics SAP_fle, "
        "TAP_fle, SAP_ex, TAP_ex, SI_ROM, SI_TOA, HPI",
    )
    src.add_argument(
        "--subjects",
        metavar="DIR",
        help="study folder, one folder per subject (docs/study-layout.md): the metrics are "
        "computed from the C3D trials (and session logs) first",
    )
    src.add_argument(
        "--manifest",
        metavar="FILE.csv",
        help="a table of trials (columns subject,condition,path; optional per-subject "
        "body_mass_kg, impaired_side, ...; docs/study-layout.md) for C3D files kept anywhere",
    )
    design = parser.add_argument_group(
        "design (default: study.toml [conditions], else the paper's)"
    )
    design.add_argument(
        "--conditions",
        metavar="A,B,C",
        help="the conditions in table and figure order (any number >= 2), overriding "
        "study.toml's [conditions] and the paper's four",
    )
    design.add_argument(
        "--reference",
        metavar="A",
        help="the condition HPI is normalised by (eq. 48; default: study.toml's, the paper's "
        "NORMAL when it is among the conditions, else the first)",
    )
    design.add_argument(
        "--skip-bad-trials",
        action="store_true",
        help="analyse the trials that can be analysed and list the others in stats.json and "
        "stats.md (exit code 3) instead of stopping with exit code 2",
    )
    m = parser.add_argument_group("metrics (with --subjects or --manifest; docs/metrics.md)")
    m.add_argument(
        "--phase-source",
        choices=PHASE_SOURCES,
        default="mocap",
        help="gait phase for TAP and SI_TOA: mocap = motion-capture gait events "
        "(heel strike = 0, default); controller = the controller's phase from the "
        "session log, synchronised by protocol.json's start_ns (a trial without them is a bad "
        "trial)",
    )
    m.add_argument(
        "--averaging",
        choices=AVERAGING,
        default="strides",
        help="per side, the mean over every usable stride of a condition (default) "
        "or the mean of the eq. 15-16 running means over --n-s strides",
    )
    m.add_argument(
        "--n-s",
        type=positive_int,
        default=3,
        metavar="N",
        help="N_s of eqs. 15-16 for --averaging rolling (default 3)",
    )
    m.add_argument(
        "--model",
        choices=("filtered", "pig"),
        default="filtered",
        help="processing model of the C3D trials (gaitsym trial --model; "
        "docs/biomechanics.md): filtered (default) or pig",
    )
    m.add_argument(
        "--no-logs",
        action="store_true",
        help="do not read the session logs (faster; no human-only HPI)",
    )
    add_execution_options(m, "subjects")
    m.add_argument(
        "--session-subject",
        metavar="ID",
        help="subject whose session-2 log is drawn over its episodes "
        "(default: the first subject with one)",
    )
    m.add_argument(
        "--landscape-episodes",
        type=_episodes,
        metavar="E1,E2,...",
        help="HIL episodes whose GP/EI landscapes are drawn (default: first GP, "
        "middle and last episode of the optimisation)",
    )
    m.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument(
        "--format",
        choices=TABLE_FORMATS,
        default="markdown",
        help="how Table I is printed (default markdown); json prints the full report",
    )
    parser.add_argument(
        "--json",
        action="store_const",
        const="json",
        dest="format",
        help="the same as --format json (the other verbs' spelling)",
    )
    parser.add_argument(
        "--out",
        metavar="DIR",
        help="also write table1.csv, table1.tex, stats.json, stats.md, values.csv and "
        "table1_bars.png/.pdf into DIR; with --subjects also metrics.csv (every "
        "per-subject quantity), trials.csv, hip_angles, session_episodes and "
        "bo_landscapes (.png/.pdf)",
    )
    parser.add_argument(
        "--alpha",
        type=float,
        default=0.05,
        help="significance level of the tests and post-hoc pairs (default 0.05)",
    )


CONDITION_FLAGS = {"order": "--conditions", "reference": "--reference"}
"""How the command line spells the keys of a conditions declaration (errors name them)."""


def conditions_from_args(args: argparse.Namespace, declared=None):
    """The conditions of ``--conditions``/``--reference`` over ``declared``; None when
    neither flag is given (the library then reads study.toml or takes the paper's)."""
    from gaitsym.analysis.conditions import resolve_conditions

    order = None
    if getattr(args, "conditions", None) is not None:
        order = [c.strip() for c in args.conditions.split(",") if c.strip()]
    reference = getattr(args, "reference", None)
    if order is None and reference is None:
        return None
    return resolve_conditions(
        order, reference, declared=declared, source="command line", keys=CONDITION_FLAGS
    )


def load_study(args: argparse.Namespace, phase_source: str = "mocap"):
    """The study of ``--subjects DIR`` or ``--manifest FILE`` with the command line's
    conditions. When problems stop it, the files and folders found unused meanwhile are
    printed first, one warning line each."""
    from pathlib import Path

    from gaitsym.analysis import study

    try:
        if args.manifest is not None:
            declared = study.declared_conditions(Path(args.manifest).parent)
            return study.study_from_manifest(
                args.manifest, conditions_from_args(args, declared), phase_source=phase_source
            )
        declared = (
            study.declared_conditions(args.subjects) if Path(args.subjects).is_dir() else None
        )
        return study.discover_study(
            args.subjects, phase_source, conditions_from_args(args, declared)
        )
    except study.StudyProblemsError as exc:
        for u in exc.unused:
            sys.stderr.write(f"gaitsym {args.verb}: warning: {u.line()}\n")
        raise


def print_study_warnings(verb: str, spec) -> None:
    """One ``warning:`` line per unused file or folder, one ``note:`` line per design note."""
    for u in spec.unused:
        sys.stderr.write(f"gaitsym {verb}: warning: {u.line()}\n")
    for n in spec.notes:
        sys.stderr.write(f"gaitsym {verb}: note: {n}\n")


def _metrics_from_study(args: argparse.Namespace):
    from gaitsym.analysis import study
    from gaitsym.analysis.outputs import default_session_subject
    from gaitsym.cli._progress import Progress
    from gaitsym.errors import InputError

    where = execution(args)
    if where["scheduler"] is not None:  # the workers' working folder is not this one
        names = ("subjects", "manifest")
        absolute = {k: os.path.abspath(v) for k in names if (v := getattr(args, k, None))}
        args = argparse.Namespace(**{**vars(args), **absolute})
    spec = load_study(args, args.phase_source)
    print_study_warnings("stats", spec)
    session_subject = None
    if args.out is not None and not args.no_logs:  # the session figures need one session-2 log
        session_subject = args.session_subject or default_session_subject(spec)
    bar = Progress("gaitsym stats: subjects", enabled=not args.quiet, items=True)
    try:
        result = study.compute_study(
            spec,
            phase_source=args.phase_source,
            averaging=args.averaging,
            n_s=args.n_s,
            use_logs=not args.no_logs,
            session_subject=session_subject,
            skip_bad_trials=args.skip_bad_trials,
            progress=bar,
            model=args.model,
            **where,
        )
    except study.BadTrialsError as exc:
        raise InputError(
            f"{exc}\n  rerun with --skip-bad-trials to analyse the other trials (the skipped "
            "ones are listed in stats.json and stats.md)"
        ) from None
    finally:
        bar.close()
    for w in result.warnings:
        sys.stderr.write(f"gaitsym stats: warning: {w}\n")
    for b in result.skipped:
        sys.stderr.write(f"gaitsym stats: skipped ({b.left_out}): {b.line()}\n")
    for line in result.left_out:
        sys.stderr.write(f"gaitsym stats: note: {line}\n")
    return spec, result


def _print_report(args: argparse.Namespace, report) -> None:
    """Table I on stdout in ``--format`` (JSON: the whole report), the significance summary
    after a Markdown table or on stderr (so that stdout stays a clean CSV / LaTeX table)."""
    from gaitsym.analysis import stats

    if args.format == "json":
        sys.stdout.write(report.to_json())
        return
    sys.stdout.write(stats.render_table1(report, fmt=args.format))
    summary = stats.render_significance_summary(report)
    if args.format == "markdown":
        sys.stdout.write("\n" + summary)
    else:
        sys.stderr.write(summary)
    sys.stdout.flush()


def run(args: argparse.Namespace) -> int:
    """Read or compute the values, run the statistics, print Table I, write ``--out`` files."""
    from gaitsym.errors import InputError

    if args.values is None and args.subjects is None and args.manifest is None:
        raise InputError(
            "no input: give --subjects DIR (a study folder, docs/study-layout.md), "
            "--manifest FILE.csv (a table of trials) or --values FILE.csv (columns "
            "subject,condition,metric,value)"
        )

    from gaitsym.analysis import stats

    result = None
    if args.values is None:
        spec, result = _metrics_from_study(args)
        conditions = spec.conditions
        values = stats.validate_values(
            result.values(),
            source=f"metrics of {spec.source}",
            conditions=conditions,
            every_condition=False,
        )
        options = {
            "skipped": result.skipped_records(),
            "notes": result.left_out,
            "every_condition": False,
        }
    else:
        if args.skip_bad_trials:
            raise InputError("--skip-bad-trials needs --subjects or --manifest (trials to skip)")
        conditions = conditions_from_args(args)
        values = stats.read_values_csv(args.values, conditions)
        options = {}

    def report():  # the statistics, and Table I on stdout
        analysed = stats.analyze(values, alpha=args.alpha, conditions=conditions, **options)
        _print_report(args, analysed)
        return analysed

    if args.out is None:
        report()
    else:
        from gaitsym.analysis.outputs import write_outputs

        done = write_outputs(  # the statistics run while the study's figures render
            args.out,
            report,
            result,
            landscape_episodes=args.landscape_episodes,
            jobs=execution(args)["jobs"],
        )
        for note in done.notes:
            sys.stderr.write(f"gaitsym stats: {note}\n")
        sys.stderr.write(
            f"gaitsym stats: wrote {len(done.files)} files to {args.out}: "
            + ", ".join(p.name for p in done.files)
            + "\n"
        )
    if result is not None and result.skipped:
        sys.stderr.write(
            f"gaitsym stats: {len(result.skipped)} trial(s) or value(s) skipped (listed above); "
            "exit code 3: input partly used\n"
        )
        return 3
    return 0
