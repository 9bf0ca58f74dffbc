"""Shared test fixtures, and the automatic ``needs_shared`` marker.

A test needs ../shared when it uses the ``real_data`` fixture, is parametrized with a path
under it, or references (directly, or through a helper function of its module) a value of
tests/shared.py: a path under ../shared, or ``need``/``shared_file``. Such tests are marked
``needs_shared`` at collection, so ``-m "not needs_shared"`` selects exactly the tests that
run without the folder (the others skip cleanly when it is absent).
"""

from __future__ import annotations

import types
from collections.abc import Iterable
from pathlib import Path

import pytest
from hypothesis import settings

from tests import shared
from tests.shared import REAL

_SHARED_HELPERS = {shared.need, shared.shared_file}

# Property-based tests (tests/test_properties_*.py): one deterministic profile for every
# run, CI included. derandomize seeds each test's examples from the test itself and no
# example database is read or written, so the same code gives the same examples and the
# same output; deadline=None because a 2-core machine shared with other jobs has no stable
# per-example timing. Each test sets its own example count (tests/strategies.py: examples).
settings.register_profile(
    "gaitsym", deadline=None, derandomize=True, database=None, print_blob=False
)
settings.load_profile("gaitsym")


@pytest.fixture(scope="session")
def batch_logs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder of inputs for the batch tests: three short recorded sessions (15 s), one of
    them also cut in half, a file that is not an MCAP, and a CSV of hip angles."""
    import numpy as np
    import pandas as pd

    from gaitsym.synthetic import record_synthetic_session, stamps_ns, two_legs

    root = tmp_path_factory.mktemp("batch") / "logs"
    root.mkdir()
    for i in range(3):
        record_synthetic_session(root / f"s{i}.mcap", 15.0, seed=i + 1)
    data = (root / "s0.mcap").read_bytes()
    (root / "s0_cut.mcap").write_bytes(data[: len(data) // 2])
    (root / "notes.mcap").write_bytes(b"meeting notes, not a log")
    t_ns = stamps_ns(100.0, 30.0)
    left, right, _ = two_legs(t_ns * 1e-9, imp_scale=0.8)
    pd.DataFrame(
        {
            "time_s": t_ns * 1e-9,
            "hip_left_deg": np.degrees(left),
            "hip_right_deg": np.degrees(right),
        }
    ).to_csv(root / "other_system.csv", index=False)
    return root


@pytest.fixture
def real_data() -> Path:
    """../shared/data/real, or skip the test when the shared folder is not there."""
    if not REAL.is_dir():
        pytest.skip("../shared/data/real is not available")
    return REAL


def _under_shared(value: object) -> bool:
    if isinstance(value, Path | str):
        try:
            return Path(value).resolve().is_relative_to(shared.SHARED.resolve())
        except (OSError, ValueError):
            return False
    if isinstance(value, list | tuple | set | frozenset):
        return any(_under_shared(v) for v in value)
    return False


def _code_objects(code: types.CodeType) -> Iterable[types.CodeType]:
    yield code
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            yield from _code_objects(const)


def _uses_shared(fn: types.FunctionType, seen: set[types.FunctionType]) -> bool:
    if fn in seen:
        return False
    seen.add(fn)
    for code in _code_objects(fn.__code__):
        for name in code.co_names:
            value = fn.__globals__.get(name)
            if any(value is h for h in _SHARED_HELPERS) or _under_shared(value):
                return True
            if (
                isinstance(value, types.FunctionType)
                and value.__module__ == fn.__module__
                and _uses_shared(value, seen)
            ):
                return True
    return False


def _needs_shared(item: pytest.Item) -> bool:
    if "real_data" in getattr(item, "fixturenames", ()):
        return True
    callspec = getattr(item, "callspec", None)
    if callspec is not None and any(_under_shared(v) for v in callspec.params.values()):
        return True
    seen: set[types.FunctionType] = set()
    functions = [getattr(item, "function", None)]
    info = getattr(item, "_fixtureinfo", None)  # the fixtures it uses, e.g. a shared trial
    if info is not None:
        functions += [d.func for defs in info.name2fixturedefs.values() for d in defs]
    return any(isinstance(f, types.FunctionType) and _uses_shared(f, seen) for f in functions)


@pytest.hookimpl(tryfirst=True)  # before -m deselects by marker
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark every test that reads ../shared ``needs_shared`` (see the module docstring)."""
    for item in items:
        if _needs_shared(item):
            item.add_marker(pytest.mark.needs_shared)
