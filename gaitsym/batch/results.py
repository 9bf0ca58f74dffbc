"""The results of a batch: one row per item, ``DIR/results.parquet``, ``DIR/batch.json``.

Rows are also appended to ``DIR/results.journal.jsonl`` as each item finishes, and
results.parquet is rewritten every N items and at the end; a killed run therefore loses only
the items that were running, and a resumed run reads both files.

A row holds the item (``input``, a sweep's grid values), its ``status`` (``ok``, ``damaged``:
replayed from the intact part of a damaged file, ``failed``: nothing replayed), a one-line
``error`` and the replay's summary (:data:`SUMMARY_COLUMNS`). Rows are sorted by input and
then grid values and hold no wall-clock value, so the file's bytes do not depend on where or
in which order the items ran. ``batch.json`` records what produced the rows (so a resumed
run cannot mix options) and whether the run completed.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from gaitsym._version import __version__
from gaitsym.batch.grid import GridAxis
from gaitsym.errors import InputError
from gaitsym.fileio import atomic_path, output_folder, write_text_atomic
from gaitsym.replay.result import ASYMMETRY_FIELDS, ReplayResult

RESULTS_FILE = "results.parquet"
JOURNAL_FILE = "results.journal.jsonl"
"""Rows finished since the last checkpoint of results.parquet, one JSON object a line
(appended as each item finishes; removed when the run completes)."""
MANIFEST_FILE = "batch.json"
TIMINGS_FILE = "timings.csv"
OUTPUT_FILES = (RESULTS_FILE, JOURNAL_FILE, MANIFEST_FILE, TIMINGS_FILE)
STATUSES = ("ok", "damaged", "failed")

# name -> type (str, bool, int, float); every value may be null
SUMMARY_COLUMNS: dict[str, str] = {
    "verdict": "str",
    "counterfactual": "bool",
    "torque_loop": "bool",
    "subject": "str",
    "condition": "str",
    "protocol_phase": "str",
    "impaired_side": "str",
    "ticks": "int",
    "duration_s": "float",
    "gap_ticks": "int",
    "first_divergence_tick": "int",
    "first_divergence_time_s": "float",
    "first_divergence_field": "str",
    "stride_frequency_left_hz": "float",
    "stride_frequency_right_hz": "float",
    "bo_episodes": "int",
    "bo_converged": "bool",
    "bo_episodes_to_stop": "int",
    "bo_gait_cycles": "int",
    "bo_duration_s": "float",
    "bo_k_theta": "float",
    "bo_k_varphi": "float",
    "bo_k_phi": "float",  # deprecated alias of bo_k_varphi
    "asymmetry_gait_cycles": "int",
    **{f"mean_abs_{k}": "float" for k in ASYMMETRY_FIELDS},
}
"""The replay's summary in a row (docs/scale-out.md says what each column means)."""


def summary_row(result: ReplayResult) -> dict[str, Any]:
    """The :data:`SUMMARY_COLUMNS` of one replay."""
    d, opt = result.first_divergence, result.optimization
    info = result.session_info or {}
    asym = result.asymmetry
    return {
        "verdict": result.verdict,
        "counterfactual": result.counterfactual,
        "torque_loop": result.torque_loop,
        "subject": info.get("subject") or None,
        "condition": info.get("condition") or None,
        "protocol_phase": info.get("protocol_phase") or None,
        "impaired_side": result.config.impaired_side,
        "ticks": result.ticks,
        "duration_s": result.duration_s,
        "gap_ticks": result.gap_ticks,
        "first_divergence_tick": None if d is None else d.tick,
        "first_divergence_time_s": None if d is None else d.time_s,
        "first_divergence_field": None if d is None else d.field,
        "stride_frequency_left_hz": result.stride_frequency_hz["left"],
        "stride_frequency_right_hz": result.stride_frequency_hz["right"],
        "bo_episodes": len(result.episodes),
        "bo_converged": None if opt is None else opt.converged,
        "bo_episodes_to_stop": opt.episodes if opt is not None and opt.converged else None,
        "bo_gait_cycles": None if opt is None else opt.gait_cycles,
        "bo_duration_s": None if opt is None else opt.duration_s,
        "bo_k_theta": None if opt is None else opt.k_theta,
        "bo_k_varphi": None if opt is None else opt.k_varphi,
        "bo_k_phi": None if opt is None else opt.k_varphi,
        "asymmetry_gait_cycles": asym.get("gait_cycles", 0),
        **{f"mean_abs_{k}": asym.get(f"mean_abs_{k}") for k in ASYMMETRY_FIELDS},
    }


