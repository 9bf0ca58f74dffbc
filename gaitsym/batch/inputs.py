"""The inputs of a batch: files, folders searched for logs, rosbag2 folders, glob patterns."""

from __future__ import annotations

import glob
import os
from collections.abc import Sequence
from pathlib import Path

from gaitsym.errors import InputError
from gaitsym.replay.inputs import is_rosbag2

LOG_SUFFIXES = (".mcap", ".csv")
"""The files a folder is searched for (beside rosbag2 folders)."""
_GLOB_CHARS = frozenset("*?[")


def _search(folder: Path, exclude: Path | None) -> list[Path]:
    """The .mcap and .csv files and rosbag2 folders under ``folder`` (hidden entries and
    ``exclude`` skipped; a rosbag2 folder is one input, not searched further)."""
    found: list[Path] = []
    for dirpath, dirnames, filenames in os.walk(folder):
        here = Path(dirpath)
        keep = []
        for d in sorted(dirnames):
            sub = here / d
            if d.startswith(".") or (exclude is not None and _same(sub, exclude)):
                continue
            if is_rosbag2(sub):
                found.append(sub)
            else:
                keep.append(d)
        dirnames[:] = keep
        for f in sorted(filenames):
            if not f.startswith(".") and f.lower().endswith(LOG_SUFFIXES):
                found.append(here / f)
    return found


def _same(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve()
    except OSError:
        return False


def _expand(arg: str, exclude: Path | None) -> list[Path]:
    if _GLOB_CHARS & set(arg):
        matches = sorted(glob.glob(arg, recursive=True))
        if not matches:
            raise InputError(f"{arg}: the pattern matches no file or folder")
        out: list[Path] = []
        for m in matches:
            p = Path(m)
            out.extend(_search(p, exclude) if p.is_dir() and not is_rosbag2(p) else [p])
        return out
    p = Path(arg)
    if is_rosbag2(p) or p.is_file():
        return [p]
    if p.is_dir():
        found = _search(p, exclude)
        if not found:
            raise InputError(
                f"{p}: no .mcap or .csv file and no rosbag2 folder in it; give the folder that "
                "holds the session logs"
            )
        return found
    raise InputError(f"{p}: no such file or folder")


def find_inputs(args: Sequence[str | os.PathLike[str]], exclude: Path | None = None) -> list[str]:
    """Every input named by ``args``: a file as given (whatever its kind: a file that is not a
    log becomes a failed row), a rosbag2 folder, a folder searched recursively for ``.mcap``
    and ``.csv`` files and rosbag2 folders, or a glob pattern (``**`` recursive) of those.

    Paths are returned as found (relative ones stay relative), each once, sorted. ``exclude``
    (the batch's output folder) is never searched. A name that does not exist, a pattern that
    matches nothing or a folder without a log is an InputError.
    """
    if not args:
        raise InputError("no input: give session logs, CSV files, folders or glob patterns")
    seen: set[Path] = set()
    out: list[str] = []
    for arg in args:
        for p in _expand(os.fspath(arg), exclude):
            key = p.resolve()
            if key not in seen:
                seen.add(key)
                out.append(os.path.normpath(p))
    return sorted(out)
