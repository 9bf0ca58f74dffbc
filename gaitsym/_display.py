"""Short summaries of result objects: their one-line ``__repr__`` and the ``_repr_html_``
a notebook shows (a table of the key numbers, then optional small tables and the notes),
and the long tables of their ``to_pandas``.

Results hold DataFrames of thousands of rows; the dataclass default repr prints all of
them. These helpers keep a repr to one line and an HTML view to the numbers a reader
looks for first.
"""

from __future__ import annotations

import html
from collections.abc import Iterable, Sequence
from typing import Any


def _text(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def short_repr(kind: str, items: Iterable[tuple[str, Any]]) -> str:
    """``<kind key=value, ...>`` on one line (floats to 6 significant digits)."""
    return f"<{kind} " + ", ".join(f"{k}={_text(v)}" for k, v in items) + ">"


def html_summary(
    kind: str,
    items: Iterable[tuple[str, Any]],
    tables: Sequence[tuple[str, Any]] = (),
    notes: Iterable[str] = (),
    max_rows: int = 12,
) -> str:
    """An HTML block: the title ``kind``, a two-column table of ``items`` (name, value),
    then each ``(caption, DataFrame)`` of ``tables`` (at most ``max_rows`` rows shown) and
    the ``notes`` as a list. Every text is escaped."""
    rows = "".join(
        f"<tr><th style='text-align:left'>{html.escape(str(k))}</th>"
        f"<td style='text-align:left'>{html.escape(_text(v))}</td></tr>"
        for k, v in items
    )
    parts = [f"<div><strong>{html.escape(kind)}</strong><table>{rows}</table>"]
    for caption, frame in tables:
        parts.append(f"<p>{html.escape(caption)}</p>")
        parts.append(frame.to_html(max_rows=max_rows, index=False, float_format="{:.6g}".format))
    listed = "".join(f"<li>{html.escape(n)}</li>" for n in notes)
    if listed:
        parts.append(f"<ul>{listed}</ul>")
    parts.append("</div>")
    return "".join(parts)


def long_table(frame: Any, id_columns: Sequence[str], quantities: Sequence[str], unit: Any) -> Any:
    """``frame`` (one row per observation, one column per quantity) in long format: the
    ``id_columns``, then ``quantity`` (the column's name), ``value`` (float) and ``unit``
    (``unit(quantity)``); rows ordered by the frame's rows, then ``quantities``' order."""
    import numpy as np
    import pandas as pd

    n, k = len(frame), len(quantities)
    out = {c: np.repeat(frame[c].to_numpy(), k) for c in id_columns}
    values = frame.loc[:, list(quantities)].to_numpy(dtype=float).reshape(-1)
    out["quantity"] = np.tile(np.asarray(quantities, dtype=object), n)
    out["value"] = values
    out["unit"] = np.tile(np.asarray([unit(q) for q in quantities], dtype=object), n)
    return pd.DataFrame(out)
