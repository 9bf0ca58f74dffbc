"""The analysis of section IV-E per metric, and the report object it returns."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from gaitsym._display import html_summary, short_repr
from gaitsym.analysis.conditions import DEFAULT_CONDITIONS, Conditions
from gaitsym.analysis.stats._pingouin import _get, _pingouin_call
from gaitsym.analysis.stats.rank_tests import nemenyi_friedman, tukey_kramer_ranks
from gaitsym.analysis.stats.values import VALUE_COLUMNS, validate_values
from gaitsym.errors import InputError
from gaitsym.vocabulary import METRIC_DECIMALS, METRIC_UNITS, METRICS

METHOD_TUKEY_KRAMER_RANKS = "tukey-kramer-ranks"
METHOD_TUKEY_HSD = "tukey-hsd"
METHOD_NEMENYI = "nemenyi"
METHOD_WILCOXON_HOLM = "wilcoxon-holm"
DEFAULT_POSTHOC = METHOD_TUKEY_KRAMER_RANKS
POSTHOC_METHODS: tuple[str, ...] = (
    METHOD_TUKEY_KRAMER_RANKS,
    METHOD_TUKEY_HSD,
    METHOD_NEMENYI,
    METHOD_WILCOXON_HOLM,
)
TEST_KRUSKAL = "kruskal"
TEST_FRIEDMAN = "friedman"
POSTHOC_FAMILY: dict[str, str] = {
    METHOD_TUKEY_KRAMER_RANKS: TEST_KRUSKAL,
    METHOD_TUKEY_HSD: TEST_KRUSKAL,
    METHOD_NEMENYI: TEST_FRIEDMAN,
    METHOD_WILCOXON_HOLM: TEST_FRIEDMAN,
}
"""The omnibus test whose family each post-hoc method belongs to."""

JSON_SCHEMA = "gaitsym.stats/1"
"""Identifier of the JSON report layout (docs/statistics.md, "JSON interface")."""

EXCLUDED_COLUMNS: tuple[str, ...] = ("metric", "condition", "n", "reason")
"""Columns of :attr:`StatsReport.excluded`: a condition left out of a metric's tests."""

SKIPPED_KEYS: tuple[str, ...] = ("subject", "condition", "trial", "left_out", "reason")
"""Keys of each :attr:`StatsReport.skipped` entry (a trial or value the study left out)."""

MIN_GROUP_SIZE = 2
"""A condition needs this many subjects of a metric to enter that metric's tests (the SD
with ddof = 1 and the rank tests need two)."""


TEST_TABLE_COLUMNS = (
    "metric",
    "unit",
    "family",
    "method",
    "a",
    "b",
    "statistic",
    "statistic_name",
    "df",
    "p",
    "n",
    "k",
    "diff",
    "diff_name",
    "effect_size",
    "effect_size_name",
    "significant",
    "note",
)
"""Columns of ``StatsReport.to_pandas("tests")`` (docs/statistics.md)."""


