"""Table I and the report as text (the only place numbers are rounded), and the output files."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from gaitsym.analysis.conditions import Conditions, infer_conditions
from gaitsym.analysis.stats.report import (
    DEFAULT_POSTHOC,
    POSTHOC_METHODS,
    SKIPPED_KEYS,
    TEST_KRUSKAL,
    StatsReport,
    _json_scalar,
)
from gaitsym.analysis.stats.values import VALUE_COLUMNS
from gaitsym.errors import InputError
from gaitsym.fileio import output_folder, write_bytes_atomic
from gaitsym.vocabulary import (
    METRIC_DECIMALS,
    METRIC_UNITS,
    METRICS,
    TABLE_FORMATS,
)

_LATEX_HEADERS: dict[str, str] = {
    "SAP_fle": r"SAP$_{fle}$ (deg)",
    "TAP_fle": r"TAP$_{fle}$ (\%)",
    "SAP_ex": r"SAP$_{ex}$ (deg)",
    "TAP_ex": r"TAP$_{ex}$ (\%)",
    "SI_ROM": r"SI$_{ROM}$ (\%)",
    "SI_TOA": r"SI$_{TOA}$",
    "HPI": r"HPI",
}


def metric_header(metric: str) -> str:
    """Plain-text column header of a ``metric`` name (:data:`gaitsym.vocabulary.METRICS`),
    e.g. ``SAP_fle (deg)``."""
    unit = METRIC_UNITS[metric]
    return f"{metric} ({unit})" if unit else metric


def _fmt(x: float, decimals: int) -> str:
    if not math.isfinite(x):
        return "nan"
    text = f"{x:.{decimals}f}"
    if text.startswith("-") and float(text) == 0.0:
        text = text[1:]  # no "-0.00"
    return text


def _cell(rec: pd.Series | None, decimals: int, pm: str) -> str:
    """ "mean ± SD"; "mean (n = 1)" for a single subject; "n/a" without values."""
    if rec is None or int(rec["n"]) == 0 or not math.isfinite(float(rec["mean"])):
        return "n/a"
    mean = _fmt(float(rec["mean"]), decimals)
    if int(rec["n"]) < 2:
        return f"{mean} (n = {int(rec['n'])})"
    return f"{mean}{pm}{_fmt(float(rec['sd']), decimals)}"


def _n_column(summary: pd.DataFrame, conds: Conditions) -> list[str] | None:
    """The n of each condition when the group sizes differ (None when they are all equal):
    one number, or min-max when the metrics of a condition differ."""
    if summary["n"].nunique() <= 1:
        return None
    out = []
    for cond in conds:
        ns = summary.loc[summary["condition"] == cond, "n"].astype(int)
        lo, hi = (int(ns.min()), int(ns.max())) if len(ns) else (0, 0)
        out.append(str(lo) if lo == hi else f"{lo}-{hi}")
    return out


def _cells(summary: pd.DataFrame, pm: str, conds: Conditions) -> tuple[list[str], list[list[str]]]:
    metrics = [m for m in METRICS if (summary["metric"] == m).any()]
    index = summary.set_index(["condition", "metric"])
    rows = []
    for cond in conds:
        row = []
        for m in metrics:
            rec = index.loc[(cond, m)] if (cond, m) in index.index else None
            row.append(_cell(rec, METRIC_DECIMALS[m], pm))
        rows.append(row)
    return metrics, rows


def _summary_and_conditions(
    table: pd.DataFrame | StatsReport, conditions: Conditions | None
) -> tuple[pd.DataFrame, Conditions]:
    if isinstance(table, StatsReport):
        return table.summary, conditions or table.conditions
    return table, conditions or infer_conditions(table["condition"])


def render_table1(
    summary: pd.DataFrame | StatsReport,
    *,
    fmt: str = "markdown",
    conditions: Conditions | None = None,
) -> str:
    """Table I (rows = conditions, columns = metrics, cells "mean ± SD") as text.

    ``summary``: :attr:`StatsReport.summary` (or the report itself, whose conditions are then
    used). ``conditions``: the rows' order and labels (default: the report's; for a bare
    summary the paper's four when its conditions are theirs, else the summary's order with
    the names as labels). ``fmt`` is ``markdown``, ``csv``, ``latex`` (booktabs) or ``json``
    (the ``table`` records only; the full report is :meth:`StatsReport.to_json`). Decimals
    follow the paper (:data:`gaitsym.vocabulary.METRIC_DECIMALS`). When the group sizes differ, an ``n`` column
    follows the condition; a condition with one subject shows "mean (n = 1)", one without
    values "n/a".
    """
    summary, conds = _summary_and_conditions(summary, conditions)
    if fmt not in TABLE_FORMATS:
        raise InputError(
            f"unknown table format {fmt!r}; expected one of {', '.join(TABLE_FORMATS)}"
        )
    if fmt == "json":
        recs = [
            {k: _json_scalar(v) for k, v in r.items()}
            for r in summary.loc[:, ["condition", "metric", "mean", "sd", "n", "sem"]].to_dict(
                "records"
            )
        ]
        return json.dumps({"table": recs}, indent=2, ensure_ascii=False, allow_nan=False) + "\n"
    n_col = _n_column(summary, conds)
    n_head = [] if n_col is None else ["n"]

    def n_cell(i: int) -> list[str]:
        return [] if n_col is None else [n_col[i]]

    if fmt == "latex":
        metrics, rows = _cells(summary, r" $\pm$ ", conds)
        lines = [
            r"\begin{tabular}{" + "c" * (len(metrics) + 1 + len(n_head)) + "}",
            r"\toprule",
            " & ".join(["Experimental Conditions"] + n_head + [_LATEX_HEADERS[m] for m in metrics])
            + r" \\",
            r"\midrule",
        ]
        for i, (cond, row) in enumerate(zip(conds, rows)):
            lines.append(" & ".join([_latex_text(conds.label(cond))] + n_cell(i) + row) + r" \\")
        lines += [r"\bottomrule", r"\end{tabular}"]
        return "\n".join(lines) + "\n"
    metrics, rows = _cells(summary, " ± ", conds)
    header = ["Experimental Conditions"] + n_head + [metric_header(m) for m in metrics]
    labelled = [[conds.label(c)] + n_cell(i) + r for i, (c, r) in enumerate(zip(conds, rows))]
    if fmt == "csv":
        import csv
        import io

        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(labelled)
        return buf.getvalue()
    widths = [max(len(r[i]) for r in [header] + labelled) for i in range(len(header))]

    def line(cells: Sequence[str]) -> str:
        return "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths)) + " |"

    out = [line(header), "|" + "|".join("-" * (w + 2) for w in widths) + "|"]
    out += [line(r) for r in labelled]
    return "\n".join(out) + "\n"


_LATEX_SPECIAL = {
    "\\": r"\textbackslash{}",
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
}


def _latex_text(text: str) -> str:
    """``text`` with LaTeX's special characters escaped (a label is plain text)."""
    return "".join(_LATEX_SPECIAL.get(ch, ch) for ch in text)


