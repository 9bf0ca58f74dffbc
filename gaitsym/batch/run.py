"""Many replays as tasks: :func:`batch_replay` (every input) and :func:`sweep` (every input x
every combination of a grid of controller parameters, each a counterfactual replay).

Each item runs as a task of :mod:`gaitsym.execution` (in this process, local worker processes
or a Dask cluster); its row comes back to this process, which alone writes the output folder:
``results.parquet`` (checkpointed every ``checkpoint_every`` finished items and at the end,
atomically), ``batch.json`` and, when asked, ``timings.csv``. A fault is a row: an input that
cannot be replayed, a task that raises, a worker that dies.
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gaitsym.batch.grid import GridAxis, combinations, parse_grid
from gaitsym.batch.inputs import find_inputs
from gaitsym.batch.results import (
    ResultsFolder,
    make_row,
    manifest,
    row_key,
    sort_rows,
    summary_row,
)
from gaitsym.control.config import to_toml
from gaitsym.errors import GaitsymError, InputError
from gaitsym.execution import Outcome, check_execution, run_tasks
from gaitsym.replay.inputs import ReplayOptions, is_rosbag2, replay_file
from gaitsym.vocabulary import ProgressFn

UPLOAD_LIMIT_BYTES = 64 * 1024 * 1024
"""The largest input sent to the workers as bytes (larger ones: shared storage)."""


@dataclass(frozen=True)
class ReplayItem:
    """One replay of a batch: the input as the client names it and the absolute path a
    worker reads it at, the sweep combination's overrides, the options; with uploads, the
    input's files (name -> bytes) or the error reading them."""

    input: str
    path: str
    overrides: tuple[str, ...]
    options: ReplayOptions
    files: tuple[tuple[str, bytes], ...] | None = None
    map_file: bytes | None = None
    read_error: str | None = None


def replay_item(item: ReplayItem) -> dict[str, Any]:
    """The task: replay one item, return its status and summary (raises when it cannot)."""
    if item.read_error is not None:
        raise InputError(item.read_error)
    if item.files is None:
        return _replay_at(Path(item.path), item)
    with tempfile.TemporaryDirectory(prefix="gaitsym-upload-") as tmp:
        local = Path(tmp) / Path(item.input).name
        if is_rosbag2_listing(item.files):
            local.mkdir()
            for fname, data in item.files:
                (local / fname).write_bytes(data)
        else:
            local.write_bytes(item.files[0][1])
        if item.map_file is not None:
            map_path = Path(tmp) / "map.toml"
            map_path.write_bytes(item.map_file)
            item = dataclasses.replace(
                item, options=dataclasses.replace(item.options, map_path=map_path)
            )
        return _replay_at(local, item)


def _replay_at(where: Path, item: ReplayItem) -> dict[str, Any]:
    try:
        result = replay_file(where, item.options, extra_overrides=item.overrides, keep_ticks=False)
    except GaitsymError as exc:  # name the input as the client knows it, wherever it ran
        raise InputError(str(exc).replace(str(where), item.input)) from None
    damaged = result.damaged
    return {
        "status": "damaged" if damaged is not None else "ok",
        "error": None if damaged is None else damaged.describe(),
        **summary_row(result),
    }


def is_rosbag2_listing(files: Sequence[tuple[str, bytes]]) -> bool:
    """Whether uploaded files are a rosbag2 folder's (they include its metadata.yaml)."""
    return any(name == "metadata.yaml" for name, _ in files)


class _Items(Sequence[ReplayItem]):
    """The items of a run, built when the execution layer takes them (an upload reads its
    input then, so the client holds only the inputs in flight)."""

    def __init__(
        self, specs: list[tuple[str, tuple[str, ...]]], options: ReplayOptions, upload: bool
    ):
        self.specs, self.options, self.upload = specs, options, upload
        # an upload carries the map too (read once: the run has already checked it)
        self.map_file = (
            Path(options.map_path).read_bytes() if upload and options.map_path is not None else None
        )

    def __len__(self) -> int:
        return len(self.specs)

    def __getitem__(self, i: Any) -> Any:
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        path, overrides = self.specs[i]
        where = os.path.abspath(path)  # a worker's working folder is not this one
        if not self.upload:
            return ReplayItem(path, where, overrides, self.options)
        files, error = _read_upload(Path(path))
        return ReplayItem(path, where, overrides, self.options, files, self.map_file, error)


def _read_upload(p: Path) -> tuple[tuple[tuple[str, bytes], ...] | None, str | None]:
    try:
        paths = sorted(q for q in p.iterdir() if q.is_file()) if is_rosbag2(p) else [p]
        size = sum(q.stat().st_size for q in paths)
        if size > UPLOAD_LIMIT_BYTES:
            return None, (
                f"{p}: {size / 1e6:.0f} MB, too large to send to the workers (limit "
                f"{UPLOAD_LIMIT_BYTES / 1e6:.0f} MB); put it on storage the workers read"
            )
        return tuple((q.name, q.read_bytes()) for q in paths), None
    except OSError as exc:
        return None, f"{p}: cannot read ({exc.strerror or exc})"


