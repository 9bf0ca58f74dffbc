"""The Foxglove layout shipped with gaitsym (``foxglove_layout.json``, package data).

Import it in Foxglove (Layouts -> Import from file) to see a gaitsym log or a ``gaitsym
replay --out`` file: hip angles, gait phase, torque desired / commanded / SEA deflection
(and the replayed command), the symmetry errors and the BO episodes. docs/your-logs.md says
how to open a log; :func:`message_paths` lists what the layout plots (the tests check that
each exists in gaitsym's message definitions).
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path
from typing import Any

LAYOUT_FILE = "foxglove_layout.json"


def layout_path() -> Path:
    """Where the layout file is installed (give this file to Foxglove's layout import)."""
    return Path(str(resources.files("gaitsym.logs").joinpath(LAYOUT_FILE)))


def layout() -> dict[str, Any]:
    """The layout as a dict."""
    data: dict[str, Any] = json.loads(layout_path().read_text(encoding="utf-8"))
    return data


def message_paths(data: dict[str, Any] | None = None) -> list[str]:
    """Every message path the layout's panels read (``/topic.field`` or ``/topic``)."""
    data = layout() if data is None else data
    out: list[str] = []
    for config in data.get("configById", {}).values():
        for p in config.get("paths", []):
            out.append(p["value"])
        if "topicPath" in config:
            out.append(config["topicPath"])
    return out