@dataclass(frozen=True)
class StatsReport:
    """Everything ``gaitsym stats`` reports; full precision, rounded only when rendered.

    Attributes:

    - ``values``: long-format input after validation (subject, condition, metric, value).
    - ``summary``: metric, condition, n, mean, sd (ddof = 1), sem.
    - ``tests``: metric, test (``kruskal`` or ``friedman``), statistic, statistic_name, df, p,
      n, effect_size, effect_size_name, significant (p < alpha), note.
    - ``posthoc``: metric, method, a, b, statistic, statistic_name, diff, diff_name, p,
      effect_size, effect_size_name, significant (p < alpha and the omnibus test of the
      method's family, :data:`POSTHOC_FAMILY`, has p < alpha).
    - ``alpha``: the significance level.
    - ``notes``: plain-language caveats that belong with the numbers.
    - ``conditions``: the conditions, their order, labels and HPI reference.
    - ``excluded``: :data:`EXCLUDED_COLUMNS`: conditions left out of a metric's tests and why
      (fewer than :data:`MIN_GROUP_SIZE` subjects).
    - ``skipped``: what the study left out before the statistics (:data:`SKIPPED_KEYS`), e.g.
      the trials skipped because they could not be analysed.
    """

    values: pd.DataFrame
    summary: pd.DataFrame
    tests: pd.DataFrame
    posthoc: pd.DataFrame
    alpha: float
    notes: tuple[str, ...]
    conditions: Conditions = DEFAULT_CONDITIONS
    excluded: pd.DataFrame = field(
        default_factory=lambda: pd.DataFrame(columns=list(EXCLUDED_COLUMNS))
    )
    skipped: tuple[Mapping[str, str], ...] = ()

    def n_per_condition(self, metric: str | None = None) -> dict[str, int]:
        """Subjects per condition (of ``metric``; of any metric when None), declared order."""
        v = self.values if metric is None else self.values[self.values["metric"] == metric]
        counts = v.groupby("condition")["subject"].nunique()
        return {c: int(counts.get(c, 0)) for c in self.conditions}

    @property
    def metrics(self) -> tuple[str, ...]:
        """Metrics present, in Table I order."""
        present = set(self.summary["metric"])
        return tuple(m for m in METRICS if m in present)

    def significant_pairs(
        self, metric: str, method: str = DEFAULT_POSTHOC
    ) -> list[tuple[str, str, float]]:
        """(a, b, p) of the pairs flagged significant for ``metric`` by ``method``."""
        sel = self.posthoc[
            (self.posthoc["metric"] == metric)
            & (self.posthoc["method"] == method)
            & self.posthoc["significant"]
        ]
        return [(r.a, r.b, float(r.p)) for r in sel.itertuples()]

    def to_dict(self) -> dict[str, Any]:
        """The stable JSON interface (schema :data:`JSON_SCHEMA`; docs/statistics.md)."""
        import pingouin
        import scipy

        def records(frame: pd.DataFrame, cols: Sequence[str]) -> list[dict[str, Any]]:
            out = []
            for row in frame.loc[:, list(cols)].itertuples(index=False):
                out.append({c: _json_scalar(v) for c, v in zip(cols, row)})
            return out

        n_all = self.n_per_condition()
        return {
            "schema": JSON_SCHEMA,
            "alpha": self.alpha,
            "default_posthoc": DEFAULT_POSTHOC,
            "conditions": [
                {
                    "name": c,
                    "label": self.conditions.label(c),
                    "reference": c == self.conditions.reference,
                    "n": n_all[c],
                }
                for c in self.conditions
            ],
            "reference": self.conditions.reference,
            "metrics": [
                {"name": m, "unit": METRIC_UNITS[m], "decimals": METRIC_DECIMALS[m]}
                for m in self.metrics
            ],
            "table": records(self.summary, ["condition", "metric", "mean", "sd", "n", "sem"]),
            "tests": records(
                self.tests,
                [
                    "metric",
                    "test",
                    "statistic",
                    "statistic_name",
                    "df",
                    "p",
                    "n",
                    "k",
                    "effect_size",
                    "effect_size_name",
                    "significant",
                    "note",
                ],
            ),
            "posthoc": records(
                self.posthoc,
                [
                    "metric",
                    "a",
                    "b",
                    "method",
                    "p",
                    "statistic",
                    "statistic_name",
                    "diff",
                    "diff_name",
                    "effect_size",
                    "effect_size_name",
                    "significant",
                ],
            ),
            "values": records(self.values, list(VALUE_COLUMNS)),
            "excluded": records(self.excluded, list(EXCLUDED_COLUMNS)),
            "skipped": [{k: str(e.get(k, "")) for k in SKIPPED_KEYS} for e in self.skipped],
            "notes": list(self.notes),
            "software": {"pingouin": pingouin.__version__, "scipy": scipy.__version__},
        }

    def to_json(self) -> str:
        """:meth:`to_dict` as deterministic, indented JSON text (NaN -> null)."""
        return json.dumps(self.to_dict(), indent=2, ensure_ascii=False, allow_nan=False) + "\n"

    def to_pandas(self, table: str = "tests") -> pd.DataFrame:
        """The report in long format (docs/statistics.md, "The report as a table").

        Parameters
        ----------
        table
            ``"tests"``: one row per test, columns :data:`TEST_TABLE_COLUMNS`: the omnibus
            test of each metric (``family`` ``omnibus``, ``method`` ``kruskal`` or
            ``friedman``, ``a`` and ``b`` empty) and each post-hoc comparison (``family``
            ``posthoc``, ``method`` one of :data:`POSTHOC_METHODS`, the pair ``a``, ``b``);
            the numbers are those of :attr:`tests` and :attr:`posthoc` (and of
            stats.json's ``tests`` and ``posthoc``). ``"summary"``: one row per metric and
            condition: ``metric, unit, condition, n, mean, sd, sem``. ``"values"``: the
            input, ``subject, condition, metric, value, unit``.
        """
        units = {m: METRIC_UNITS.get(m, "") for m in self.values["metric"].unique()}
        if table == "summary":
            out = self.summary.loc[:, ["metric", "condition", "n", "mean", "sd", "sem"]].copy()
            out.insert(1, "unit", out["metric"].map(units).fillna(""))
            return out.reset_index(drop=True)
        if table == "values":
            out = self.values.loc[:, list(VALUE_COLUMNS)].copy()
            out["unit"] = out["metric"].map(units).fillna("")
            return out.reset_index(drop=True)
        if table != "tests":
            raise InputError(
                f"table {table!r}: expected 'tests', 'summary' or 'values'", option="table"
            )
        omnibus = self.tests.rename(columns={"test": "method"}).assign(
            family="omnibus", a="", b="", diff=math.nan, diff_name=""
        )
        pairs = self.posthoc.assign(family="posthoc", df=math.nan, n=math.nan, k=math.nan, note="")
        cols = [c for c in TEST_TABLE_COLUMNS if c != "unit"]
        out = pd.concat([omnibus.loc[:, cols], pairs.loc[:, cols]], ignore_index=True)
        out["unit"] = out["metric"].map(units).fillna("")
        out = out.astype({"n": "Int64", "k": "Int64"})  # <NA> for a post-hoc pair
        return out.loc[:, list(TEST_TABLE_COLUMNS)]

    def _summary(self) -> list[tuple[str, Any]]:
        n = self.n_per_condition()
        items: list[tuple[str, Any]] = [
            ("metrics", len(self.metrics)),
            ("n", "/".join(str(n[c]) for c in self.conditions)),
            ("alpha", self.alpha),
        ]
        kruskal = self.tests[self.tests["test"] == TEST_KRUSKAL].set_index("metric")["p"]
        for m in self.metrics:
            if m in kruskal.index:
                items.append((f"kruskal_p_{m}", float(kruskal[m])))
        return items

    def __repr__(self) -> str:
        return short_repr("StatsReport", self._summary())

    def _repr_html_(self) -> str:
        cols = ["metric", "test", "statistic", "df", "p", "effect_size", "significant"]
        tables = [
            ("omnibus tests", self.tests.loc[:, cols]),
            ("mean and SD per condition", self.to_pandas("summary")),
        ]
        return html_summary("StatsReport", self._summary(), tables, self.notes, max_rows=40)