@dataclass(frozen=True)
class BatchResult:
    """What a batch or sweep did: the counts of this run and every row (sorted).

    - ``verb``: ``"batch replay"`` or ``"sweep"``; ``items``: the items of the run (inputs, or inputs
      x combinations);
    - ``done``, ``damaged``, ``failed``: how many this run replayed (damaged ones included in
      ``done``), with damage, or not at all; ``skipped``: ok rows kept from an earlier run
      (``resume``);
    - ``rows``: every row (this run's and the kept ones), as in ``results.parquet``;
      ``grid``: the sweep's axes (:class:`GridAxis`; empty for a batch); ``out``: the
      output folder (None: none written); ``timings``: seconds and worker per item run.
    """

    verb: str
    items: int
    done: int
    damaged: int
    failed: int
    skipped: int
    rows: tuple[dict[str, Any], ...]
    grid: tuple[GridAxis, ...] = ()
    out: Path | None = None
    timings: tuple[dict[str, Any], ...] = field(default=(), repr=False)

    @property
    def status(self) -> str:
        """``failed`` if any row failed, else ``damaged`` if any was damaged, else ``ok``."""
        statuses = {r["status"] for r in self.rows}
        return "failed" if "failed" in statuses else "damaged" if "damaged" in statuses else "ok"

    def to_dict(self) -> dict[str, Any]:
        """The JSON of ``--json``: counts and every row (missing values are null)."""
        return {
            "items": self.items,
            "done": self.done,
            "failed": self.failed,
            "skipped": self.skipped,
            "damaged": self.damaged,
            "out": None if self.out is None else str(self.out),
            "results": [dict(r) for r in self.rows],
        }

    def to_pandas(self) -> Any:
        """The rows as a DataFrame (the columns of ``results.parquet``)."""
        import pandas as pd

        from gaitsym.batch.results import columns

        return pd.DataFrame(list(self.rows), columns=list(columns(self.grid)))


def batch_replay(
    inputs: Sequence[str | os.PathLike[str]],
    out: str | os.PathLike[str] | None = None,
    *,
    options: ReplayOptions | None = None,
    jobs: int = 1,
    scheduler: str | None = None,
    upload: bool = False,
    resume: bool = False,
    force: bool = False,
    checkpoint_every: int = 25,
    timings: bool = False,
    progress: ProgressFn | None = None,
) -> BatchResult:
    """Replay every input (:func:`~gaitsym.batch.inputs.find_inputs`) with the same
    ``options``; one row per input in ``out/results.parquet`` (when ``out`` is given).

    ``jobs`` / ``scheduler``: where the replays run (:func:`gaitsym.execution.run_tasks`).
    ``upload``: send each input's bytes to the worker instead of its path (small inputs,
    workers without the client's storage). ``resume``: keep the rows of ``out`` whose status
    is ok and run only the other items; ``force``: replace earlier results. ``timings``: also
    write ``timings.csv`` (seconds and worker per item run).

    ``inputs``: files, folders searched for logs, rosbag2 folders or glob patterns.
    ``checkpoint_every`` (default 25): rewrite ``results.parquet`` after that many finished
    items, so an interrupted run can be resumed. ``progress(done, total)`` is called with
    the finished items (:data:`gaitsym.vocabulary.ProgressFn`, with the failed and running
    ones for a callback that has ``item_status``) whenever they change.
    """
    return _run(
        "batch replay",
        inputs,
        (),
        out,
        options,
        jobs=jobs,
        scheduler=scheduler,
        upload=upload,
        resume=resume,
        force=force,
        checkpoint_every=checkpoint_every,
        timings=timings,
        progress=progress,
    )


def sweep(
    logs: Sequence[str | os.PathLike[str]],
    grid: Sequence[str] | Mapping[str, Sequence[Any]] | Sequence[GridAxis],
    out: str | os.PathLike[str] | None = None,
    *,
    options: ReplayOptions | None = None,
    jobs: int = 1,
    scheduler: str | None = None,
    upload: bool = False,
    resume: bool = False,
    force: bool = False,
    checkpoint_every: int = 25,
    timings: bool = False,
    progress: ProgressFn | None = None,
) -> BatchResult:
    """Replay every log with every combination of ``grid`` (the cartesian product of its
    axes: :func:`~gaitsym.batch.grid.parse_grid`), each combination applied after the
    ``options``' overrides as an override would be: each row a counterfactual replay. One row
    per (log, combination), with a column per grid key.

    ``logs``: the inputs, as :func:`batch_replay`'s ``inputs``. ``out``, ``jobs``,
    ``scheduler``, ``upload``, ``resume``, ``force``, ``checkpoint_every``, ``timings`` and
    ``progress`` are those of :func:`batch_replay`."""
    axes = (
        tuple(grid) if grid and all(isinstance(a, GridAxis) for a in grid) else parse_grid(grid)  # type: ignore[arg-type]
    )
    return _run(
        "sweep",
        logs,
        axes,  # type: ignore[arg-type]
        out,
        options,
        jobs=jobs,
        scheduler=scheduler,
        upload=upload,
        resume=resume,
        force=force,
        checkpoint_every=checkpoint_every,
        timings=timings,
        progress=progress,
    )


