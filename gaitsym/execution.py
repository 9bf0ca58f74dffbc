"""Run many independent tasks: in this process, in local worker processes, or on a Dask cluster.

The one execution layer of gaitsym's batch work (``gaitsym batch replay``, ``gaitsym sweep``,
``gaitsym simulate``, ``gaitsym stats --subjects``; docs/scale-out.md). A task is a
module-level function applied to one item; :func:`run_tasks` applies it to every item and
returns one :class:`Outcome` per item, in the order of the items, whatever ran where:

- ``jobs=1`` (the default): one after the other in this process, so tracebacks and profilers
  see the task itself;
- ``jobs=N``: ``N`` local worker processes (``concurrent.futures.ProcessPoolExecutor``);
- ``scheduler=ADDRESS``: the workers of a ``dask.distributed`` cluster (``dask scheduler`` and
  ``dask worker``, dask-jobqueue, Kubernetes, a ``LocalCluster``). Dask is an optional
  dependency: ``pip install 'gaitsym[dask]'``.

Faults are outcomes, not crashes (unless ``raise_errors``): a task that raises gives an
outcome with a one-line ``error``; a worker that dies gives one with ``lost=True``, and every
other item completes. Only the caller (the client) sees the values; tasks write no shared
output. Nothing here reads the clock for a result: ``Outcome.seconds`` and ``Outcome.worker``
say where and how long a task ran, for an optional timings file only.
"""

from __future__ import annotations

import os
import sys
import time
import uuid
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from gaitsym.errors import GaitsymError, InputError
from gaitsym.vocabulary import ProgressFn

DASK_INSTALL = "pip install 'gaitsym[dask]'"
"""How to install the optional Dask support."""
CONNECT_TIMEOUT_S = 10
"""How long to wait for a Dask scheduler before saying it cannot be reached."""
LOST = (
    "the worker running it died (killed, or crashed: out of memory, a segfault) and the task "
    "could not be completed"
)
"""The error of an item whose worker died (the same text for local processes and Dask)."""


class WorkerLost(GaitsymError):
    """A worker process died while it ran a task (with ``raise_errors``: exit code 1)."""

    exit_code = 1


class TasksFailed(GaitsymError):
    """Some tasks of a job that needs all of them failed (exit code 1); the message lists them."""

    exit_code = 1


@dataclass(frozen=True)
class Outcome:
    """What became of one item: its value, or a one-line error."""

    index: int
    value: Any = None
    error: str | None = None
    """One line: the task's error (a GaitsymError's message, or 'internal error: ...')."""
    lost: bool = False
    """The worker running the task died (``error`` says so)."""
    seconds: float = 0.0
    """Wall time of the task where it ran (for a timings file; never part of a result)."""
    worker: str = ""
    """Where it ran: ``in-process``, ``pid N`` (a local worker) or a Dask worker's address."""
    cpu_seconds: float = 0.0
    """CPU time of the task's process while it ran (below ``seconds`` when the worker waited
    for a core: a loaded machine)."""

    @property
    def ok(self) -> bool:
        """Whether the task returned a value."""
        return self.error is None


def one_line(exc: BaseException) -> str:
    """An exception as the one line a results row holds."""
    text = " ".join(str(exc).split())
    if isinstance(exc, GaitsymError):
        return text
    if isinstance(exc, ImportError):
        return f"a module is missing where the task ran: {type(exc).__name__}: {text}"
    return f"internal error: {type(exc).__name__}: {text} (a bug in gaitsym; please report it)"


def check_execution(jobs: int, scheduler: str | None) -> None:
    """Refuse a number of worker processes < 1, a scheduler address that is not a string, both
    at once, or a scheduler address when dask.distributed is not installed."""
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InputError(f"jobs = {jobs!r}: expected an integer >= 1 (1 runs in this process)")
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
        raise InputError(
            f"scheduler = {scheduler!r}: expected a Dask scheduler address such as tcp://host:8786"
        )
    if scheduler is not None and jobs != 1:
        raise InputError(
            "give a number of local worker processes or a Dask scheduler address, not both"
        )
    if scheduler is not None:
        _dask_client_class()  # dask installed? (a one-line error before any work starts)


def _call(
    fn: Callable[[Any], Any], item: Any, record: bool
) -> tuple[Any, str | None, float, str, float]:
    """Run one task where it is sent: (value, error line, seconds, worker, CPU seconds)."""
    worker = f"pid {os.getpid()}"
    if "distributed" in sys.modules:  # on a Dask worker: its address
        try:
            worker = sys.modules["distributed"].get_worker().address
        except (ValueError, AttributeError):
            pass
    t0, c0 = time.perf_counter(), time.process_time()
    if not record:
        value = fn(item)
        return value, None, time.perf_counter() - t0, worker, time.process_time() - c0
    try:
        value = fn(item)
    except Exception as exc:  # a fault is an outcome: the caller decides what it means
        return None, one_line(exc), time.perf_counter() - t0, worker, time.process_time() - c0
    return value, None, time.perf_counter() - t0, worker, time.process_time() - c0


