"""Output files that are never half-written: write beside the target, then rename.

Every file gaitsym writes goes through here, so an interrupted run leaves either the old
file or the complete new one, never a truncated file that looks complete. The file gets the
mode a plain ``open()`` would give it (0666 minus the umask), not the temporary file's 0600,
so colleagues can read results in a shared folder.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path, PurePosixPath
from typing import Any

from gaitsym.errors import InputError


def _umask() -> int:
    """The process's umask (read by setting it and restoring it at once)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _cannot_write(path: Path, exc: OSError) -> InputError:
    return InputError(
        f"{path}: cannot write ({exc.strerror or exc}); check the folder's permissions "
        "and free space, or choose another output path"
    )


def output_folder(path: str | os.PathLike[str], option: str | None = None) -> Path:
    """Create the output folder ``path`` (and its parents) if needed; an InputError when it
    cannot be (``option``: the parameter that named it, for the CLI's message)."""
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(
            f"{out}: cannot create the output folder ({exc.strerror or exc}); choose another one",
            option=option,
        ) from None
    return out


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path``.

    On an exception the temporary file is removed and ``path`` is left untouched.
    """
    path = Path(path)
    try:
        fd, tmp_name = tempfile.mkstemp(
            prefix=f".{path.name}.", suffix=".part", dir=path.parent or "."
        )
        os.close(fd)
    except OSError as exc:
        raise _cannot_write(path, exc) from None
    tmp = Path(tmp_name)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except OSError as exc:
        raise _cannot_write(path, exc) from None
    finally:
        if tmp.exists():
            tmp.unlink()


def write_bytes_atomic(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (fsynced before the rename)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    return path


def write_text_atomic(path: str | os.PathLike[str], text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    return write_bytes_atomic(path, text.encode("utf-8"))


def write_folder_atomic(folder: str | os.PathLike[str], files: Iterable[tuple[str, bytes]]) -> Path:
    """Write a folder of files (``(path relative to the folder, bytes)``) that is never seen
    half-written: it is assembled beside its place as ``.NAME.partial`` and renamed into place
    when complete, replacing a folder of that name. On an exception nothing is left behind."""
    folder = Path(folder)
    tmp = folder.parent / f".{folder.name}.partial"
    try:
        if tmp.exists():
            shutil.rmtree(tmp)
        tmp.mkdir(parents=True)
        for rel, data in files:
            parts = PurePosixPath(rel).parts
            if not parts or PurePosixPath(rel).is_absolute() or ".." in parts:
                raise ValueError(f"write_folder_atomic: {rel!r} is not a path inside the folder")
            path = tmp.joinpath(*parts)
            path.parent.mkdir(parents=True, exist_ok=True)
            with open(path, "wb") as fh:  # a plain open: the umask's mode
                fh.write(data)
        if folder.exists():
            shutil.rmtree(folder)
        os.replace(tmp, folder)
    except OSError as exc:
        raise _cannot_write(folder, exc) from None
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return folder


TABLE_FORMATS = (".csv", ".parquet")


def write_table(path: str | os.PathLike[str], table: Any) -> Path:
    """Write a DataFrame atomically in the format its extension names: ``.csv`` (floats
    with 6 significant digits) or ``.parquet`` (full precision); any other extension is an
    InputError."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext == ".csv":
        return write_text_atomic(path, table.to_csv(index=False, float_format="%.6g"))
    if ext == ".parquet":
        with atomic_path(path) as tmp:
            table.to_parquet(tmp, index=False)
        return path
    raise InputError(
        f"{path}: unknown table extension {ext or '(none)'!r}; expected one of "
        f"{', '.join(TABLE_FORMATS)}"
    )