def _json_scalar(v: Any) -> Any:
    if v is None:
        return None
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        f = float(v)
        return f if math.isfinite(f) else None
    if isinstance(v, str):
        return v
    if pd.isna(v):
        return None
    return v


def describe(values: pd.DataFrame, conditions: Conditions | None = None) -> pd.DataFrame:
    """Mean, SD (ddof = 1), n and SEM per metric and condition of validated ``values`` (the
    long format of :func:`validate_values`).

    One row per metric present and every condition of ``conditions`` (default: the paper's
    four), in Table I order and the declared order; a condition without values has n = 0 and
    NaN statistics, one with a single value NaN SD and SEM.
    """
    conds = DEFAULT_CONDITIONS if conditions is None else conditions
    rows = []
    for metric in [m for m in METRICS if (values["metric"] == m).any()]:
        sub = values[values["metric"] == metric]
        for cond in conds:
            v = sub.loc[sub["condition"] == cond, "value"].to_numpy(dtype=float)
            n = int(v.size)
            mean = float(np.mean(v)) if n else math.nan
            sd = float(np.std(v, ddof=1)) if n >= 2 else math.nan
            rows.append(
                {
                    "metric": metric,
                    "condition": cond,
                    "n": n,
                    "mean": mean,
                    "sd": sd,
                    "sem": sd / math.sqrt(n) if n >= 2 else math.nan,
                }
            )
    return pd.DataFrame(rows, columns=["metric", "condition", "n", "mean", "sd", "sem"])


