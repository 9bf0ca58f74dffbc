"""Result objects: the replay's ticks and episodes in memory, ``to_pandas`` long tables,
short reprs and notebook HTML, and the ``k_varphi`` naming with its deprecated alias."""

from __future__ import annotations

import json
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from gaitsym.cli.main import main
from gaitsym.control.controller import ControllerConfig
from gaitsym.errors import GaitsymError
from gaitsym.replay import replay_csv, replay_log
from gaitsym.synthetic import record_synthetic_session, stamps_ns, two_legs

ROOT = Path(__file__).resolve().parents[1]
COHORT_LOG = ROOT / "data" / "cohort" / "SIM03" / "sessions" / "S2.mcap"


class _Tags(HTMLParser):
    """Counts opened and closed tags (every opened block tag must close)."""

    def __init__(self) -> None:
        super().__init__()
        self.open: list[str] = []
        self.seen: set[str] = set()
        self.text: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.seen.add(tag)
        self.open.append(tag)

    def handle_endtag(self, tag):
        assert self.open and self.open[-1] == tag, (tag, self.open[-3:])
        self.open.pop()

    def handle_data(self, data):
        self.text.append(data)


def check_html(text: str) -> str:
    """Parse: balanced tags, a table; returns the visible text."""
    parser = _Tags()
    parser.feed(text)
    parser.close()
    assert not parser.open and "table" in parser.seen
    return " ".join(parser.text)


@pytest.fixture(scope="module")
def hil_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("results") / "hil.mcap"
    record_synthetic_session(path, 70.0, ControllerConfig(mode="hil"))
    return path


@pytest.fixture(scope="module")
def hips_csv(tmp_path_factory):
    t_ns = stamps_ns(100.0, 40.0)
    left, right, _ = two_legs(t_ns * 1e-9, imp_scale=0.8)
    left[500:520] = np.nan  # a gap: ticks without a sample are NaN in the input columns
    csv = tmp_path_factory.mktemp("results") / "hips.csv"
    pd.DataFrame(
        {
            "time_s": t_ns * 1e-9,
            "hip_left_deg": np.degrees(left),
            "hip_right_deg": np.degrees(right),
        }
    ).to_csv(csv, index=False)
    return csv


@pytest.mark.slow
def test_the_tick_table_is_what_the_table_option_writes_for_a_shipped_log(tmp_path):
    if not COHORT_LOG.exists():
        pytest.skip(f"{COHORT_LOG} absent; create data/cohort with gaitsym simulate")
    written = tmp_path / "ticks.parquet"
    assert main(["replay", str(COHORT_LOG), "--table", str(written), "--quiet"]) == 0
    result = replay_log(COHORT_LOG)
    assert result.verdict == "match"
    ticks = result.tick_table
    assert len(ticks) == result.ticks  # the int stays the count (JSON key "ticks")
    pd.testing.assert_frame_equal(ticks, pd.read_parquet(written), check_exact=True)
    assert ticks["matches_log"].all()
    assert result.to_pandas() is ticks


def test_the_open_loop_tick_table_is_what_the_csv_table_holds(hips_csv, tmp_path):
    written = tmp_path / "ticks.csv"
    args = ["replay", str(hips_csv), "--impaired-side", "right", "--quiet", "--table"]
    assert main([*args, str(written)]) == 0
    result = replay_csv(hips_csv, impaired_side="right")
    ticks = result.tick_table
    assert len(ticks) == result.ticks and "matches_log" not in ticks
    assert ticks["hip_left_deg"].isna().any()  # the gap
    pd.testing.assert_frame_equal(ticks, pd.read_csv(written), check_exact=True)


def test_without_kept_ticks_the_table_says_which_keyword(hips_csv):
    result = replay_csv(hips_csv, impaired_side="right", keep_ticks=False)
    assert result.ticks > 0
    with pytest.raises(GaitsymError, match="keep_ticks") as err:
        _ = result.tick_table
    assert err.value.option == "keep_ticks"
    with pytest.raises(GaitsymError, match="keep_ticks"):
        result.to_pandas("ticks")


