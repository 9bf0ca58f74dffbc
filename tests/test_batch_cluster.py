"""The Dask path of the execution layer on a real dask.distributed LocalCluster (2 worker
processes): the same results file as --jobs 1, with and without --upload, the bad items as
rows; a worker killed by its task is that item's row; a study's metrics computed on the
cluster equal those computed in this process."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from gaitsym.cli.main import main
from gaitsym.execution import LOST, run_tasks

pytestmark = pytest.mark.slow
distributed = pytest.importorskip("distributed")
COHORT = Path(__file__).resolve().parents[1] / "data" / "cohort"


@pytest.fixture(scope="module")
def cluster():
    import dask

    # one task per worker thread at a time, and a task that kills its worker is lost at once
    # (Dask's default retries it on 3 more workers): the tests can say which item was lost
    with dask.config.set(
        {
            "distributed.scheduler.allowed-failures": 0,
            "distributed.scheduler.worker-saturation": 1.0,
        }
    ):
        with distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as c:
            yield c.scheduler_address


def die_on_three(x: int) -> int:
    if x == 3:
        time.sleep(0.5)  # a real task runs a while: the worker's earlier results are reported
        os._exit(9)  # the worker process dies, as when the system kills it
    return x + 100


def test_batch_replay_on_the_cluster_gives_the_results_file_of_jobs_1(
    cluster, batch_logs, tmp_path, capsys
):
    argv = ["batch", "replay", str(batch_logs), "--quiet"]
    outs = {name: tmp_path / name for name in ("local", "cluster", "upload")}
    assert main(argv + ["--out", str(outs["local"])]) == 1  # notes.mcap failed
    assert main(argv + ["--out", str(outs["cluster"]), "--scheduler", cluster, "--timings"]) == 1
    assert main(argv + ["--out", str(outs["upload"]), "--scheduler", cluster, "--upload"]) == 1
    capsys.readouterr()
    local = (outs["local"] / "results.parquet").read_bytes()
    assert (outs["cluster"] / "results.parquet").read_bytes() == local
    assert (outs["upload"] / "results.parquet").read_bytes() == local
    import pandas as pd

    rows = pd.read_parquet(outs["cluster"] / "results.parquet")
    status = dict(zip(rows["input"].map(lambda p: Path(p).name), rows["status"]))
    assert status == {
        "notes.mcap": "failed",
        "other_system.csv": "ok",
        "s0.mcap": "ok",
        "s0_cut.mcap": "damaged",
        "s1.mcap": "ok",
        "s2.mcap": "ok",
    }
    workers = set(pd.read_csv(outs["cluster"] / "timings.csv")["worker"])
    assert all(w.startswith("tcp://127.0.0.1:") for w in workers)  # ran on the workers
    # an uploaded input that fails names the client's path, not the worker's copy
    error = rows.loc[rows["input"].str.endswith("notes.mcap"), "error"].item()
    assert error.startswith(str(batch_logs / "notes.mcap"))


def test_a_task_that_kills_its_worker_is_a_lost_row_and_the_others_complete(cluster):
    out = run_tasks(die_on_three, list(range(6)), scheduler=cluster)
    assert [o.value for o in out if o.index != 3] == [100, 101, 102, 104, 105]
    assert out[3].lost and out[3].error == LOST


def test_a_study_computed_on_the_cluster_equals_the_one_computed_here(cluster):
    from gaitsym.analysis import study as S

    if not (COHORT / "study.toml").exists():
        pytest.skip("data/cohort absent")
    spec = S.discover_study(COHORT, "mocap")
    here = S.compute_study(spec, use_logs=False)
    there = S.compute_study(spec, use_logs=False, scheduler=cluster)
    assert here.table.equals(there.table) and here.trials.equals(there.trials)
