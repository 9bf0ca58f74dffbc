"""gaitsym.analysis.stats against outside facts: the MATLAB-equivalent numbers of issue 6, scipy,
closed forms, a published critical-difference table and the paper's own Table I text."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pandas as pd
import pytest
import scipy.stats

from gaitsym import vocabulary
from gaitsym.analysis import stats
from gaitsym.analysis.conditions import make_conditions
from gaitsym.analysis.stats._pingouin import _pingouin_frame
from gaitsym.errors import InputError
from tests.shared import SHARED

# Issue 6: four groups of five with MATLAB kruskalwallis + multcompare results.
C1 = [4.1, 5.3, 3.8, 6.0, 4.7]
C2 = [18.5, 22.1, 15.7, 25.3, 19.9]
C3 = [9.0, 11.4, 8.1, 13.2, 10.6]
C4 = [6.2, 7.9, 5.0, 9.4, 6.8]
MATLAB_H = 16.76
MATLAB_P = 0.000792
MATLAB_POSTHOC = {
    (1, 2): 0.000553,
    (1, 3): 0.066536,
    (1, 4): 0.608087,
    (2, 3): 0.472282,
    (2, 4): 0.037751,
    (3, 4): 0.608087,
}


def long_frame(groups_by_metric: dict[str, list[list[float]]]) -> pd.DataFrame:
    """Long format; subject i of every condition is the i-th value of its group."""
    rows = []
    for metric, groups in groups_by_metric.items():
        for cond, vals in zip(vocabulary.CONDITIONS, groups):
            for i, v in enumerate(vals):
                rows.append((f"S{i + 1}", cond, metric, v))
    return pd.DataFrame(rows, columns=list(stats.VALUE_COLUMNS))


@pytest.fixture(scope="module")
def issue_report() -> stats.StatsReport:
    return stats.analyze(long_frame({"SAP_fle": [C1, C2, C3, C4]}))


# ------------------------------------------------------------------ MATLAB-equivalent numbers


def test_kruskal_matches_matlab(issue_report):
    kw = issue_report.tests.query("test == 'kruskal'").iloc[0]
    assert round(kw["statistic"], 2) == MATLAB_H
    assert round(kw["p"], 6) == MATLAB_P
    assert kw["df"] == 3 and kw["n"] == 20


def test_tukey_kramer_ranks_matches_matlab_multcompare(issue_report):
    got = issue_report.posthoc.query("method == 'tukey-kramer-ranks'")
    assert len(got) == 6
    for r in got.itertuples():
        key = (vocabulary.CONDITIONS.index(r.a) + 1, vocabulary.CONDITIONS.index(r.b) + 1)
        assert round(r.p, 6) == MATLAB_POSTHOC[key], key


def test_tukey_kramer_ranks_function_direct():
    out = stats.tukey_kramer_ranks({"1": C1, "2": C2, "3": C3, "4": C4})
    got = {(int(r.a), int(r.b)): round(r.p, 6) for r in out.itertuples()}
    assert got == MATLAB_POSTHOC
    # mean ranks of the pooled ranking (C1 holds ranks 1,2,3,5,... by hand: 1..20 pooled)
    pooled = scipy.stats.rankdata(C1 + C2 + C3 + C4)
    assert out.loc[0, "mean_rank_a"] == pytest.approx(pooled[:5].mean())


# ------------------------------------------------------------------ ties


def test_rank_variance_hand_computed_case():
    # x = 1,1,2,2,2,3: mid-ranks 1.5,1.5,4,4,4,6; ties of size 2 and 3: sum(t^3-t) = 6 + 24.
    # sigma^2 = 6*7/12 - 30/(12*5) = 3.5 - 0.5 = 3.0 (= sum of squared deviations 15 / 5).
    assert stats.kruskal_rank_variance([1, 1, 2, 2, 2, 3]) == pytest.approx(3.0)
    assert stats.kruskal_rank_variance([1, 2, 3, 4]) == pytest.approx(4 * 5 / 12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rank_variance_matches_scipy_tiecorrect_and_midrank_variance(seed):
    rng = np.random.default_rng(seed)
    x = rng.integers(0, 6, size=23).astype(float)  # many ties
    ranks = scipy.stats.rankdata(x)
    n = x.size
    got = stats.kruskal_rank_variance(x)
    assert got == pytest.approx(n * (n + 1) / 12 * scipy.stats.tiecorrect(ranks), rel=1e-12)
    assert got == pytest.approx(np.var(ranks, ddof=1), rel=1e-12)


@pytest.mark.parametrize("seed", [3, 4, 5])
def test_two_group_tukey_kramer_ranks_is_tie_corrected_mann_whitney(seed):
    # With k = 2 and df = Inf the studentized range reduces to a two-sided z test, which for
    # mean ranks with the tie-corrected variance is exactly the large-sample Mann-Whitney test.
    rng = np.random.default_rng(seed)
    a = rng.integers(0, 5, size=7).astype(float)
    b = rng.integers(1, 6, size=9).astype(float)
    assert len(np.unique(np.concatenate([a, b]))) < 16  # ties across groups
    out = stats.tukey_kramer_ranks({"a": a, "b": b})
    ref = scipy.stats.mannwhitneyu(a, b, method="asymptotic", use_continuity=False)
    assert out.loc[0, "p"] == pytest.approx(ref.pvalue, rel=1e-9)


def test_tied_four_groups_reproduce_scipy_kruskal():
    groups = [[1, 2, 2, 3, 3], [3, 4, 4, 4, 5], [2, 2, 3, 5, 5], [1, 1, 2, 3, 4]]
    report = stats.analyze(long_frame({"HPI": groups}))
    kw = report.tests.query("test == 'kruskal'").iloc[0]
    ref = scipy.stats.kruskal(*groups)
    assert kw["statistic"] == pytest.approx(ref.statistic, rel=1e-12)
    assert kw["p"] == pytest.approx(ref.pvalue, rel=1e-12)
    # The post-hoc's mean ranks and tie-corrected variance define the same H:
    # H = sum n_i (R_i - (N+1)/2)^2 / sigma^2.
    tk = stats.tukey_kramer_ranks(dict(zip("abcd", groups)))
    mean_ranks = {r.a: r.mean_rank_a for r in tk.itertuples()} | {
        r.b: r.mean_rank_b for r in tk.itertuples()
    }
    sigma2 = tk.loc[0, "se"] ** 2 / (1 / 5 + 1 / 5)
    h = sum(5 * (mean_ranks[g] - 10.5) ** 2 for g in "abcd") / sigma2
    assert h == pytest.approx(ref.statistic, rel=1e-12)


def test_all_values_tied_gives_undefined_test_not_a_number():
    report = stats.analyze(long_frame({"SI_TOA": [[0.9] * 5] * 4}))
    kw = report.tests.query("test == 'kruskal'").iloc[0]
    assert math.isnan(kw["p"]) and "identical" in kw["note"]
    assert not report.posthoc["significant"].any()
    doc = json.loads(report.to_json())
    assert next(t for t in doc["tests"] if t["test"] == "kruskal")["p"] is None


# ------------------------------------------------------------------ Tukey HSD on raw values


def test_tukey_hsd_matches_scipy(issue_report):
    ref = scipy.stats.tukey_hsd(C1, C2, C3, C4)
    got = issue_report.posthoc.query("method == 'tukey-hsd'")
    for r in got.itertuples():
        i, j = vocabulary.CONDITIONS.index(r.a), vocabulary.CONDITIONS.index(r.b)
        assert r.p == pytest.approx(ref.pvalue[i, j], rel=1e-4, abs=1e-9)
        assert r.diff == pytest.approx(np.mean([C1, C2, C3, C4][i]) - np.mean([C1, C2, C3, C4][j]))


# ------------------------------------------------------------------ repeated measures


@pytest.mark.parametrize("seed", [0, 7])
def test_friedman_matches_scipy_and_w_definition(seed):
    rng = np.random.default_rng(seed)
    base = rng.normal(size=(6, 1))
    groups = (base + rng.normal(size=(6, 4)) + [0, 1.0, 0.5, 0.2]).round(1)  # ties possible
    report = stats.analyze(long_frame({"SAP_ex": [list(groups[:, j]) for j in range(4)]}))
    fr = report.tests.query("test == 'friedman'").iloc[0]
    ref = scipy.stats.friedmanchisquare(*[groups[:, j] for j in range(4)])
    assert fr["statistic"] == pytest.approx(ref.statistic, rel=1e-10)
    assert fr["p"] == pytest.approx(ref.pvalue, rel=1e-10)
    assert fr["df"] == 3 and fr["n"] == 6
    assert fr["effect_size"] == pytest.approx(fr["statistic"] / (6 * 3), rel=1e-12)


def test_kendall_w_is_one_under_perfect_agreement(issue_report):
    # Every subject ranks the conditions the same way (C1 < C4 < C3 < C2 for all five).
    fr = issue_report.tests.query("test == 'friedman'").iloc[0]
    assert fr["effect_size_name"] == "kendall_w"
    assert fr["effect_size"] == pytest.approx(1.0)


def test_nemenyi_against_demsar_critical_difference(issue_report):
    # Demsar (2006), Table 5a: q_0.05 = 2.569 for k = 4 (studentized range / sqrt 2), so the
    # critical difference of mean ranks is CD = 2.569 sqrt(k (k+1) / (6 n)) = 2.098 at n = 5.
    cd = 2.569 * math.sqrt(4 * 5 / (6 * 5))
    got = issue_report.posthoc.query("method == 'nemenyi'")
    assert len(got) == 6
    for r in got.itertuples():
        assert (r.p < 0.05) == (abs(r.diff) > cd), (r.a, r.b, r.diff, r.p)
    assert sorted(abs(got["diff"]).round(6)) == [1, 1, 1, 2, 2, 3]  # mean ranks 1..4


def test_nemenyi_two_conditions_with_ties_equals_friedman_chi2():
    # For k = 2 the Nemenyi z^2 equals the tie-corrected Friedman statistic.
    import pingouin

    wide = pd.DataFrame({"a": [1, 2, 3, 3, 5, 2, 4], "b": [2, 2, 4, 5, 5, 3, 6]}, dtype=float)
    long = wide.reset_index().melt(id_vars="index", var_name="c", value_name="v")
    ref = _pingouin_frame(pingouin.friedman(long, dv="v", within="c", subject="index"))
    got = stats.nemenyi_friedman(wide)
    assert got.loc[0, "p"] == pytest.approx(float(ref["p_unc"].iloc[0]), rel=1e-10)


def test_wilcoxon_holm_matches_scipy_exact_and_holm(issue_report):
    from statsmodels.stats.multitest import multipletests

    groups = dict(zip(vocabulary.CONDITIONS, [C1, C2, C3, C4]))
    got = issue_report.posthoc.query("method == 'wilcoxon-holm'")
    raw = [
        scipy.stats.wilcoxon(groups[r.a], groups[r.b], method="exact").pvalue
        for r in got.itertuples()
    ]
    assert min(raw) == pytest.approx(2 / 2**5)  # n = 5: no exact paired test below 0.0625
    holm = multipletests(raw, method="holm")[1]
    assert list(got["p"]) == pytest.approx(list(holm))
    assert not got["significant"].any()
    assert any("0.0625" in n for n in issue_report.notes)


def test_friedman_uses_complete_subjects_only():
    frame = long_frame({"SAP_fle": [C1, C2, C3, C4]})
    frame = frame[~((frame["subject"] == "S5") & (frame["condition"] == "IMPAIRED"))]
    report = stats.analyze(frame)
    fr = report.tests.query("test == 'friedman'").iloc[0]
    assert fr["n"] == 4 and "4 of 5 have all 4 conditions (S5 left out)" in fr["note"]
    kw = report.tests.query("test == 'kruskal'").iloc[0]
    assert kw["n"] == 19
    # the report states n per condition
    assert report.n_per_condition("SAP_fle") == {
        "NORMAL": 5,
        "IMPAIRED": 4,
        "ASSISTED_PREDEFINED": 5,
        "ASSISTED_OPTIMAL": 5,
    }
    assert "n = NORMAL 5, IMPAIRED 4" in stats.render_significance_summary(report)


# ------------------------------------------------------------------ descriptives


def test_mean_sd_ddof1_and_sem(issue_report):
    s = issue_report.summary.set_index("condition")
    for cond, vals in zip(vocabulary.CONDITIONS, [C1, C2, C3, C4]):
        assert s.loc[cond, "mean"] == pytest.approx(np.mean(vals))
        assert s.loc[cond, "sd"] == pytest.approx(np.std(vals, ddof=1))
        assert s.loc[cond, "sem"] == pytest.approx(scipy.stats.sem(vals))
        assert s.loc[cond, "n"] == 5
    # per-subject values kept, unrounded
    assert sorted(issue_report.values["value"]) == sorted(C1 + C2 + C3 + C4)


# ------------------------------------------------------------------ validation


def test_every_problem_reported_at_once():
    frame = long_frame({"SAP_fle": [C1, C2, C3, C4], "HPI": [C1, C2, C3, C4]})
    frame["value"] = frame["value"].astype(object)
    frame.loc[3, "condition"] = "NORMALL"
    frame.loc[5, "metric"] = "SAP_flex"
    frame.loc[7, "value"] = "abc"
    frame = pd.concat([frame, frame.iloc[[10]]], ignore_index=True)  # duplicate row 40
    with pytest.raises(InputError) as err:
        stats.validate_values(frame)
    msg = str(err.value)
    assert "\n" not in msg
    for part in [
        "unknown condition 'NORMALL' on row 3",
        "unknown metric 'SAP_flex' on row 5",
        "not a finite number on row 7 ('abc')",
        "duplicate value for subject 'S1', ASSISTED_PREDEFINED, SAP_fle on row 10, row 40",
    ]:
        assert part in msg, part


def test_missing_columns_and_too_few_subjects():
    with pytest.raises(InputError, match="missing column.*value"):
        stats.validate_values(pd.DataFrame({"subject": [], "condition": [], "metric": []}))
    # a condition with one subject is reported and left out of the tests (with the reason);
    # the other three are tested: H equals scipy's on those three groups
    groups = [[1.0], [2.0, 3.0, 2.5], [1.0, 2.0], [4.0, 5.0, 4.5]]
    frame = long_frame({"SI_ROM": groups})
    report = stats.analyze(frame)
    x = report.excluded.iloc[0]
    assert (x["metric"], x["condition"], x["n"]) == ("SI_ROM", "NORMAL", 1)
    assert "at least 2" in x["reason"]
    kw = report.tests.query("test == 'kruskal'").iloc[0]
    ref = scipy.stats.kruskal(*groups[1:])
    assert kw["statistic"] == pytest.approx(ref.statistic) and kw["p"] == pytest.approx(ref.pvalue)
    assert kw["k"] == 3 and kw["df"] == 2 and kw["n"] == 8
    assert not (report.posthoc["a"] == "NORMAL").any()
    assert "1.00 (n = 1)" in stats.render_table1(report)
    assert any("NORMAL left out of the tests" in n for n in report.notes)
    doc = json.loads(report.to_json())
    assert doc["excluded"][0]["condition"] == "NORMAL"
    # a declared condition without any value does not match the design: refused, unless the
    # caller says a condition may be empty (e.g. after skipping bad trials): n/a, left out
    frame = frame[frame["condition"] != "NORMAL"]
    with pytest.raises(InputError, match="no values for the declared condition"):
        stats.analyze(frame)
    report = stats.analyze(frame, every_condition=False)
    assert "| n/a " in stats.render_table1(report)
    assert report.excluded.iloc[0]["reason"] == "no values"


def test_csv_problems_use_line_numbers(tmp_path):
    path = tmp_path / "v.csv"
    lines = ["Subject, Condition,Metric,Value"]  # header names: case and spaces do not matter
    for cond, vals in zip(vocabulary.CONDITIONS, [C1, C2, C3, C4]):
        lines += [f"S{i},{cond},SAP_fle,{v}" for i, v in enumerate(vals)]
    lines[4] = "S3,NORMAL,SAP_fle,n/a"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(
        InputError, match=r"v\.csv: 1 problem: value is not a finite number on line 5 \('n/a'\)"
    ):
        stats.read_values_csv(path)


def test_pingouin_old_column_spellings_are_mapped():
    old = pd.DataFrame({"A": ["x"], "B": ["y"], "mean(A)": [1.0], "p-tukey": [0.5], "p-unc": [0.1]})
    new = _pingouin_frame(old)
    assert list(new.columns) == ["A", "B", "mean_A", "p_tukey", "p_unc"]


# ------------------------------------------------------------------ rendering


def test_rendering_rounds_only_at_the_end(issue_report):
    md = stats.render_table1(issue_report.summary, fmt="markdown")
    assert "4.78 ± 0.89" in md and "20.30 ± 3.63" in md
    assert issue_report.summary["mean"].iloc[0] == pytest.approx(np.mean(C1), abs=1e-15)
    tex = stats.render_table1(issue_report.summary, fmt="latex")
    assert r"\toprule" in tex and r"\midrule" in tex and r"\bottomrule" in tex
    assert r"4.78 $\pm$ 0.89" in tex
    csv_lines = stats.render_table1(issue_report.summary, fmt="csv").splitlines()
    assert csv_lines[0] == "Experimental Conditions,SAP_fle (deg)"
    assert csv_lines[3] == "ASSISTED (Predefined Paras),10.46 ± 2.01"
    table = json.loads(stats.render_table1(issue_report.summary, fmt="json"))["table"]
    assert table[0] == {
        "condition": "NORMAL",
        "metric": "SAP_fle",
        "mean": pytest.approx(4.78),
        "sd": pytest.approx(np.std(C1, ddof=1)),
        "n": 5,
        "sem": pytest.approx(scipy.stats.sem(C1)),
    }


def _paper_table_rows() -> list[list[str]]:
    tex = (SHARED / "paper" / "paper.tex").read_text(encoding="utf-8")
    body = tex[tex.index(r"\label{results_table}") - 2000 : tex.index(r"\label{results_table}")]
    body = body[body.index(r"\midrule") + len(r"\midrule") : body.index(r"\bottomrule")]
    rows = []
    for line in body.strip().split(r"\\"):
        cells = [c.strip() for c in line.split("&")]
        if len(cells) == 8:
            rows.append(cells)
    return rows


def test_latex_reproduces_the_papers_table_cells():
    if not (SHARED / "paper" / "paper.tex").is_file():
        pytest.skip("../shared/paper/paper.tex not available")
    rows = _paper_table_rows()
    assert len(rows) == 4
    records = []
    for cond, row in zip(vocabulary.CONDITIONS, rows):
        for metric, cell in zip(vocabulary.METRICS, row[1:]):
            mean, sd = (float(x) for x in re.split(r"\s*\$\\pm\$\s*", cell))
            records.append(
                {
                    "metric": metric,
                    "condition": cond,
                    "n": 5,
                    "mean": mean,
                    "sd": sd,
                    "sem": sd / math.sqrt(5),
                }
            )
    summary = pd.DataFrame(records)
    tex = stats.render_table1(summary, fmt="latex")
    body = [line for line in tex.splitlines() if line.endswith(r"\\")][1:]
    for ours, theirs, cond in zip(body, rows, vocabulary.CONDITIONS):
        cells = [c.strip() for c in ours.removesuffix(r"\\").split("&")]
        assert cells[0] == vocabulary.CONDITION_LABELS[cond] == theirs[0]
        assert [re.sub(r"\s+", " ", c) for c in cells[1:]] == [
            re.sub(r"\s+", " ", c) for c in theirs[1:]
        ]


def test_no_negative_zero():
    summary = pd.DataFrame(
        [
            {"metric": "TAP_ex", "condition": c, "n": 5, "mean": -0.001, "sd": 0.5, "sem": 0.2}
            for c in vocabulary.CONDITIONS
        ]
    )
    assert "-0.00" not in stats.render_table1(summary, fmt="markdown")


def test_json_interface_and_determinism(issue_report):
    doc = json.loads(issue_report.to_json())
    assert doc["schema"] == "gaitsym.stats/1"
    assert {"condition", "metric", "mean", "sd", "n"} <= set(doc["table"][0])
    assert {"metric", "test", "statistic", "df", "p"} <= set(doc["tests"][0])
    assert {t["test"] for t in doc["tests"]} == {"kruskal", "friedman"}
    assert {"metric", "a", "b", "method", "p"} <= set(doc["posthoc"][0])
    assert {p["method"] for p in doc["posthoc"]} == set(stats.POSTHOC_METHODS)
    assert all(
        p["a"] in vocabulary.CONDITIONS and p["b"] in vocabulary.CONDITIONS for p in doc["posthoc"]
    )
    again = stats.analyze(long_frame({"SAP_fle": [C1, C2, C3, C4]}))
    assert again.to_json() == issue_report.to_json()
    assert "NaN" not in issue_report.to_json()


# ------------------------------------------------------------------ figure and imports


def test_bar_figure_marks_exactly_the_significant_pairs(issue_report, tmp_path):
    from gaitsym.analysis import plots

    fig = plots.table1_bar_figure(
        issue_report.summary, issue_report.posthoc, issue_report.values, path_stem=tmp_path / "f"
    )
    assert len(fig.axes) == 5
    stars = [t.get_text() for ax in fig.axes for t in ax.texts if set(t.get_text()) == {"*"}]
    sig = issue_report.significant_pairs("SAP_fle")  # (1-2) p = 0.000553, (2-4) p = 0.0378
    assert [(a, b) for a, b, _ in sig] == [("NORMAL", "IMPAIRED"), ("IMPAIRED", "ASSISTED_OPTIMAL")]
    assert sorted(stars) == sorted(["***", "*"])
    assert (tmp_path / "f.png").stat().st_size > 0 and (tmp_path / "f.pdf").stat().st_size > 0
    # SEM error bars: the SAP panel's error bar of NORMAL spans mean +- sem
    s = issue_report.summary.set_index("condition").loc["NORMAL"]
    segs = [c for c in fig.axes[0].collections if hasattr(c, "get_segments")]
    spans = {
        tuple(np.round(seg[:, 1], 9)) for c in segs for seg in c.get_segments() if len(seg) == 2
    }
    assert tuple(np.round([s["mean"] - s["sem"], s["mean"] + s["sem"]], 9)) in spans


# ------------------------------------------------------------------ unequal group sizes


def _midranks(values: list[float]) -> list[float]:
    """Mid-ranks by counting (1-based), written out independently of scipy and gaitsym."""
    out = []
    for v in values:
        below = sum(1 for w in values if w < v)
        equal = sum(1 for w in values if w == v)
        out.append(below + (equal + 1) / 2)
    return out


def _range_sf_inf(q: float, k: int) -> float:
    """P(Q_{k,inf} > q): the range of k independent standard normals, by quadrature of
    k * int phi(z) [Phi(z + q) - Phi(z)]^(k-1) dz (not scipy's studentized_range)."""
    from scipy.integrate import quad
    from scipy.stats import norm

    cdf = quad(lambda z: k * norm.pdf(z) * (norm.cdf(z + q) - norm.cdf(z)) ** (k - 1), -12, 12)
    return 1.0 - cdf[0]


def reference_tukey_kramer_ranks(groups: dict[str, list[float]]) -> dict[tuple[str, str], float]:
    """MATLAB's multcompare after kruskalwallis for any group sizes: mean ranks of the pooled
    mid-ranks, rank variance N(N+1)/12 - sum(t^3 - t)/(12(N-1)) (MATLAB's stats.sumt),
    Tukey-Kramer standard error sqrt(var (1/n_a + 1/n_b)), studentized range at df = Inf."""
    names = list(groups)
    pooled = [v for g in names for v in groups[g]]
    ranks = _midranks(pooled)
    n_total = len(pooled)
    ties = sum(t**3 - t for t in (pooled.count(v) for v in set(pooled)))
    var = n_total * (n_total + 1) / 12 - ties / (12 * (n_total - 1))
    mean_rank, at = {}, 0
    for g in names:
        mean_rank[g] = sum(ranks[at : at + len(groups[g])]) / len(groups[g])
        at += len(groups[g])
    out = {}
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            se = math.sqrt(var * (1 / len(groups[a]) + 1 / len(groups[b])))
            out[(a, b)] = _range_sf_inf(
                math.sqrt(2) * abs(mean_rank[a] - mean_rank[b]) / se, len(names)
            )
    return out


def test_reference_implementation_reproduces_matlab_on_the_issue_groups():
    # the independent reference is itself checked against MATLAB before it is trusted on
    # unequal groups
    got = reference_tukey_kramer_ranks({"1": C1, "2": C2, "3": C3, "4": C4})
    assert {(int(a), int(b)): round(p, 6) for (a, b), p in got.items()} == MATLAB_POSTHOC


@pytest.mark.parametrize("seed", [11, 12])
def test_unequal_groups_kruskal_and_tukey_kramer_equal_the_references(seed):
    rng = np.random.default_rng(seed)
    conds = make_conditions(["BASELINE", "EXO_OFF", "EXO_AAN"], "BASELINE")
    sizes = {"BASELINE": 6, "EXO_OFF": 4, "EXO_AAN": 5}
    shift = {"BASELINE": 0.0, "EXO_OFF": 1.5, "EXO_AAN": 0.7}
    groups = {c: list(np.round(rng.normal(shift[c], 1.0, n), 1)) for c, n in sizes.items()}
    rows = [(f"S{i}", c, "SAP_fle", v) for c, g in groups.items() for i, v in enumerate(g)]
    report = stats.analyze(pd.DataFrame(rows, columns=list(stats.VALUE_COLUMNS)), conditions=conds)
    kw = report.tests.query("test == 'kruskal'").iloc[0]
    ref = scipy.stats.kruskal(*groups.values())
    assert kw["statistic"] == pytest.approx(ref.statistic, rel=1e-12)
    assert kw["p"] == pytest.approx(ref.pvalue, rel=1e-12)
    assert (kw["n"], kw["k"], kw["df"]) == (15, 3, 2)
    want = reference_tukey_kramer_ranks(groups)
    got = report.posthoc.query("method == 'tukey-kramer-ranks'")
    assert [(r.a, r.b) for r in got.itertuples()] == list(want)  # declared order
    for r in got.itertuples():
        assert r.p == pytest.approx(want[(r.a, r.b)], abs=1e-7)
    assert report.n_per_condition("SAP_fle") == sizes
    assert "| n " in stats.render_table1(report)
    # Friedman on the subjects present in every condition (S0..S3)
    fr = report.tests.query("test == 'friedman'").iloc[0]
    assert fr["n"] == 4 and "4 of 6" in fr["note"]
    ref_fr = scipy.stats.friedmanchisquare(*[g[:4] for g in groups.values()])
    assert fr["statistic"] == pytest.approx(ref_fr.statistic, rel=1e-10)


def test_any_conditions_declared_order_and_labels():
    conds = make_conditions(
        ["EXO_AAN", "BASELINE", "EXO_OFF"],
        "BASELINE",
        {"BASELINE": "Baseline", "EXO_OFF": "Exo, no assistance", "EXO_AAN": "Exo & AAN_1"},
    )
    rows = [(f"S{i}", c, "HPI", v) for c, g in zip(conds, [C1, C2, C3]) for i, v in enumerate(g)]
    report = stats.analyze(pd.DataFrame(rows, columns=list(stats.VALUE_COLUMNS)), conditions=conds)
    md = stats.render_table1(report).splitlines()
    assert [r.split("|")[1].strip() for r in md[2:]] == [
        "Exo & AAN_1",
        "Baseline",
        "Exo, no assistance",
    ]
    tex = stats.render_table1(report, fmt="latex")
    assert r"Exo \& AAN\_1 &" in tex
    doc = json.loads(report.to_json())
    assert [c["name"] for c in doc["conditions"]] == ["EXO_AAN", "BASELINE", "EXO_OFF"]
    assert doc["reference"] == "BASELINE"
    assert [c["label"] for c in doc["conditions"]][1] == "Baseline"
    # unknown names are refused against the declared conditions
    bad = pd.DataFrame(rows + [("S9", "NORMAL", "HPI", 1.0)], columns=list(stats.VALUE_COLUMNS))
    with pytest.raises(InputError, match=r"unknown condition 'NORMAL' on row 15 \(the conditions"):
        stats.analyze(bad, conditions=conds)
    # the figure: a bar colour per condition in the declared order, the HPI axis names the
    # reference, brackets only between declared conditions
    from gaitsym.analysis import plots

    fig = plots.table1_bar_figure(report.summary, report.posthoc, report.values, conditions=conds)
    hpi_ax = fig.axes[4]
    assert hpi_ax.get_ylabel() == "HPI (BASELINE = 1)"
    colours = [p.get_facecolor() for p in hpi_ax.patches]
    assert len(colours) == 3 and len(set(colours)) == 3
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert legend == ["Exo & AAN_1", "Baseline", "Exo, no assistance"]


def test_condition_colours_for_any_number():
    from gaitsym.analysis import plots

    names = [f"C{i}" for i in range(12)]
    colours = plots.condition_colours(names)
    assert list(colours) == names and len(set(colours.values())) == 12
    # the paper's four keep the paper figure's colours (grey, vermillion, sky blue, blue)
    paper = plots.condition_colours(vocabulary.CONDITIONS)
    assert list(paper.values()) == ["#999999", "#D55E00", "#56B4E9", "#0072B2"]