def run_tasks(
    fn: Callable[[Any], Any],
    items: Sequence[Any],
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    raise_errors: bool = False,
    progress: ProgressFn | None = None,
    on_outcome: Callable[[Outcome], None] | None = None,
    meanwhile: Callable[[], None] | None = None,
) -> list[Outcome]:
    """Apply ``fn`` to every item; one :class:`Outcome` per item, in the order of ``items``.

    ``fn`` must be a module-level function and the items picklable when they run elsewhere
    than in this process (``jobs > 1`` or ``scheduler``); an item is taken from ``items``
    only when it is sent (a lazy sequence keeps only the items in flight in memory).
    ``on_outcome`` is called in this process as each item finishes (in completion order:
    checkpoint there); ``progress(finished, len(items))`` (:data:`gaitsym.vocabulary.ProgressFn`:
    items that returned or failed, of all items) once at the start and whenever ``finished``
    changes. With ``raise_errors`` the first task error is
    raised as it was raised (a worker's death as :class:`WorkerLost`) instead of becoming an
    outcome. ``KeyboardInterrupt`` always propagates (pending tasks are cancelled).
    ``meanwhile()`` is called once in this process as soon as the first tasks have been sent,
    so that the caller's own work overlaps with theirs (in-process runs call it first); the
    tasks after the first ``jobs`` are sent when it has returned (so give each worker one
    long task, as :func:`gaitsym.analysis.plots.render_figures` does), and an exception it
    raises cancels the tasks not yet sent and propagates.
    """
    check_execution(jobs, scheduler)
    results: list[Outcome | None] = [None] * len(items)
    state = {"done": 0, "failed": 0}

    def emit(outcome: Outcome) -> None:
        results[outcome.index] = outcome
        state["done" if outcome.ok else "failed"] += 1
        if on_outcome is not None:
            on_outcome(outcome)

    item_status = getattr(progress, "item_status", None)  # see ProgressFn
    last: list[tuple[int, int] | None] = [None]  # what the callback heard last

    def report(running: int) -> None:  # called as tasks start and finish
        finished = state["done"] + state["failed"]
        now = (finished, running if item_status is not None else 0)
        if progress is None or now == last[0]:
            return
        last[0] = now
        if item_status is not None:
            item_status(state["failed"], running)
        progress(finished, len(items))

    report(0)
    if not items or scheduler is None and (jobs == 1 or len(items) == 1):
        if meanwhile is not None:
            meanwhile()
    if not items:
        return []
    if scheduler is not None:
        _run_dask(fn, items, scheduler, not raise_errors, emit, report, meanwhile)
    elif jobs == 1 or len(items) == 1:
        for i in range(len(items)):
            report(1)
            value, error, seconds, _, cpu = _call(fn, items[i], not raise_errors)
            emit(Outcome(i, value, error, False, seconds, "in-process", cpu))
            report(0)
    else:
        _run_local(fn, items, jobs, not raise_errors, emit, report, meanwhile)
    return [r for r in results if r is not None]


def _run_local(
    fn: Callable[[Any], Any],
    items: Sequence[Any],
    jobs: int,
    record: bool,
    emit: Callable[[Outcome], None],
    report: Callable[[int], None],
    meanwhile: Callable[[], None] | None,
) -> None:
    """Local worker processes, at most ``jobs`` tasks in flight (so every task in flight is
    running). When a worker dies the pool breaks and every task in flight fails with it; the
    one that killed it is then found by running each of them alone in a fresh pool."""
    from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    queue: deque[int] = deque(range(len(items)))
    suspects: deque[int] = deque()
    while queue or suspects:
        alone = bool(suspects)
        source = suspects if alone else queue
        width = 1 if alone else min(jobs, len(queue))
        broken: list[int] = []
        with ProcessPoolExecutor(max_workers=width) as pool:
            running: dict[Future[Any], int] = {}
            try:
                while True:
                    while source and len(running) < width and not broken:
                        i = source.popleft()
                        running[pool.submit(_call, fn, items[i], record)] = i
                    report(len(running))
                    if meanwhile is not None:  # the first tasks run: the caller's turn
                        call, meanwhile = meanwhile, None
                        call()
                    if not running:
                        break
                    finished, _ = wait(running, return_when=FIRST_COMPLETED)
                    for fut in finished:
                        i = running.pop(fut)
                        try:
                            value, error, seconds, worker, cpu = fut.result()
                        except BrokenProcessPool:
                            broken.append(i)
                            continue
                        emit(Outcome(i, value, error, False, seconds, worker, cpu))
            except BaseException:
                for fut in running:
                    fut.cancel()
                raise
        if not broken:
            continue
        if not record:
            raise WorkerLost(
                f"a worker process died while it ran {len(broken)} task(s) (killed, or "
                "crashed: out of memory, a segfault); nothing was computed"
            )
        if alone or len(broken) == 1:
            for i in broken:
                emit(Outcome(i, None, LOST, True, 0.0, "local process"))
        else:  # any of them may have killed it: run each alone to find out
            suspects.extend(sorted(broken))
        report(0)


