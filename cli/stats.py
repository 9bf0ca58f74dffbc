"""``gaitsym stats``: Table I, the section IV-E statistics and the results figure.

Argument parsing and printing only; the work is done by :mod:`gaitsym.stats` and
:mod:`gaitsym.plots` (imported inside :func:`run` so ``gaitsym --help`` stays fast).
"""

from __future__ import annotations

import argparse
import sys

FORMATS = ("markdown", "csv", "latex", "json")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``gaitsym stats``."""
    src = parser.add_argument_group("input (one of)")
    src.add_argument(
        "--values",
        metavar="FILE.csv",
        help="long-format CSV with columns subject,condition,metric,value (e.g. metrics "
        "exported from Visual3D); conditions NORMAL, IMPAIRED, ASSISTED_PREDEFINED, "
        "ASSISTED_OPTIMAL; metrics SAP_fle, TAP_fle, SAP_ex, TAP_ex, SI_ROM, SI_TOA, HPI",
    )
    src.add_argument(
        "--subjects",
        metavar="DIR",
        help="study folder (one folder per subject); not available yet: needs the "
        "biomechanics layer",
    )
    parser.add_argument(
        "--format",
        choices=FORMATS,
        default="markdown",
        help="how Table I is printed (default markdown); json prints the full report",
    )
    parser.add_argument(
        "--out",
        metavar="DIR",
        help="also write table1.csv, table1.tex, stats.json, stats.md, values.csv and "
        "table1_bars.png/.pdf into DIR",
    )
    parser.add_argument(
        "--alpha",
        type=float,
        default=0.05,
        help="significance level of the tests and post-hoc pairs (default 0.05)",
    )


def run(args: argparse.Namespace) -> int:
    """Read the values, run the statistics, print Table I and write ``--out`` files."""
    from gaitsym.errors import InputError

    if args.subjects is not None:
        raise InputError(
            "--subjects needs the biomechanics layer (C3D -> hip angles, strides, moments), "
            "which is not available yet; compute the metrics elsewhere and use --values FILE.csv"
        )
    if args.values is None:
        raise InputError(
            "no input: give --values FILE.csv (columns subject,condition,metric,value); "
            "--subjects DIR is not available yet"
        )

    from gaitsym import stats

    values = stats.read_values_csv(args.values)
    report = stats.analyze(values, alpha=args.alpha)

    if args.format == "json":
        sys.stdout.write(report.to_json())
    else:
        sys.stdout.write(stats.render_table1(report.summary, args.format))
        summary = stats.render_significance_summary(report)
        if args.format == "markdown":
            sys.stdout.write("\n" + summary)
        else:  # keep stdout a clean CSV / LaTeX table; the summary goes to stderr
            sys.stderr.write(summary)

    if args.out is not None:
        from pathlib import Path

        from gaitsym import plots

        written = stats.write_report(report, args.out)
        fig = plots.table1_bar_figure(
            report.summary, report.posthoc, report.values, alpha=report.alpha
        )
        written += plots.save_figure(fig, Path(args.out) / "table1_bars")
        sys.stderr.write(
            f"gaitsym stats: wrote {len(written)} files to {args.out}: "
            + ", ".join(p.name for p in written)
            + "\n"
        )
    return 0
