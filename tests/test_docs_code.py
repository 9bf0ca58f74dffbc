"""The runnable code blocks of README.md and docs/*.md use only the public API and run.

A block is runnable when the line right before its opening fence is ``<!-- runnable -->``
and the fence's info string is ``python`` (CONTRIBUTING.md, "Docs"). The comment is invisible
on GitHub and in the Sphinx site. Each marked block runs on its own, in a fresh interpreter,
with the repository root as the working directory (so ``data/cohort`` paths work). Unmarked
blocks (shell commands, fragments) are left alone. The public API is what tests/public_api.py
defines.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.public_api import private_uses

ROOT = Path(__file__).resolve().parents[1]
MARKER = "<!-- runnable -->"
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def runnable_blocks(text: str) -> list[tuple[int, str]]:
    """``(line number of the fence, code)`` of every marked block of a Markdown text. A
    marker not followed by a ``python`` fence, or a block left open, raises ValueError."""
    lines = text.splitlines()
    blocks = []
    for i, line in enumerate(lines):
        if line.strip() != MARKER:
            continue
        fence = lines[i + 1].strip() if i + 1 < len(lines) else ""
        if fence != "```python":
            raise ValueError(f"line {i + 1}: {MARKER} is not followed by a ```python fence")
        end = next((j for j in range(i + 2, len(lines)) if lines[j].strip() == "```"), None)
        if end is None:
            raise ValueError(f"line {i + 2}: the runnable block is not closed")
        blocks.append((i + 2, "\n".join(lines[i + 2 : end]) + "\n"))
    return blocks


BLOCKS = [
    pytest.param(page, line, code, id=f"{page.relative_to(ROOT)}:{line}")
    for page in PAGES
    for line, code in runnable_blocks(page.read_text(encoding="utf-8"))
]


def test_the_marker_finds_the_blocks_meant_to_run():
    sample = "\n".join(
        [
            "```python",
            "not marked",
            "```",
            MARKER,
            "```python",
            "import gaitsym",
            "```",
        ]
    )
    assert runnable_blocks(sample) == [(5, "import gaitsym\n")]
    with pytest.raises(ValueError, match="not followed"):
        runnable_blocks(MARKER + "\n```sh\nls\n```")
    # the pages meant to run have marked blocks: README's library section, getting started
    pages = {p.values[0].name for p in BLOCKS}
    assert {"README.md", "getting-started.md"} <= pages


def test_the_public_api_check_can_fail():
    private = "from gaitsym.biomech.trial import analyse_trial\nimport gaitsym\ngaitsym.nope\n"
    assert [u.split(":")[0] for u in private_uses(private)] == ["line 1", "line 3"]
    public = (
        "import gaitsym\nfrom gaitsym.analysis import stats\nstats.analyze\ngaitsym.replay_log\n"
    )
    assert private_uses(public) == []


@pytest.mark.parametrize(("page", "line", "code"), BLOCKS)
def test_block_uses_only_the_public_api(page, line, code):
    assert private_uses(code, f"{page}:{line}") == []


@pytest.mark.slow  # replays, trials and a whole study
@pytest.mark.parametrize(("page", "line", "code"), BLOCKS)
def test_block_runs(page, line, code):
    if "data/cohort" in code and not (ROOT / "data" / "cohort" / "study.toml").exists():
        pytest.skip("data/cohort absent; create it with gaitsym simulate")
    proc = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert proc.returncode == 0, f"{page.name}:{line}\n{proc.stderr[-2000:]}"