@pytest.mark.slow
def test_episodes_in_memory_and_json_name_k_varphi_with_the_old_alias(hil_log, capsys):
    assert main(["replay", str(hil_log), "--json", "--quiet"]) == 0
    out = json.loads(capsys.readouterr().out)
    result = replay_log(hil_log)
    episodes = result.to_pandas("episodes")
    assert len(episodes) == len(out["episodes"]) >= 2
    for row, logged in zip(episodes.itertuples(), out["episodes"]):
        assert row.k_varphi == logged["k_varphi"] == logged["k_phi"]
        assert row.k_theta == logged["k_theta"] and row.phase == logged["phase"]
        assert row.objective == pytest.approx(logged["objective"], rel=0, abs=0)
    opt = out["optimization"]
    assert opt["k_varphi"] == opt["k_phi"] == result.optimization.k_varphi
    # the ticks' own K_varphi column carries the evaluated parameters of each episode
    ticks = result.tick_table
    first = ticks[ticks["episode"] == 1]
    assert first["k_varphi"].iloc[-1] == episodes["k_varphi"].iloc[1]


def test_the_replay_repr_is_one_short_line_and_the_html_holds_the_numbers(hips_csv):
    result = replay_csv(hips_csv, impaired_side="right")
    text = repr(result)
    assert "\n" not in text and len(text) < 300
    assert "open-loop" in text and f"ticks={result.ticks}" in text
    visible = check_html(result._repr_html_())
    assert "open-loop" in visible and str(result.ticks) in visible


# ------------------------------------------------------------------ statistics, study, trial
EXAMPLE_VALUES = ROOT / "tests" / "data" / "stats_values_example.csv"
GOLDEN_METRICS = ROOT / "tests" / "golden" / "cohort_metrics.csv"
COHORT_TRIAL = ROOT / "data" / "cohort" / "SIM01" / "trials" / "IMPAIRED" / "SIM01_IMPAIRED_01.c3d"


