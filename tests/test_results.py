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
COHORT_LOG = ROOT / "data" / "cohort" / "SIM01" / "sessions" / "S1.mcap"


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