def _dask_client_class() -> Any:
    try:
        from distributed import Client
    except ImportError:
        raise InputError(
            "a Dask scheduler address was given, but dask.distributed is not installed here: "
            f"{DASK_INSTALL} (or give a number of local worker processes)"
        ) from None
    return Client


def _gaitsym_version() -> str:
    """The gaitsym version of a Dask worker (checked against the client's)."""
    from gaitsym._version import __version__

    return __version__


def _connect(client_class: Any, address: str) -> Any:
    try:
        return client_class(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError(
            f"cannot reach the Dask scheduler at {address} ({' '.join(str(exc).split())}); "
            "check the address and that `dask scheduler` runs there"
        ) from None


def _check_workers(client: Any, address: str) -> int:
    """The number of worker threads; refuses a cluster without workers or whose workers run
    another gaitsym version (or none)."""
    from gaitsym._version import __version__

    try:
        versions = client.run(_gaitsym_version)
    except ImportError as exc:
        raise InputError(
            f"a worker of the Dask cluster at {address} cannot import gaitsym ({exc}); install "
            f"gaitsym {__version__} on every worker"
        ) from None
    other = {w: v for w, v in versions.items() if v != __version__}
    if other:
        worker, version = sorted(other.items())[0]
        raise InputError(
            f"the Dask worker {worker} runs gaitsym {version}, this client {__version__}: "
            "install the same version everywhere (results must not depend on where they ran)"
        )
    threads = sum(client.nthreads().values())
    if threads == 0:
        raise InputError(
            f"the Dask cluster at {address} has no worker; start some with `dask worker {address}`"
        )
    return int(threads)


def _run_dask(
    fn: Callable[[Any], Any],
    items: Sequence[Any],
    address: str,
    record: bool,
    emit: Callable[[Outcome], None],
    report: Callable[[int], None],
    meanwhile: Callable[[], None] | None,
) -> None:
    """The workers of a dask.distributed cluster. Up to four tasks per worker thread are in
    flight (the cluster stays busy while results travel, and a killed client loses little);
    a task whose worker dies is retried by Dask on another worker up to its
    ``distributed.scheduler.allowed-failures`` limit, then it is lost."""
    client_class = _dask_client_class()  # a one-line error when dask is not installed
    from distributed import as_completed

    try:
        from distributed import KilledWorker
    except ImportError:  # older releases
        from distributed.scheduler import KilledWorker

    prefix = f"gaitsym-{getattr(fn, '__name__', 'task')}-{uuid.uuid4().hex[:12]}"
    with _connect(client_class, address) as client:
        threads = _check_workers(client, address)
        window = 4 * threads
        queue: deque[int] = deque(range(len(items)))
        running: dict[Any, int] = {}
        pending = as_completed(loop=client.loop)

        def refill() -> None:
            while queue and len(running) < window:
                i = queue.popleft()
                fut = client.submit(
                    _call, fn, items[i], record, key=f"{prefix}-{i}", pure=False, retries=0
                )
                running[fut] = i
                pending.add(fut)
            report(min(len(running), threads))

        try:
            refill()
            if meanwhile is not None:
                meanwhile()
            for fut in pending:
                i = running.pop(fut)
                if fut.status == "finished":
                    value, error, seconds, worker, cpu = fut.result()
                    emit(Outcome(i, value, error, False, seconds, worker, cpu))
                else:
                    exc = fut.exception() if fut.status == "error" else None
                    if isinstance(exc, KilledWorker) or exc is None:
                        if not record:
                            raise WorkerLost(f"item {i}: {LOST}")
                        emit(Outcome(i, None, LOST, True, 0.0, "dask"))
                    elif not record:
                        raise exc
                    else:  # raised outside the task itself (e.g. unpickling on the worker)
                        emit(Outcome(i, None, one_line(exc), False, 0.0, "dask"))
                fut.release()
                refill()
        except BaseException:
            client.cancel(list(running))
            raise
