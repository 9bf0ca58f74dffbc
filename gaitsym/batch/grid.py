"""A sweep's grid: controller parameters and the values each takes (their cartesian product).

A grid axis is written ``KEY=V1,V2,...`` (the values as ``--set KEY=VALUE`` takes them) or
``KEY=start:stop:num`` (``num`` evenly spaced values from ``start`` to ``stop``, both included,
as ``numpy.linspace``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from gaitsym.control.config import parse_override
from gaitsym.errors import InputError

_FORMS = "KEY=V1,V2,... or KEY=start:stop:num"


@dataclass(frozen=True)
class GridAxis:
    """One parameter of a grid: its key and its values (as written, and as parsed)."""

    key: str
    texts: tuple[str, ...]
    """Each value as an override writes it (``KEY=TEXT``)."""
    values: tuple[Any, ...]
    """Each value as the configuration reads it (TOML literal, else the text)."""

    def overrides(self) -> list[str]:
        """``KEY=TEXT`` for each value."""
        return [f"{self.key}={t}" for t in self.texts]

    @property
    def kind(self) -> str:
        """The column type of the axis: ``bool``, ``int``, ``float`` or ``str``."""
        if all(isinstance(v, bool) for v in self.values):
            return "bool"
        if any(isinstance(v, bool) for v in self.values):
            return "str"
        if all(isinstance(v, int) for v in self.values):
            return "int"
        if all(isinstance(v, int | float) for v in self.values):
            return "float"
        return "str"

    def column_value(self, i: int) -> Any:
        """Value ``i`` as the results column holds it."""
        kind, v = self.kind, self.values[i]
        return float(v) if kind == "float" else str(self.texts[i]) if kind == "str" else v


def _number(text: str, spec: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise InputError(f"grid {spec!r}: {text!r} is not a number (expected {_FORMS})") from None
    if not math.isfinite(x):
        raise InputError(f"grid {spec!r}: {text!r} is not a finite number")
    return x


def _linspace(key: str, raw: str, spec: str) -> list[str]:
    parts = raw.split(":")
    if len(parts) != 3:
        raise InputError(f"grid {spec!r}: expected start:stop:num (e.g. {key}=10:20:3)")
    start, stop = _number(parts[0], spec), _number(parts[1], spec)
    try:
        num = int(parts[2])
    except ValueError:
        num = 0
    if num < 1:
        raise InputError(
            f"grid {spec!r}: num = {parts[2]!r}; expected an integer >= 1 (the number of values)"
        )
    values = np.linspace(start, stop, num)
    as_int = all("." not in p and "e" not in p.lower() for p in parts[:2]) and all(
        float(v).is_integer() for v in values
    )
    return [str(int(v)) if as_int else repr(float(v)) for v in values]


def parse_axis(spec: str) -> GridAxis:
    """One axis from ``KEY=V1,V2,...`` or ``KEY=start:stop:num``."""
    if "=" not in spec:
        raise InputError(f"grid {spec!r}: expected {_FORMS}")
    key, raw = (s.strip() for s in spec.split("=", 1))
    if not key or not raw:
        raise InputError(f"grid {spec!r}: expected {_FORMS}")
    if ":" in raw and "," not in raw:
        texts = _linspace(key, raw, spec)
    else:
        texts = [t.strip() for t in raw.split(",")]
        if any(not t for t in texts):
            raise InputError(f"grid {spec!r}: an empty value (expected {_FORMS})")
    values = [parse_override(f"{key}={t}")[1] for t in texts]
    seen: set[str] = set()
    for t, v in zip(texts, values):
        if repr(v) in seen:
            raise InputError(f"grid {spec!r}: the value {t} is given twice")
        seen.add(repr(v))
    return GridAxis(".".join(parse_override(f"{key}=0")[0]), tuple(texts), tuple(values))


def parse_grid(specs: Iterable[str] | Mapping[str, Sequence[Any]]) -> tuple[GridAxis, ...]:
    """The axes of a grid: axis specs (``KEY=V1,V2,...``, ``KEY=start:stop:num``) or a mapping
    of key to values (``{"oscillator.psi": [10, 20]}``). A key given twice is an error."""
    if isinstance(specs, Mapping):
        axes = [parse_axis(f"{k}={','.join(_text(v) for v in vs)}") for k, vs in specs.items()]
    else:
        axes = [parse_axis(s) for s in specs]
    if not axes:
        raise InputError(f"a sweep needs at least one grid axis ({_FORMS})")
    keys = [a.key for a in axes]
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise InputError(f"grid key {dup[0]} is given twice; give each key once")
    return tuple(axes)


def _text(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def combinations(axes: Sequence[GridAxis]) -> list[tuple[int, ...]]:
    """Every combination of the axes' value indices (cartesian product, first axis slowest)."""
    return list(itertools.product(*(range(len(a.texts)) for a in axes)))
