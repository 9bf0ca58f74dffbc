"""The execution layer: in-process and local processes give the same outcomes in the same
order; a task that raises and a worker that dies are outcomes, everything else completes;
without dask, a scheduler address is a one-line error naming the install command."""

from __future__ import annotations

import os
import sys

import pytest

from gaitsym.cli.main import main
from gaitsym.errors import GaitsymError, InputError
from gaitsym.execution import (
    DASK_INSTALL,
    LOST,
    WorkerLost,
    check_execution,
    run_tasks,
)


def square(x: int) -> int:
    if x == 3:
        raise InputError("item 3: refused\nsecond line")
    if x == 4:
        raise ZeroDivisionError("division by zero")
    return x * x


def die_on_five(x: int) -> int:
    if x == 5:
        os._exit(9)  # the worker process dies without a word, as when it is killed
    return -x


def fail_plain(x: int) -> int:
    if x == 1:
        raise ValueError("plain failure")
    return x


@pytest.mark.parametrize("jobs", [1, 2])
def test_outcomes_are_in_item_order_and_errors_are_one_line_rows(jobs):
    seen: list[int] = []
    counts: list[tuple[int, int | None]] = []
    out = run_tasks(
        square,
        list(range(6)),
        jobs=jobs,
        on_outcome=lambda o: seen.append(o.index),
        progress=lambda done, total: counts.append((done, total)),
    )
    assert [o.index for o in out] == list(range(6))
    assert [o.value for o in out] == [0, 1, 4, None, None, 25]
    assert out[3].error == "item 3: refused second line"
    assert out[4].error.startswith("internal error: ZeroDivisionError: division by zero")
    assert sorted(seen) == list(range(6))
    # (finished, items) from 0, each step once, up to every item (the two failures count)
    assert counts[0] == (0, 6) and counts[-1] == (6, 6)
    assert [d for d, _ in counts] == sorted(set(d for d, _ in counts))


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_callback_with_item_status_also_hears_failed_and_running_items(jobs):
    class Bar:
        def __init__(self):
            self.calls: list[tuple[int, int, int]] = []
            self.status = (0, 0)

        def item_status(self, failed, running):
            self.status = (failed, running)

        def __call__(self, done, total):
            self.calls.append((done, *self.status))

    bar = Bar()
    run_tasks(square, list(range(6)), jobs=jobs, progress=bar)
    # items 3 and 4 fail (see square); at most `jobs` run at once; all finish
    assert bar.calls[-1] == (6, 2, 0)
    assert all(0 <= running <= jobs for _, _, running in bar.calls)
    assert any(running > 0 for _, _, running in bar.calls)
    assert [f for _, f, _ in bar.calls] == sorted(f for _, f, _ in bar.calls)


def test_a_worker_that_dies_is_a_lost_item_and_every_other_item_completes():
    out = run_tasks(die_on_five, list(range(8)), jobs=2)
    assert [o.value for o in out if o.index != 5] == [-i for i in range(8) if i != 5]
    assert out[5].lost and out[5].error == LOST and not out[5].ok
    assert sum(o.lost for o in out) == 1  # the other task in flight was rerun, not blamed


@pytest.mark.parametrize("jobs", [1, 2])
def test_raise_errors_raises_the_task_error_itself(jobs):
    with pytest.raises(ValueError, match="plain failure"):
        run_tasks(fail_plain, [0, 1, 2], jobs=jobs, raise_errors=True)


def test_raise_errors_turns_a_dead_worker_into_a_gaitsym_error():
    with pytest.raises(WorkerLost) as info:
        run_tasks(die_on_five, [4, 5, 6], jobs=2, raise_errors=True)
    assert isinstance(info.value, GaitsymError) and info.value.exit_code == 1


@pytest.mark.parametrize(
    "jobs, scheduler, message",
    [
        (0, None, "jobs = 0"),
        (True, None, "jobs = True"),
        (2, "tcp://127.0.0.1:8786", "not both"),
        (1, "  ", "scheduler"),
    ],
)
def test_bad_execution_options_are_refused(jobs, scheduler, message):
    with pytest.raises(InputError, match=message):
        check_execution(jobs, scheduler)


def test_no_items_no_work():
    assert run_tasks(square, [], jobs=2) == []
    called: list[str] = []
    assert run_tasks(square, [], jobs=2, meanwhile=lambda: called.append("x")) == []
    assert called == ["x"]  # the caller's own work is done even when there are no tasks


