"""Bit-for-bit comparison of replayed and logged controller ticks (the verdict's basis)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from gaitsym.hardware.recording import TICK_FIELDS

COMPARED_FIELDS = tuple(f for f in TICK_FIELDS if f != "t_ns")
"""Every logged tick output except its time stamp (an input)."""


def bit_equal(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Element-wise equality of the bit patterns of arrays ``a`` and ``b`` (so NaN equals
    the same NaN, and 0.0 is not -0.0): what "bit for bit" means for the verdict. Same dtype
    required."""
    as_bits = np.dtype(f"u{a.dtype.itemsize}")  # every logged field is 1, 2, 4 or 8 bytes
    return np.ascontiguousarray(a).view(as_bits) == np.ascontiguousarray(b).view(as_bits)


def json_number(x: float) -> float | None:
    """``x`` as a JSON number: NaN and infinities become None (null)."""
    x = float(x)
    return x if math.isfinite(x) else None


@dataclass(frozen=True)
class Divergence:
    """The first tick at which a replayed output differs from the logged one: its ``tick``
    number (as logged), ``time_s`` since the first compared tick (s), the output ``field`` and its
    ``logged`` and ``replayed`` values."""

    tick: int
    time_s: float
    field: str
    logged: float
    replayed: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "tick": self.tick,
            "time_s": self.time_s,
            "field": self.field,
            "logged": json_number(self.logged),
            "replayed": json_number(self.replayed),
        }


class Comparator:
    """Bitwise comparison of replayed vs logged ticks, accumulated chunk by chunk."""

    def __init__(self) -> None:
        self.first: Divergence | None = None
        self.max_abs: dict[str, float] = {f: 0.0 for f in COMPARED_FIELDS}
        self.t0_ns: int | None = None

    def compare(self, logged: dict[str, np.ndarray], replayed: dict[str, np.ndarray]) -> None:
        stamps = logged["stamp_ns"]
        if self.t0_ns is None and len(stamps):
            self.t0_ns = int(stamps[0])
        first_bad = None
        for name in COMPARED_FIELDS:
            a = np.asarray(logged[name])
            b = np.asarray(replayed[name]).astype(a.dtype)
            same = bit_equal(a, b)
            if same.all():
                continue  # the usual case: nothing to measure
            with np.errstate(invalid="ignore"):
                diff = np.abs(a.astype(np.float64) - b.astype(np.float64))
            diff = np.where(same, 0.0, np.where(np.isnan(diff), np.inf, diff))  # NaN vs number: inf
            if len(diff):
                self.max_abs[name] = max(self.max_abs[name], float(diff.max()))
            bad = np.flatnonzero(~same)
            if len(bad) and (first_bad is None or bad[0] < first_bad[0]):
                first_bad = (int(bad[0]), name, a, b)
        if first_bad is not None and self.first is None:
            i, name, a, b = first_bad
            self.first = Divergence(
                tick=int(logged["tick"][i]),
                time_s=(int(stamps[i]) - (self.t0_ns or 0)) * 1e-9,
                field=name,
                logged=float(a[i]),
                replayed=float(b[i]),
            )


def same_rows(logged: dict[str, np.ndarray], replayed: dict[str, np.ndarray]) -> np.ndarray:
    """Per tick: every compared field bit-identical (after casting to the logged type)."""
    same = np.ones(len(logged["stamp_ns"]), dtype=bool)
    for name in COMPARED_FIELDS:
        a = np.asarray(logged[name])
        same &= bit_equal(a, np.asarray(replayed[name]).astype(a.dtype))
    return same