def columns(axes: Sequence[GridAxis]) -> dict[str, str]:
    """Every column of a results row, in order, with its type."""
    return {
        "input": "str",
        **{a.key: a.kind for a in axes},
        "status": "str",
        "error": "str",
        **SUMMARY_COLUMNS,
    }


def _clean(value: Any, kind: str) -> Any:
    """A value as the column stores it (NaN is null: one missing-value marker)."""
    if value is None:
        return None
    if kind == "float":
        x = float(value)
        return x if math.isfinite(x) else None
    if kind == "int":
        return int(value)
    if kind == "bool":
        return bool(value)
    return str(value)


def make_row(axes: Sequence[GridAxis], values: Mapping[str, Any]) -> dict[str, Any]:
    """A complete row (every column, cleaned) from the values given (others null)."""
    return {name: _clean(values.get(name), kind) for name, kind in columns(axes).items()}


def row_key(axes: Sequence[GridAxis], row: Mapping[str, Any]) -> tuple[Any, ...]:
    """What identifies an item: its input and grid values."""
    return (row["input"], *(row[a.key] for a in axes))


def sort_rows(axes: Sequence[GridAxis], rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows by input, then by each grid value (numbers numerically)."""
    return sorted(rows, key=lambda r: row_key(axes, r))


def _arrow_schema(axes: Sequence[GridAxis]) -> Any:
    import pyarrow as pa

    types = {"str": pa.string(), "bool": pa.bool_(), "int": pa.int64(), "float": pa.float64()}
    return pa.schema([(name, types[kind]) for name, kind in columns(axes).items()])


def write_results(path: Path, axes: Sequence[GridAxis], rows: Sequence[dict[str, Any]]) -> None:
    """``rows`` (sorted) as Parquet at ``path``, atomically."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pylist(sort_rows(axes, rows), schema=_arrow_schema(axes))
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, compression="zstd")


def read_results(path: Path, axes: Sequence[GridAxis]) -> list[dict[str, Any]]:
    """The rows of an earlier run's results file (its columns must be this run's)."""
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except (OSError, ValueError) as exc:
        raise InputError(
            f"{path}: cannot read the earlier results ({' '.join(str(exc).split())}); replace "
            "them or choose another output folder"
        ) from None
    want = list(columns(axes))
    if table.column_names != want:
        raise InputError(
            f"{path}: its columns are not those of this run (another grid or version?); "
            "replace the results or choose another output folder"
        )
    rows: list[dict[str, Any]] = table.to_pylist()
    return rows


def manifest(verb: str, options: Mapping[str, Any], items: int) -> dict[str, Any]:
    """What ``batch.json`` records (``complete`` and the counts are added as the run goes)."""
    return {"gaitsym": __version__, "verb": verb, "options": dict(options), "items": items}


def check_manifest(path: Path, expected: Mapping[str, Any]) -> None:
    """Refuse to resume a run whose results came from another verb, version or options."""
    try:
        earlier = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise InputError(
            f"{path}: cannot read the earlier run's record ({exc}); replace the results or "
            "choose another output folder"
        ) from None
    for key in ("verb", "gaitsym", "options"):
        if earlier.get(key) != expected[key]:
            what = {"verb": "another command", "gaitsym": "another gaitsym version"}.get(
                key, "other options"
            )
            detail = ""
            if key == "options":
                diff = sorted(
                    k
                    for k in set(earlier.get(key) or {}) | set(expected[key])
                    if (earlier.get(key) or {}).get(k) != expected[key].get(k)
                )
                detail = f" ({', '.join(diff)} differ)"
            raise InputError(
                f"{path.parent}: its results were made by {what}{detail}; resuming would mix "
                "them: replace them or choose another output folder"
            )


def write_manifest(path: Path, record: Mapping[str, Any]) -> None:
    """``batch.json``, atomically."""
    write_text_atomic(path, json.dumps(record, indent=1, sort_keys=False) + "\n")


def write_timings(path: Path, axes: Sequence[GridAxis], timings: Sequence[dict[str, Any]]) -> None:
    """``timings.csv``: input, grid values, status, seconds, CPU seconds, worker (this run's
    items)."""
    import csv
    import io

    buf = io.StringIO()
    names = ["input", *(a.key for a in axes), "status", "seconds", "cpu_seconds", "worker"]
    writer = csv.DictWriter(buf, fieldnames=names, lineterminator="\n")
    writer.writeheader()
    for t in sorted(timings, key=lambda r: row_key(axes, r)):
        writer.writerow(
            {**t, "seconds": f"{t['seconds']:.3f}", "cpu_seconds": f"{t['cpu_seconds']:.3f}"}
        )
    write_text_atomic(path, buf.getvalue())


