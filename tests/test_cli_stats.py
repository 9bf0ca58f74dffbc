"""``gaitsym stats --values`` run in-process through gaitsym.cli.main.main."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest

from gaitsym import vocabulary
from gaitsym.cli.main import main

EXAMPLE = Path(__file__).resolve().parent / "data" / "stats_values_example.csv"


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(["stats", *argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.slow
def test_markdown_table_and_significance_summary(capsys):
    code, out, err = run(capsys, "--values", str(EXAMPLE))
    assert code == 0, err
    assert "| NORMAL " in out and "| ASSISTED (Optimal Paras) " in out
    assert "SAP_fle (deg)" in out and "SI_TOA" in out and "HPI" in out
    assert "4.78 ± 0.89" in out and "1.000 ± 0.000" in out
    # The example's SAP_fle column is issue 6's MATLAB-equivalent case.
    assert "SAP_fle: H(3) = 16.76, p = 0.000792" in out
    assert "NORMAL vs IMPAIRED (p = 0.000553)" in out
    assert "IMPAIRED vs ASSISTED_OPTIMAL (p = 0.0378)" in out


@pytest.mark.slow  # a whole statistics run (> 2 s)
def test_json_is_the_full_report(capsys):
    code, out, _ = run(capsys, "--values", str(EXAMPLE), "--format", "json")
    assert code == 0
    assert run(capsys, "--values", str(EXAMPLE), "--json")[:2] == (0, out)  # the same flag
    doc = json.loads(out)
    assert len(doc["table"]) == 4 * 3
    kw = [t for t in doc["tests"] if t["metric"] == "SAP_fle" and t["test"] == "kruskal"][0]
    assert round(kw["statistic"], 2) == 16.76 and round(kw["p"], 6) == 0.000792 and kw["df"] == 3
    tk = {
        (p["a"], p["b"]): p["p"]
        for p in doc["posthoc"]
        if p["metric"] == "SAP_fle" and p["method"] == "tukey-kramer-ranks"
    }
    assert round(tk[("IMPAIRED", "ASSISTED_OPTIMAL")], 6) == 0.037751


def test_csv_and_latex_keep_stdout_clean(capsys):
    code, out, err = run(capsys, "--values", str(EXAMPLE), "--format", "csv")
    assert code == 0
    rows = list(csv.reader(io.StringIO(out)))
    assert rows[0] == ["Experimental Conditions", "SAP_fle (deg)", "SI_TOA", "HPI"]
    assert [r[0] for r in rows[1:]] == [
        vocabulary.CONDITION_LABELS[c] for c in vocabulary.CONDITIONS
    ]
    assert "Significance" in err
    code, out, _ = run(capsys, "--values", str(EXAMPLE), "--format", "latex")
    assert code == 0 and out.startswith(r"\begin{tabular}") and r"\bottomrule" in out


@pytest.mark.slow
def test_out_dir_writes_every_file_deterministically(capsys, tmp_path):
    first, second = tmp_path / "a", tmp_path / "b"
    for d in (first, second):
        code, _, err = run(capsys, "--values", str(EXAMPLE), "--out", str(d), "--format", "json")
        assert code == 0, err
    names = sorted(p.name for p in first.iterdir())
    assert names == sorted(
        [
            "table1.csv",
            "table1.tex",
            "stats.json",
            "stats.md",
            "values.csv",
            "table1_bars.png",
            "table1_bars.pdf",
        ]
    )
    for name in names:  # same inputs, same bytes (no time stamps in PNG/PDF/JSON)
        assert (first / name).read_bytes() == (second / name).read_bytes(), name
    assert (first / "table1_bars.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (first / "table1_bars.pdf").read_bytes()[:5] == b"%PDF-"
    md = (first / "stats.md").read_text(encoding="utf-8")
    for needle in [
        "H = 16.7600",
        "kendall_w",
        "### tukey-kramer-ranks",
        "### tukey-hsd",
        "### nemenyi",
        "### wilcoxon-holm",
        "0.0625",
    ]:
        assert needle in md, needle


@pytest.mark.slow
def test_values_csv_round_trips(capsys, tmp_path):
    code, out, _ = run(capsys, "--values", str(EXAMPLE), "--out", str(tmp_path), "--format", "json")
    assert code == 0
    code, again, _ = run(capsys, "--values", str(tmp_path / "values.csv"), "--format", "json")
    assert code == 0
    assert json.loads(again)["tests"] == json.loads(out)["tests"]
    assert json.loads((tmp_path / "stats.json").read_text(encoding="utf-8")) == json.loads(out)


def test_an_input_is_required(capsys):
    code, _, err = run(capsys)
    assert code == 2 and err.count("\n") == 1 and "--values" in err


def test_bad_input_is_one_line_exit_2(capsys, tmp_path):
    bad = tmp_path / "bad.csv"
    text = EXAMPLE.read_text(encoding="utf-8").splitlines()
    text[1] = "S1,NORMALL,SAP_fle,4.1"
    text[2] = "S2,NORMAL,SAP_fle,five"
    text.append(text[5])  # duplicate
    bad.write_text("\n".join(text) + "\n", encoding="utf-8")
    code, out, err = run(capsys, "--values", str(bad))
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "unknown condition 'NORMALL' on line 2" in err
    assert "value is not a finite number on line 3 ('five')" in err
    assert "duplicate value for subject 'S5', NORMAL, SAP_fle on line 6, line 62" in err

    code, _, err = run(capsys, "--values", str(tmp_path / "missing.csv"))
    assert code == 2 and "no such file" in err
    empty = tmp_path / "empty.csv"
    empty.write_text("", encoding="utf-8")
    code, _, err = run(capsys, "--values", str(empty))
    assert code == 2 and "empty" in err


def test_unwritable_out_is_one_line_exit_2(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x", encoding="utf-8")
    code, _, err = run(capsys, "--values", str(EXAMPLE), "--out", str(blocker / "sub"))
    assert code == 2 and err.count("\n") == 1 and "cannot create" in err


def test_help_lists_the_verb(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    assert "stats" in capsys.readouterr().out