_WILCOXON_NOTE = (
    "With n = {n} paired subjects the smallest two-sided p an exact Wilcoxon signed-rank "
    "test can give is 2 / 2^{n} = {pmin:.4g}{suffix}"
)


def _names(items: Sequence[str], limit: int = 8) -> str:
    shown = list(items[:limit])
    more = len(items) - len(shown)
    return ", ".join(shown) + (f" and {more} more" if more > 0 else "")


def _test_row(
    metric: str,
    test: str,
    statistic: float,
    df: float,
    p: float,
    n: int,
    k: int,
    effect: float,
    alpha: float,
    note: str,
) -> dict[str, Any]:
    kruskal = test == TEST_KRUSKAL
    return {
        "metric": metric,
        "test": test,
        "statistic": statistic,
        "statistic_name": "H" if kruskal else "chi2",
        "df": float(df),
        "p": p,
        "n": n,
        "k": k,
        "effect_size": effect,
        "effect_size_name": "eta2_H" if kruskal else "kendall_w",
        "significant": bool(math.isfinite(p) and p < alpha),
        "note": note,
    }


def _pairs(names: Sequence[str]) -> list[tuple[str, str]]:
    return [(a, b) for i, a in enumerate(names) for b in names[i + 1 :]]


def _metric_tests(
    sub: pd.DataFrame, metric: str, alpha: float, conds: Conditions
) -> tuple[list[dict[str, Any]], list[dict[str, Any]], list[dict[str, Any]]]:
    """Tests, post-hocs and left-out conditions of one metric (validated rows of it).

    Conditions with fewer than :data:`MIN_GROUP_SIZE` subjects are left out (and returned
    with the reason); the tests run on the others when at least two remain."""
    tests: list[dict[str, Any]] = []
    posthoc: list[dict[str, Any]] = []
    counts = sub.groupby("condition")["subject"].nunique()
    n_of = {c: int(counts.get(c, 0)) for c in conds}
    tested = [c for c in conds if n_of[c] >= MIN_GROUP_SIZE]
    excluded = [
        {
            "metric": metric,
            "condition": c,
            "n": n_of[c],
            "reason": "no values"
            if n_of[c] == 0
            else f"{n_of[c]} subject; the SD and the tests need at least {MIN_GROUP_SIZE}",
        }
        for c in conds
        if c not in tested
    ]
    k = len(tested)
    if k < 2:
        note = (
            f"fewer than 2 conditions with at least {MIN_GROUP_SIZE} subjects "
            f"({_names(tested) or 'none'}): no test"
        )
        nan = float("nan")
        tests.append(_test_row(metric, TEST_KRUSKAL, nan, nan, nan, 0, k, nan, alpha, note))
        tests.append(_test_row(metric, TEST_FRIEDMAN, nan, nan, nan, 0, k, nan, alpha, note))
        return tests, posthoc, excluded
    sub = sub[sub["condition"].isin(tested)]

    # ---- Kruskal-Wallis (between conditions, as in the paper; any group sizes) ----
    n_total = len(sub)
    if sub["value"].nunique() == 1:
        h, df_h, p_h = float("nan"), k - 1, float("nan")
        note_h = "all values identical: Kruskal-Wallis is undefined"
    else:
        kw = _pingouin_call("kruskal", data=sub, dv="value", between="condition")
        h, df_h, p_h = float(kw["H"].iloc[0]), int(kw["ddof1"].iloc[0]), float(kw["p_unc"].iloc[0])
        note_h = ""
    eta2 = (h - k + 1) / (n_total - k) if n_total > k and math.isfinite(h) else float("nan")
    tests.append(_test_row(metric, TEST_KRUSKAL, h, df_h, p_h, n_total, k, eta2, alpha, note_h))
    kw_sig = tests[-1]["significant"]

    groups = {c: sub.loc[sub["condition"] == c, "value"].to_numpy() for c in tested}
    for r in tukey_kramer_ranks(groups).itertuples():
        posthoc.append(
            {
                "metric": metric,
                "method": METHOD_TUKEY_KRAMER_RANKS,
                "a": r.a,
                "b": r.b,
                "statistic": r.q,
                "statistic_name": "q",
                "diff": r.diff,
                "diff_name": "mean_rank_diff",
                "p": r.p,
                "effect_size": float("nan"),
                "effect_size_name": "",
                "family_significant": kw_sig,
            }
        )

    tukey = _pingouin_call("pairwise_tukey", data=sub, dv="value", between="condition")
    by_pair = {(str(r["A"]), str(r["B"])): r for _, r in tukey.iterrows()}
    for a, b in _pairs(tested):
        if (a, b) in by_pair:
            r, sign = by_pair[(a, b)], 1.0
        else:
            r, sign = by_pair[(b, a)], -1.0
        posthoc.append(
            {
                "metric": metric,
                "method": METHOD_TUKEY_HSD,
                "a": a,
                "b": b,
                "statistic": sign * _get(r, "T"),
                "statistic_name": "T",
                "diff": sign * _get(r, "diff"),
                "diff_name": "mean_diff",
                "p": _get(r, "p_tukey"),
                "effect_size": sign * _get(r, "hedges"),
                "effect_size_name": "hedges_g",
                "family_significant": kw_sig,
            }
        )

    # ---- Friedman (repeated measures sensitivity analysis; complete subjects only) ----
    wide = sub.pivot(index="subject", columns="condition", values="value")
    wide = wide.reindex(columns=list(tested))
    incomplete = [str(s) for s in wide.index[wide.isna().any(axis=1)]]
    wide = wide.dropna()
    n_rm = len(wide)
    fr_note = (
        f"complete subjects only: {n_rm} of {n_rm + len(incomplete)} have all {k} conditions "
        f"({_names(incomplete)} left out)"
        if incomplete
        else ""
    )
    if n_rm >= 2:
        long_rm = wide.reset_index().melt(
            id_vars="subject", var_name="condition", value_name="value"
        )
        fr = _pingouin_call(
            "friedman", data=long_rm, dv="value", within="condition", subject="subject"
        )
        q_stat, df_q = float(fr["Q"].iloc[0]), float(fr["ddof1"].iloc[0])
        p_q, w = float(fr["p_unc"].iloc[0]), float(fr["W"].iloc[0])
        if not math.isfinite(q_stat):
            p_q = float("nan")
            fr_note = "; ".join(filter(None, [fr_note, "every subject tied across conditions"]))
    else:
        q_stat, df_q, p_q, w = float("nan"), float(k - 1), float("nan"), float("nan")
        fr_note = "; ".join(filter(None, [fr_note, "fewer than 2 complete subjects"]))
    tests.append(_test_row(metric, TEST_FRIEDMAN, q_stat, df_q, p_q, n_rm, k, w, alpha, fr_note))
    fr_sig = tests[-1]["significant"]
    if n_rm >= 2:
        for r in nemenyi_friedman(wide).itertuples():
            posthoc.append(
                {
                    "metric": metric,
                    "method": METHOD_NEMENYI,
                    "a": r.a,
                    "b": r.b,
                    "statistic": r.q,
                    "statistic_name": "q",
                    "diff": r.diff,
                    "diff_name": "mean_rank_diff",
                    "p": r.p,
                    "effect_size": float("nan"),
                    "effect_size_name": "",
                    "family_significant": fr_sig,
                }
            )
        long_rm["condition"] = pd.Categorical(long_rm["condition"], categories=list(tested))
        wx = _pingouin_call(
            "pairwise_tests",
            data=long_rm,
            dv="value",
            within="condition",
            subject="subject",
            parametric=False,
            padjust="holm",
        )
        by_pair = {(str(r["A"]), str(r["B"])): r for _, r in wx.iterrows()}
        for a, b in _pairs(tested):
            r, sign = (by_pair[(a, b)], 1.0) if (a, b) in by_pair else (by_pair[(b, a)], -1.0)
            p_corr = _get(r, "p_corr") if "p_corr" in r.index else _get(r, "p_unc")
            diffs = wide[a].to_numpy() - wide[b].to_numpy()
            posthoc.append(
                {
                    "metric": metric,
                    "method": METHOD_WILCOXON_HOLM,
                    "a": a,
                    "b": b,
                    "statistic": _get(r, "W_val"),
                    "statistic_name": "W",
                    "diff": float(np.median(diffs)),
                    "diff_name": "median_paired_diff",
                    "p": p_corr,
                    "effect_size": sign * _get(r, "hedges"),
                    "effect_size_name": "hedges_g",
                    "family_significant": fr_sig,
                }
            )
    return tests, posthoc, excluded


