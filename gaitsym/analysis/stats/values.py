"""The long-format input of the statistics: validation and reading from CSV."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from gaitsym.analysis.conditions import DEFAULT_CONDITIONS, Conditions
from gaitsym.errors import InputError
from gaitsym.vocabulary import METRICS

VALUE_COLUMNS: tuple[str, ...] = ("subject", "condition", "metric", "value")
"""The columns of the long-format input."""


def _group_lines(where: Sequence[str]) -> str:
    shown = list(where[:20])
    more = len(where) - len(shown)
    return ", ".join(shown) + (f" and {more} more" if more > 0 else "")


def validate_values(
    values: pd.DataFrame,
    source: str = "values",
    conditions: Conditions | None = None,
    *,
    every_condition: bool = True,
) -> pd.DataFrame:
    """Check a long-format table and return a clean copy.

    ``values``: the table; ``source``: what to call it in messages (a file name; default
    ``"values"``).

    Every problem is collected and raised at once as one :class:`InputError`: missing
    columns, empty subject names, condition names not among ``conditions`` (default: the
    paper's four, :data:`~gaitsym.analysis.conditions.DEFAULT_CONDITIONS`), unknown metric
    names, non-numeric or non-finite values and duplicated (subject, condition, metric) rows.
    With ``every_condition`` (default) a declared condition without any value is a problem too
    (a design that does not match the data). Unbalanced data are valid: a subject may lack a
    condition, and a condition with fewer than two subjects of a metric is reported and left
    out of that metric's tests by :func:`~gaitsym.analysis.stats.analyze`.

    Rows are located by ``values.index`` (``read_values_csv`` sets it to the file's line
    numbers). Returns columns ``subject`` (str), ``condition`` (str), ``metric`` (str),
    ``value`` (float64), sorted by metric (Table I order), condition (the declared order) and
    subject.
    """
    conds = DEFAULT_CONDITIONS if conditions is None else conditions
    if not isinstance(values, pd.DataFrame):
        raise InputError(f"{source}: expected a pandas DataFrame, found {type(values).__name__}")
    missing_cols = [c for c in VALUE_COLUMNS if c not in values.columns]
    if missing_cols:
        raise InputError(
            f"{source}: missing column(s) {', '.join(missing_cols)}; expected the long format "
            f"with columns {', '.join(VALUE_COLUMNS)}, found {', '.join(map(str, values.columns))}"
        )
    if len(values) == 0:
        raise InputError(f"{source}: no rows; expected one row per subject, condition and metric")

    where = "line" if values.attrs.get("index_is_line") else "row"
    frame = values.loc[:, list(VALUE_COLUMNS)].copy()
    for col in ("subject", "condition", "metric"):
        frame[col] = frame[col].map(lambda x: "" if pd.isna(x) else str(x).strip())
    raw_value = frame["value"]
    numeric = pd.to_numeric(
        raw_value.map(lambda x: x.strip() if isinstance(x, str) else x), errors="coerce"
    ).astype("float64")

    problems: list[str] = []

    def collect(mask: pd.Series, text: str, hint: str = "") -> None:
        if mask.any():
            rows = [f"{where} {i}" for i in frame.index[mask.to_numpy()]]
            problems.append(f"{text} on {_group_lines(rows)}{hint}")

    for col in ("subject", "condition", "metric"):
        collect(frame[col] == "", f"empty {col}")
    for name in sorted(set(frame["condition"]) - set(conds.order) - {""}):
        collect(
            frame["condition"] == name,
            f"unknown condition {name!r}",
            f" (the conditions are {', '.join(conds.order)}; declare the study's own)",
        )
    for name in sorted(set(frame["metric"]) - set(METRICS) - {""}):
        collect(
            frame["metric"] == name,
            f"unknown metric {name!r}",
            f" (expected one of {', '.join(METRICS)})",
        )
    if every_condition:
        absent = [c for c in conds if not (frame["condition"] == c).any()]
        if absent:
            problems.append(
                f"no values for the declared condition(s) {', '.join(absent)} (the conditions "
                f"are {', '.join(conds)}; declare the conditions the data have)"
            )
    bad_value = ~np.isfinite(numeric.to_numpy())
    if bad_value.any():
        shown = [f"{where} {i} ({raw_value.loc[i]!r})" for i in frame.index[bad_value]]
        problems.append(f"value is not a finite number on {_group_lines(shown)}")
    dup = frame.duplicated(subset=["subject", "condition", "metric"], keep=False)
    if dup.any():
        for (subj, cond, met), grp in frame[dup].groupby(
            ["subject", "condition", "metric"], sort=True
        ):
            rows = [f"{where} {i}" for i in grp.index]
            problems.append(
                f"duplicate value for subject {subj!r}, {cond}, {met} on {_group_lines(rows)}"
            )

    if problems:
        noun = "problem" if len(problems) == 1 else "problems"
        raise InputError(
            f"{source}: {len(problems)} {noun}: "
            + "; ".join(problems)
            + "; fix the values and rerun"
        )

    frame["value"] = numeric
    frame["_c"] = frame["condition"].map(conds.index)
    frame["_m"] = frame["metric"].map(METRICS.index)
    frame = frame.sort_values(["_m", "_c", "subject"], kind="mergesort")
    return frame.drop(columns=["_c", "_m"]).reset_index(drop=True)


def read_values_csv(
    path: str | os.PathLike[str], conditions: Conditions | None = None
) -> pd.DataFrame:
    """Read and validate a long-format CSV (``subject,condition,metric,value``) at ``path``.

    Problems are reported with the file's line numbers (the header is line 1). Extra
    columns are ignored. ``conditions``: as in :func:`validate_values`. Returns what
    :func:`validate_values` returns.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(
            f"{path}: no such file; expected a CSV with columns {', '.join(VALUE_COLUMNS)}"
        )
    try:
        frame = pd.read_csv(
            path,
            dtype=str,
            keep_default_na=False,
            skip_blank_lines=False,
            encoding="utf-8-sig",
        )
    except pd.errors.EmptyDataError:
        raise InputError(
            f"{path}: the file is empty; expected a header {','.join(VALUE_COLUMNS)} and rows"
        ) from None
    except (pd.errors.ParserError, UnicodeDecodeError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"{path}: not a readable CSV ({first}); save it as UTF-8 CSV") from None
    frame.columns = [str(c).strip().lower() for c in frame.columns]  # "Subject" is fine too
    frame.index = frame.index + 2  # header is line 1
    blank = (frame.apply(lambda col: col.str.strip()) == "").all(axis=1)
    frame = frame[~blank]
    frame.attrs["index_is_line"] = True
    return validate_values(frame, source=str(path), conditions=conditions)