class ResultsFolder:
    """The output folder of a batch run: earlier rows (to resume), the journal, checkpoints
    of results.parquet, and the files of a completed run."""

    def __init__(
        self,
        out: Path,
        axes: Sequence[GridAxis],
        record: Mapping[str, Any],
        *,
        resume: bool,
        force: bool,
        timings: bool,
        checkpoint_every: int,
    ) -> None:
        self.out, self.axes, self.record = out, tuple(axes), dict(record)
        self.timings, self.checkpoint_every = timings, checkpoint_every
        self.rows: dict[tuple[Any, ...], dict[str, Any]] = {}
        self.timing_rows: list[dict[str, Any]] = []
        self._unsaved = 0
        self._journal: Any = None
        if out.exists() and not out.is_dir():
            raise InputError(f"{out}: exists and is not a folder; choose another output folder")
        journal = out / JOURNAL_FILE
        earlier = (out / RESULTS_FILE).exists() or (journal.exists() and journal.stat().st_size > 0)
        if earlier and not (resume or force):
            raise ResultsExist(
                f"{out}: holds the results of an earlier run; resume it or replace it", out
            )
        output_folder(out)
        self.resume = resume and earlier
        if force and not resume:
            for name in OUTPUT_FILES:
                if (out / name).exists():
                    (out / name).unlink()

    def earlier_rows(self) -> list[dict[str, Any]]:
        """The rows of the run being resumed: results.parquet, then the journal's (a later row
        of an item wins). Refuses results of another verb, version or options."""
        if not self.resume:
            return []
        if (self.out / MANIFEST_FILE).exists():
            check_manifest(self.out / MANIFEST_FILE, self.record)
        rows: dict[tuple[Any, ...], dict[str, Any]] = {}
        if (self.out / RESULTS_FILE).exists():
            for row in read_results(self.out / RESULTS_FILE, self.axes):
                rows[row_key(self.axes, row)] = row
        for row in read_journal(self.out / JOURNAL_FILE, self.axes):
            rows[row_key(self.axes, row)] = row
        return list(rows.values())

    def start(self, kept: Iterable[dict[str, Any]]) -> None:
        """Begin the run with the rows kept from an earlier one: batch.json says it is not
        complete, the journal holds the kept rows and then every row as it finishes."""
        self.rows = {row_key(self.axes, r): r for r in kept}
        write_manifest(self.out / MANIFEST_FILE, {**self.record, "complete": False})
        tmp = self.out / f".{JOURNAL_FILE}.part"
        with open(tmp, "w", encoding="utf-8") as fh:
            for r in self.rows.values():
                fh.write(json.dumps(r) + "\n")
        os.replace(tmp, self.out / JOURNAL_FILE)
        self._journal = open(self.out / JOURNAL_FILE, "a", encoding="utf-8")

    def add(self, row: dict[str, Any], timing: dict[str, Any]) -> None:
        """One finished item: into the journal at once, into results.parquet every
        ``checkpoint_every`` items."""
        self.rows[row_key(self.axes, row)] = row
        self.timing_rows.append(timing)
        self._journal.write(json.dumps(row) + "\n")
        self._journal.flush()
        self._unsaved += 1
        if self._unsaved >= self.checkpoint_every:
            self.checkpoint()

    def checkpoint(self) -> None:
        """Rewrite results.parquet with every row so far (atomically)."""
        write_results(self.out / RESULTS_FILE, self.axes, list(self.rows.values()))
        if self.timings:
            write_timings(self.out / TIMINGS_FILE, self.axes, self.timing_rows)
        self._unsaved = 0

    def finish(self) -> None:
        """The completed run: results.parquet, batch.json (complete, counts), no journal."""
        self.checkpoint()
        counts = {s: 0 for s in STATUSES}
        for r in self.rows.values():
            counts[r["status"]] += 1
        write_manifest(self.out / MANIFEST_FILE, {**self.record, "complete": True, "rows": counts})
        self.close()
        (self.out / JOURNAL_FILE).unlink(missing_ok=True)

    def close(self) -> None:
        """Close the journal (an interrupted run leaves it for a resumed one)."""
        if self._journal is not None:
            self._journal.close()
            self._journal = None


class ResultsExist(InputError):
    """The output folder ``out`` holds an earlier run's results (resume it, or replace them);
    ``message`` says which and how."""

    def __init__(self, message: str, out: Path) -> None:
        super().__init__(message)
        self.out = out


def read_journal(path: Path, axes: Sequence[GridAxis]) -> list[dict[str, Any]]:
    """The rows of a journal (a line cut by a kill is skipped)."""
    if not path.exists():
        return []
    want = list(columns(axes))
    rows = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            row = json.loads(line)
        except ValueError:
            continue
        if isinstance(row, dict) and list(row) == want:
            rows.append(row)
    return rows