def wait_for_file(path: str) -> str:
    """A task that can only finish once the caller's ``meanwhile`` has created ``path``."""
    import time

    for _ in range(2000):  # 20 s, then fail instead of hanging the suite
        if os.path.exists(path):
            return "saw it"
        time.sleep(0.01)
    return "timed out"


def test_meanwhile_runs_in_this_process_while_the_workers_run_the_tasks(tmp_path):
    marker = tmp_path / "meanwhile-ran"
    where: list[int] = []

    def meanwhile() -> None:
        where.append(os.getpid())
        marker.write_text("")

    paths = [str(marker)] * 3  # three tasks on two workers: the third is sent after meanwhile
    out = run_tasks(wait_for_file, paths, jobs=2, raise_errors=True, meanwhile=meanwhile)
    assert [o.value for o in out] == ["saw it"] * 3 and where == [os.getpid()]


def touch(path: str) -> None:
    open(path, "w").close()


def test_in_process_meanwhile_comes_first_and_its_error_stops_the_tasks(tmp_path):
    order: list[str] = []
    run_tasks(order.append, ["task"], meanwhile=lambda: order.append("meanwhile"))
    assert order == ["meanwhile", "task"]

    def refuse() -> None:
        raise InputError("the caller's work failed")

    paths = [str(tmp_path / f"task-{i}") for i in range(3)]
    with pytest.raises(InputError, match="the caller's work failed"):
        run_tasks(touch, paths, jobs=2, meanwhile=refuse)
    assert not os.path.exists(paths[2])  # sent only after meanwhile: never


def test_without_dask_a_scheduler_is_a_one_line_error_naming_the_install(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    with pytest.raises(InputError) as info:
        run_tasks(square, [1, 2], scheduler="tcp://127.0.0.1:8786")
    assert DASK_INSTALL in str(info.value) and "\n" not in str(info.value)
    assert run_tasks(square, [1, 2], jobs=2)[1].value == 4  # local processes still work


def test_the_cli_says_it_in_one_line_and_refuses_jobs_with_a_scheduler(
    monkeypatch, tmp_path, capsys
):
    monkeypatch.setitem(sys.modules, "distributed", None)
    log = tmp_path / "x.mcap"
    log.write_bytes(b"not a log")
    out = str(tmp_path / "out")
    argv = ["batch", "replay", str(log), "--out", out, "--quiet"]
    assert main(argv + ["--scheduler", "tcp://127.0.0.1:8786"]) == 2
    err = capsys.readouterr().err
    assert "pip install 'gaitsym[dask]'" in err and err.count("\n") == 1
    assert main(argv + ["--scheduler", "tcp://127.0.0.1:8786", "--jobs", "2"]) == 2
    assert "not both" in capsys.readouterr().err
    # the environment's scheduler is the default, an explicit --jobs wins over it
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", "tcp://127.0.0.1:8786")
    assert main(argv) == 2
    assert "gaitsym[dask]" in capsys.readouterr().err
    assert main(argv + ["--jobs", "1"]) == 1  # ran locally: the one input failed as a row


def test_the_command_line_default_is_one_worker_per_usable_cpu(monkeypatch):
    import argparse
    import os

    from gaitsym.cli._execution import execution

    def args(**kw):
        return argparse.Namespace(**{"jobs": None, "scheduler": None, **kw})

    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    assert execution(args()) == {"jobs": usable, "scheduler": None}
    assert execution(args(jobs=1)) == {"jobs": 1, "scheduler": None}
    # a cluster (named, or from the environment) runs the tasks: no local pool beside it
    assert execution(args(scheduler="tcp://h:1")) == {"jobs": 1, "scheduler": "tcp://h:1"}
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", "tcp://h:2")
    assert execution(args()) == {"jobs": 1, "scheduler": "tcp://h:2"}
    assert execution(args(jobs=3)) == {"jobs": 3, "scheduler": None}
    if hasattr(os, "sched_setaffinity") and usable > 1:  # the affinity mask narrows it
        monkeypatch.delenv("DASK_SCHEDULER_ADDRESS")
        mask = os.sched_getaffinity(0)
        try:
            os.sched_setaffinity(0, {min(mask)})
            assert execution(args())["jobs"] == 1
        finally:
            os.sched_setaffinity(0, mask)