def _design_notes(report_tests: pd.DataFrame, summary: pd.DataFrame) -> list[str]:
    """Notes on unequal group sizes: n per condition and what each family of tests used."""
    patterns: dict[tuple[tuple[str, int], ...], list[str]] = {}
    for metric in dict.fromkeys(summary["metric"]):
        s = summary[summary["metric"] == metric]
        key = tuple((str(c), int(n)) for c, n in zip(s["condition"], s["n"]))
        patterns.setdefault(key, []).append(str(metric))
    notes = []
    for key, metrics in patterns.items():
        if len({n for _, n in key}) == 1:
            continue
        fr = report_tests[
            (report_tests["test"] == TEST_FRIEDMAN) & report_tests["metric"].isin(metrics)
        ]
        complete = sorted({int(n) for n in fr["n"]})
        notes.append(
            f"Unequal group sizes ({', '.join(metrics)}): n = "
            + ", ".join(f"{c} {n}" for c, n in key)
            + ". Kruskal-Wallis, tukey-kramer-ranks (Tukey-Kramer on mean ranks, as MATLAB's "
            "multcompare) and tukey-hsd use every value; friedman, nemenyi and wilcoxon-holm "
            f"use the complete subjects only (n = {'/'.join(map(str, complete)) or 0})."
        )
    return notes


