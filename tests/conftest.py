"""Shared test fixtures: the path to ../shared (tests that need it skip when absent)."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
REAL = SHARED / "data" / "real"


@pytest.fixture
def real_data() -> Path:
    """../shared/data/real, or skip the test when the shared folder is not there."""
    if not REAL.is_dir():
        pytest.skip("../shared/data/real is not available")
    return REAL
