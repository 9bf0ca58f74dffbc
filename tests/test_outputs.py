"""What ``gaitsym stats --out`` writes (gaitsym.analysis.outputs.write_outputs): the same files
whether the report is given or computed while the figures render, nothing when the statistics
fail; and how the figures are shared among worker processes."""

from __future__ import annotations

from pathlib import Path

import pytest

from gaitsym.analysis import stats
from gaitsym.analysis.outputs import write_outputs
from gaitsym.analysis.plots import share_by_cost
from gaitsym.errors import InputError

EXAMPLE = Path(__file__).resolve().parent / "data" / "stats_values_example.csv"


def _report():
    return stats.analyze(stats.read_values_csv(EXAMPLE))


@pytest.mark.slow  # two statistics runs and two Table I figures (~4 s)
def test_a_report_function_writes_the_same_files_as_the_report(tmp_path):
    given = write_outputs(tmp_path / "given", _report(), jobs=2)
    computed = write_outputs(tmp_path / "computed", _report, jobs=2)
    assert [p.name for p in given.files] == [p.name for p in computed.files]
    for a, b in zip(given.files, computed.files):
        assert a.read_bytes() == b.read_bytes(), a.name


def test_when_the_statistics_fail_nothing_is_written(tmp_path):
    def failing():
        raise InputError("no statistics today")

    out = tmp_path / "out"
    with pytest.raises(InputError, match="no statistics today"):
        write_outputs(out, failing)
    assert out.is_dir() and not any(out.iterdir())


@pytest.mark.parametrize(
    ("costs", "bins", "groups"),
    [
        ([1.0, 3.0, 2.0, 1.0], 2, [[1, 3], [2, 0]]),  # 3 | 2 + 1, then the last 1 on the 3
        ([1.0, 1.0, 1.0], 5, [[0], [1], [2]]),  # never more groups than items
        ([2.0, 1.0], 1, [[0, 1]]),
        ([], 2, []),
    ],
)
def test_figures_are_shared_costliest_first_to_the_least_loaded_worker(costs, bins, groups):
    assert share_by_cost(costs, bins) == groups