def _p(p: float) -> str:
    if not math.isfinite(p):
        return "n/a"
    return f"{p:.3g}" if p >= 1e-4 else f"{p:.2e}"


def _n_text(report: StatsReport, metric: str) -> str:
    """ "; n = A 5, B 4, C 5" when the tested group sizes of ``metric`` differ, else ""."""
    n = report.n_per_condition(metric)
    left = set(report.excluded.loc[report.excluded["metric"] == metric, "condition"])
    tested = {c: v for c, v in n.items() if c not in left}
    if len(set(tested.values())) <= 1:
        return ""
    return "; n = " + ", ".join(f"{c} {v}" for c, v in tested.items())


def _left_out_text(report: StatsReport, metric: str) -> str:
    sel = report.excluded[report.excluded["metric"] == metric]
    if sel.empty:
        return ""
    return "; left out: " + ", ".join(f"{r.condition} ({r.reason})" for r in sel.itertuples())


def render_significance_summary(report: StatsReport, method: str = DEFAULT_POSTHOC) -> str:
    """One line per metric of ``report`` (:class:`StatsReport`): Kruskal-Wallis H, p and the
    pairs the post-hoc ``method`` (default :data:`DEFAULT_POSTHOC`) flags significant (with the n per condition when they differ and the conditions left out of the tests)."""
    lines = [f"Significance (alpha = {report.alpha:g}; Kruskal-Wallis, post-hoc {method}):"]
    kw = report.tests[report.tests["test"] == TEST_KRUSKAL].set_index("metric")
    for m in report.metrics:
        r = kw.loc[m]
        pairs = report.significant_pairs(m, method)
        df = f"{int(r['df'])}" if math.isfinite(float(r["df"])) else "-"
        head = f"  {m}: H({df}) = {_fmt(float(r['statistic']), 2)}, p = {_p(float(r['p']))}"
        tail = _n_text(report, m) + _left_out_text(report, m)
        if not math.isfinite(float(r["p"])):
            lines.append(f"{head}; {r['note']}{tail}")
        elif not r["significant"]:
            lines.append(f"{head}; not significant, no post-hoc pairs{tail}")
        elif not pairs:
            lines.append(f"{head}; no pair significant{tail}")
        else:
            lines.append(
                f"{head}; " + ", ".join(f"{a} vs {b} (p = {_p(p)})" for a, b, p in pairs) + tail
            )
    return "\n".join(lines) + "\n"


