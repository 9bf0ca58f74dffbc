"""Where a controller configuration comes from: a TOML file, overrides, or a session log.

The one place that answers "how do I load a config": :func:`load_config` (the defaults or a
TOML file, with ``section.key=value`` overrides), :func:`save_config`, and
:func:`config_from_session` (the configuration a session log carries, as recorded). The
text-level conversion lives in :mod:`gaitsym.control.config` (the controller package does no
I/O); this module adds the file handling and its error messages.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from gaitsym.control.config import from_toml, to_toml, with_overrides
from gaitsym.control.controller import ControllerConfig
from gaitsym.errors import InputError
from gaitsym.fileio import write_text_atomic


def load_config(
    path: str | os.PathLike | None = None, *, overrides: list[str] | None = None
) -> ControllerConfig:
    """The defaults, or the TOML file at ``path``, with ``overrides`` applied (each
    ``section.key=value``, e.g. ``oscillator.psi=10``, in order)."""
    config = ControllerConfig()
    if path is not None:
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as exc:
            raise InputError(
                f"{p}: cannot read the configuration file ({exc.strerror}); check the path"
            ) from None
        config = from_toml(text, source=str(p))
    if overrides:
        config = with_overrides(config, overrides)
    return config


def save_config(config: ControllerConfig, path: str | os.PathLike) -> None:
    """Write the full configuration as TOML, atomically (never a half-written file)."""
    write_text_atomic(path, to_toml(config))


def config_from_session(
    session_info: Mapping[str, Any] | None, source: str = "the log"
) -> ControllerConfig | None:
    """The controller configuration a session log recorded (its SessionInfo's
    ``controller_config_toml``), or None when the log carries none."""
    text = (session_info or {}).get("controller_config_toml") or ""
    if not text:
        return None
    return from_toml(text, source=f"{source}: SessionInfo.controller_config_toml")