def _options_record(options: ReplayOptions, axes: Sequence[GridAxis]) -> dict[str, Any]:
    return {
        "config_toml": None if options.config is None else to_toml(options.config),
        "overrides": list(options.overrides),
        "impaired_side": options.impaired_side,
        "grid": {a.key: list(a.texts) for a in axes},
    }


def _run(
    verb: str,
    inputs: Sequence[str | os.PathLike[str]],
    axes: tuple[GridAxis, ...],
    out_arg: str | os.PathLike[str] | None,
    options: ReplayOptions | None,
    *,
    jobs: int,
    scheduler: str | None,
    upload: bool,
    resume: bool,
    force: bool,
    checkpoint_every: int,
    timings: bool,
    progress: ProgressFn | None,
) -> BatchResult:
    options = options or ReplayOptions()
    check_execution(jobs, scheduler)
    if not (isinstance(checkpoint_every, int) and checkpoint_every >= 1):
        raise InputError(f"checkpoint interval {checkpoint_every!r}: expected an integer >= 1")
    combos = combinations(axes)
    for combo in combos:  # a bad key or value is one error before anything runs
        options.check([axes[k].overrides()[j] for k, j in enumerate(combo)])
    if options.map_path is not None:  # so is a bad map file
        from gaitsym.replay.mapping import load_map

        load_map(options.map_path)
    out = None if out_arg is None else Path(out_arg)
    if out is None and (resume or timings):
        raise InputError("resuming and timings need an output folder")
    paths = find_inputs(inputs, exclude=out)

    keys: list[tuple[Any, ...]] = []
    specs: list[tuple[str, tuple[str, ...]]] = []
    base: list[dict[str, Any]] = []
    for path in paths:
        for combo in combos:
            grid_values = {a.key: a.column_value(j) for a, j in zip(axes, combo)}
            base.append(make_row(axes, {"input": path, **grid_values}))
            keys.append(row_key(axes, base[-1]))
            specs.append((path, tuple(axes[k].overrides()[j] for k, j in enumerate(combo))))

    record = manifest(verb, _options_record(options, axes), len(specs))
    folder = None
    kept: dict[tuple[Any, ...], dict[str, Any]] = {}
    if out is not None:
        folder = ResultsFolder(
            out,
            axes,
            record,
            resume=resume,
            force=force,
            timings=timings,
            checkpoint_every=checkpoint_every,
        )
        wanted = set(keys)
        for row in folder.earlier_rows():
            key = row_key(axes, row)
            if row["status"] == "ok" and key in wanted:
                kept[key] = row
        folder.start(kept.values())
    todo = [i for i, k in enumerate(keys) if k not in kept]
    rows: dict[tuple[Any, ...], dict[str, Any]] = dict(kept)
    timing_rows: list[dict[str, Any]] = []

    def on_outcome(o: Outcome) -> None:
        i = todo[o.index]
        values = {"status": "failed", "error": o.error} if o.value is None else o.value
        row = make_row(axes, {**base[i], **values})
        rows[keys[i]] = row
        timing = {
            "input": row["input"],
            **{a.key: row[a.key] for a in axes},
            "status": row["status"],
            "seconds": o.seconds,
            "cpu_seconds": o.cpu_seconds,
            "worker": o.worker,
        }
        timing_rows.append(timing)
        if folder is not None:
            folder.add(row, timing)

    items = _Items([specs[i] for i in todo], options, upload)
    try:
        outcomes = run_tasks(
            replay_item,
            items,
            jobs=jobs,
            scheduler=scheduler,
            progress=progress,
            on_outcome=on_outcome,
        )
        if folder is not None:
            folder.finish()
    except BaseException:
        if folder is not None:  # an interrupted run leaves what it finished readable
            folder.checkpoint()
        raise
    finally:
        if folder is not None:
            folder.close()
    new = [rows[keys[todo[o.index]]] for o in outcomes]
    return BatchResult(
        verb=verb,
        items=len(specs),
        done=sum(r["status"] != "failed" for r in new),
        damaged=sum(r["status"] == "damaged" for r in new),
        failed=sum(r["status"] == "failed" for r in new),
        skipped=len(kept),
        rows=tuple(sort_rows(axes, rows.values())),
        grid=axes,
        out=out,
        timings=tuple(timing_rows),
    )