def render_design(report: StatsReport) -> str:
    """The conditions (order, labels, reference), n per condition and the complete subjects
    of a ``report`` (:class:`StatsReport`), as Markdown lines."""
    conds = report.conditions
    n = report.n_per_condition()
    out = ["| condition | label | subjects (n) | |", "|---|---|---|---|"]
    for c in conds:
        ref = "HPI reference" if c == conds.reference else ""
        out.append(f"| {c} | {conds.label(c)} | {n[c]} | {ref} |")
    fr = report.tests[report.tests["test"] != TEST_KRUSKAL]
    if len(fr):
        complete = sorted({int(x) for x in fr["n"]})
        subjects = report.values["subject"].nunique()
        out += [
            "",
            f"Subjects: {subjects}; complete subjects (every tested condition, used by "
            f"friedman, nemenyi and wilcoxon-holm): {'/'.join(map(str, complete))}.",
        ]
    return "\n".join(out) + "\n"


def render_report_markdown(report: StatsReport) -> str:
    """The full readable ``report`` (:class:`StatsReport`) as Markdown: the design (conditions, n), Table I, every test (statistic,
    df, p, effect size), every post-hoc p of every method, what was left out, and the notes."""
    out = ["# gaitsym stats report", "", "## Conditions", "", render_design(report)]
    out += ["## Table I (mean ± SD, SD with ddof = 1)", ""]
    out.append(render_table1(report, fmt="markdown"))
    out += ["## Omnibus tests", ""]
    out.append("| metric | test | statistic | df | p | n | k | effect size | significant | note |")
    out.append("|---|---|---|---|---|---|---|---|---|---|")
    for r in report.tests.itertuples():
        out.append(
            f"| {r.metric} | {r.test} | {r.statistic_name} = {_fmt(r.statistic, 4)} | "
            f"{_fmt(r.df, 0)} | {_p(r.p)} | {r.n} | {r.k} | {r.effect_size_name} = "
            f"{_fmt(r.effect_size, 3)} | {'yes' if r.significant else 'no'} | {r.note} |"
        )
    if len(report.excluded):
        out += ["", "## Conditions left out of the tests", ""]
        out.append("| metric | condition | n | reason |")
        out.append("|---|---|---|---|")
        for x in report.excluded.itertuples():
            out.append(f"| {x.metric} | {x.condition} | {x.n} | {x.reason} |")
    out += ["", "## Post-hoc comparisons", ""]
    for method in POSTHOC_METHODS:
        sel = report.posthoc[report.posthoc["method"] == method]
        if sel.empty:
            continue
        out += [f"### {method}", ""]
        out.append("| metric | a | b | statistic | diff | p | effect size | significant |")
        out.append("|---|---|---|---|---|---|---|---|")
        for r in sel.itertuples():
            eff = f"{r.effect_size_name} = {_fmt(r.effect_size, 3)}" if r.effect_size_name else ""
            out.append(
                f"| {r.metric} | {r.a} | {r.b} | {r.statistic_name} = {_fmt(r.statistic, 4)} | "
                f"{r.diff_name} = {_fmt(r.diff, 4)} | {_p(r.p)} | {eff} | "
                f"{'yes' if r.significant else 'no'} |"
            )
        out.append("")
    if report.skipped:
        out += ["## Skipped (left out before the statistics)", ""]
        out.append("| subject | condition | trial | left out | reason |")
        out.append("|---|---|---|---|---|")
        for e in report.skipped:
            cells = [str(e.get(k, "")).replace("|", "\\|") for k in SKIPPED_KEYS]
            out.append("| " + " | ".join(cells) + " |")
        out.append("")
    out += ["## Notes", ""] + [f"- {n}" for n in report.notes]
    return "\n".join(out) + "\n"


def render_values_csv(values: pd.DataFrame) -> str:
    """Per-subject ``values`` (long format: subject, condition, metric, value) as CSV text
    that :func:`~gaitsym.analysis.stats.values.read_values_csv` reads back (floats written
    with round-trip precision)."""
    return values.loc[:, list(VALUE_COLUMNS)].to_csv(
        index=False, lineterminator="\n", float_format="%.17g"
    )


REPORT_FILES: tuple[str, ...] = ("table1.csv", "table1.tex", "stats.json", "stats.md", "values.csv")
"""The text files :func:`write_report` writes (the figure is written by gaitsym.analysis.plots)."""


def write_report(report: StatsReport, out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write :data:`REPORT_FILES` of ``report`` (:class:`StatsReport`) into ``out_dir``
    (created if needed), each atomically; returns their paths."""
    out = output_folder(out_dir, option="out")
    texts = {
        "table1.csv": render_table1(report, fmt="csv"),
        "table1.tex": render_table1(report, fmt="latex"),
        "stats.json": report.to_json(),
        "stats.md": render_report_markdown(report),
        "values.csv": render_values_csv(report.values),
    }
    return [write_bytes_atomic(out / name, texts[name].encode("utf-8")) for name in REPORT_FILES]