def analyze(
    values: pd.DataFrame,
    *,
    alpha: float = 0.05,
    conditions: Conditions | None = None,
    skipped: Sequence[Mapping[str, str]] = (),
    notes: Sequence[str] = (),
    every_condition: bool = True,
) -> StatsReport:
    """Run every test of section IV-E on a long-format table; see the module docstring.

    ``values`` is validated first (:func:`validate_values` with ``conditions``, default the
    paper's four), so any DataFrame with the columns subject, condition, metric, value is
    accepted. ``alpha``: the significance level (0 < alpha < 1). Group sizes may differ: a
    condition with fewer than :data:`MIN_GROUP_SIZE`
    subjects of a metric is left out of that metric's tests (``StatsReport.excluded`` says
    why). ``skipped`` (:data:`SKIPPED_KEYS` entries) and ``notes`` are what the caller left
    out before (e.g. trials that could not be analysed); they are carried into the report.
    ``every_condition``: as in :func:`validate_values` (a caller that skipped trials may pass
    False: a condition left without values is then reported like one with one subject).
    ``alpha`` (default 0.05): the significance level of every test and post-hoc flag.
    """
    if not (isinstance(alpha, (int, float)) and 0.0 < float(alpha) < 1.0):
        raise InputError(f"alpha must be in (0, 1), found {alpha!r}")
    alpha = float(alpha)
    conds = DEFAULT_CONDITIONS if conditions is None else conditions
    clean = validate_values(values, conditions=conds, every_condition=every_condition)
    summary = describe(clean, conds)
    tests: list[dict[str, Any]] = []
    posthoc: list[dict[str, Any]] = []
    excluded: list[dict[str, Any]] = []
    n_rm_min = None
    for metric in METRICS:
        sub = clean[clean["metric"] == metric]
        if sub.empty:
            continue
        t, p, x = _metric_tests(sub, metric, alpha, conds)
        tests += t
        posthoc += p
        excluded += x
        n_rm = next(r["n"] for r in t if r["test"] == TEST_FRIEDMAN)
        if n_rm >= 2:
            n_rm_min = n_rm if n_rm_min is None else min(n_rm_min, n_rm)

    tests_df = pd.DataFrame(tests)
    post_columns = [
        "metric",
        "method",
        "a",
        "b",
        "statistic",
        "statistic_name",
        "diff",
        "diff_name",
        "p",
        "effect_size",
        "effect_size_name",
        "family_significant",
    ]
    post_df = pd.DataFrame(posthoc, columns=post_columns)
    post_df["significant"] = (post_df["p"] < alpha) & post_df["family_significant"].astype(bool)
    post_df = post_df.drop(columns=["family_significant"])

    all_notes = [
        "Post-hoc pairs count as significant only when their p < alpha and the omnibus test "
        "of their family (Kruskal-Wallis for tukey-kramer-ranks and tukey-hsd, Friedman for "
        "nemenyi and wilcoxon-holm) has p < alpha, as in the paper's procedure.",
        "tukey-kramer-ranks (default) is MATLAB's multcompare after kruskalwallis: mean ranks, "
        "tie-corrected rank variance, studentized range with df = Inf; tukey-hsd is Tukey HSD "
        "on the raw values.",
    ]
    all_notes += _design_notes(tests_df, summary)
    for gone in excluded:
        all_notes.append(
            f"{gone['metric']}: {gone['condition']} left out of the tests ({gone['reason']})."
        )
    if n_rm_min is not None and n_rm_min >= 1:
        pmin = 2.0 / 2**n_rm_min
        suffix = (
            " (before Holm's correction), so wilcoxon-holm cannot reach p < "
            f"{alpha:g} at this sample size."
            if pmin >= alpha
            else "."
        )
        all_notes.append(_WILCOXON_NOTE.format(n=n_rm_min, pmin=pmin, suffix=suffix))
    all_notes += [str(n) for n in notes]
    return StatsReport(
        values=clean,
        summary=summary,
        tests=tests_df,
        posthoc=post_df,
        alpha=alpha,
        notes=tuple(all_notes),
        conditions=conds,
        excluded=pd.DataFrame(excluded, columns=list(EXCLUDED_COLUMNS)),
        skipped=tuple({k: str(e.get(k, "")) for k in SKIPPED_KEYS} for e in skipped),
    )