@pytest.mark.slow  # a whole statistics run (> 2 s)
def test_the_stats_table_holds_the_p_values_of_stats_json(tmp_path, capsys):
    from gaitsym.analysis.stats import analyze

    assert main(["stats", "--values", str(EXAMPLE_VALUES), "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    written = json.loads((tmp_path / "stats.json").read_text())
    report = analyze(pd.read_csv(EXAMPLE_VALUES))
    table = report.to_pandas()
    omnibus = table[table["family"] == "omnibus"]
    pairs = table[table["family"] == "posthoc"]
    assert len(omnibus) == len(written["tests"]) and len(pairs) == len(written["posthoc"])
    for row, t in zip(omnibus.itertuples(), written["tests"]):
        assert (row.metric, row.method, row.p, row.statistic) == (
            t["metric"],
            t["test"],
            t["p"],
            t["statistic"],
        )
        assert row.n == t["n"] and bool(row.significant) == t["significant"]
        assert (
            row.a == ""
            and row.unit == {m["name"]: m["unit"] for m in written["metrics"]}[row.metric]
        )
    for row, t in zip(pairs.itertuples(), written["posthoc"]):
        assert (row.metric, row.method, row.a, row.b) == (t["metric"], t["method"], t["a"], t["b"])
        assert row.p == t["p"] and pd.isna(row.n)
    summary = report.to_pandas("summary")
    assert summary[["metric", "condition", "mean", "sd"]].to_dict("records") == [
        {k: e[k] for k in ("metric", "condition", "mean", "sd")}
        for e in sorted(
            written["table"],
            key=lambda e: (
                list(summary["metric"].unique()).index(e["metric"]),
                list(summary["condition"].unique()).index(e["condition"]),
            ),
        )
    ]
    assert len(report.to_pandas("values")) == len(pd.read_csv(EXAMPLE_VALUES))
    text = repr(report)
    assert "\n" not in text and len(text) < 400 and "kruskal_p_SAP_fle=0.000791776" in text
    visible = check_html(report._repr_html_())
    kruskal = [t for t in written["tests"] if t["test"] == "kruskal"][0]
    assert f"{kruskal['p']:.6g}" in visible and "NORMAL" in visible
    with pytest.raises(GaitsymError, match="expected 'tests'"):
        report.to_pandas("nonsense")


def test_the_study_table_in_long_format_holds_every_cell():
    from gaitsym.analysis.study import StudyResult

    table = pd.read_csv(GOLDEN_METRICS)
    table.insert(2, "impaired_side", "left")
    result = StudyResult("cohort", "mocap", "strides", table, pd.DataFrame(), pd.DataFrame())
    long = result.to_pandas()
    assert list(long.columns) == [
        "subject",
        "condition",
        "impaired_side",
        "quantity",
        "value",
        "unit",
    ]
    quantities = [c for c in table.columns if c not in ("subject", "condition", "impaired_side")]
    assert len(long) == len(table) * len(quantities)
    back = long.pivot(index=["subject", "condition"], columns="quantity", values="value")
    wide = table.set_index(["subject", "condition"])[quantities]
    pd.testing.assert_frame_equal(
        back.loc[wide.index, quantities], wide, check_names=False, check_exact=True
    )
    units = dict(zip(long["quantity"], long["unit"]))
    assert units["SAP_fle"] == "deg" and units["TAP_fle"] == "%" and units["HPI_human"] == ""
    # the statistics' input is the defined Table I cells of the same table
    finite = long[long["quantity"].isin(result.values()["metric"].unique()) & long["value"].notna()]
    assert len(finite) == len(result.values())
    text = repr(result)
    assert "\n" not in text and len(text) < 300 and "subjects=5" in text and "rows=20" in text
    visible = check_html(result._repr_html_())
    assert "SIM05" in visible and f"{table['SAP_fle'].iloc[1]:.6g}" in visible


@pytest.mark.slow
def test_a_trial_and_its_c3d_in_long_format_hold_the_same_numbers():
    import gaitsym

    if not COHORT_TRIAL.exists():
        pytest.skip(f"{COHORT_TRIAL} absent; create data/cohort with gaitsym simulate")
    c3d = gaitsym.read_trial(COHORT_TRIAL)
    points = c3d.to_pandas()
    assert list(points.columns) == ["frame", "time_s", "point", "group", "x", "y", "z", "unit"]
    assert len(points) == c3d.n_frames * len(c3d.point_labels)
    label = c3d.point_labels[0]
    one = points[points["point"] == label]
    np.testing.assert_array_equal(one[["x", "y", "z"]].to_numpy(), c3d.point(label))
    assert set(one["unit"]) == {c3d.point_unit} and set(one["group"]) == {"markers"}
    text = repr(c3d)
    assert "\n" not in text and len(text) < 400 and f"frames={c3d.n_frames}" in text
    assert str(c3d.n_frames) in check_html(c3d._repr_html_())

    subject = gaitsym.load_subject(COHORT_TRIAL.parents[2] / "subject.toml")
    trial = gaitsym.analyse_trial(c3d, subject=subject)
    curves = trial.to_pandas()
    assert list(curves.columns) == ["time_s", "frame", "side", "quantity", "value", "unit"]
    back = curves.pivot(index=["frame", "side"], columns="quantity", values="value")
    wide = trial.curves.set_index(["frame", "side"])
    for q in back.columns:
        np.testing.assert_array_equal(back[q].to_numpy(), wide.loc[back.index, q].to_numpy())
    strides = trial.to_pandas("strides")
    rom = strides[strides["quantity"] == "rom_deg"]
    np.testing.assert_array_equal(rom["value"].to_numpy(), trial.strides["rom_deg"].to_numpy())
    assert set(rom["unit"]) == {"deg"}
    assert set(strides.loc[strides["quantity"] == "foot_off_pct", "unit"]) == {"%"}
    text = repr(trial)
    assert "\n" not in text and len(text) < 400
    n_left = int((trial.strides["side"] == "left").sum())
    assert f"/{n_left} usable" in text
    mean_rom = trial.summary()["rom_deg"].iloc[0]
    assert f"{mean_rom:.6g}" in check_html(trial._repr_html_())


def test_the_stated_memory_per_tick_is_the_tables(hips_csv):
    from gaitsym.replay.outputs import TICK_BYTES

    result = replay_csv(hips_csv, impaired_side="right")
    ticks = result.tick_table  # open loop, no encoders: no matches_log, theta_deg, q_deg
    assert ticks.memory_usage(index=False).sum() == (TICK_BYTES - 1 - 16) * len(ticks)
