"""Library errors speak the library's language: no exception raised in gaitsym/ names a
command-line flag (``--jobs``); the CLI adds the flag from ``GaitsymError.option``."""

from __future__ import annotations

import ast
import re
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "gaitsym"
FLAG = re.compile(r"(?<![\w-])--[a-z][a-z0-9-]+")


def _strings(node: ast.AST):
    for sub in ast.walk(node):
        if isinstance(sub, ast.Constant) and isinstance(sub.value, str):
            yield sub.value


def test_no_library_exception_message_names_a_cli_flag():
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if "cli" in path.relative_to(PACKAGE).parts:
            continue
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Raise) and node.exc is not None:
                for text in _strings(node.exc):
                    if FLAG.search(text):
                        found.append(f"{path.relative_to(PACKAGE)}:{node.lineno}: {text!r}")
    assert not found, "library errors that name CLI flags:\n" + "\n".join(found)


def test_the_check_finds_a_flag():
    tree = ast.parse('raise ValueError(f"--jobs {n}: at least 1")')
    assert any(FLAG.search(t) for t in _strings(tree))
