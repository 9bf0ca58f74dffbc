"""How one channel's messages are decoded: the vectorised fixed-layout fast path
(:class:`gaitsym.logs.cdr.FixedLayout`, a whole chunk at a time) or mcap-ros2-support, one
message at a time.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from gaitsym.errors import InputError
from gaitsym.logs import schema as _schema
from gaitsym.logs.cdr import FixedLayout


class Decoder:
    """How one channel is decoded: kind "fast" (layout), "ros2" (callable) or "none"."""

    def __init__(
        self, kind: str, layout: FixedLayout | None = None, fn=None, error: str | None = None
    ):
        self.kind, self.layout, self.fn, self.error = kind, layout, fn, error


def rows_at(buf: np.ndarray, starts: np.ndarray, width: int) -> np.ndarray:
    """Copy ``width`` bytes at each start into a (n, width) array (row copies, not per-byte
    fancy indexing: about 20x faster). Every start + width must lie within ``buf``."""
    windows = np.ndarray((buf.size - width + 1, width), dtype=np.uint8, buffer=buf, strides=(1, 1))
    return windows[starts]


def matrix_from_payloads(payloads: tuple[bytes, ...]) -> np.ndarray | None:
    """Equal-length payloads as one (n, size) byte matrix; None when their lengths differ."""
    if len({len(p) for p in payloads}) > 1:
        return None
    return np.frombuffer(b"".join(payloads), dtype=np.uint8).reshape(len(payloads), -1)


def schema_text(name: str, data: bytes) -> str:
    """A ``ros2msg`` schema's text; the bundled definition of ``name`` when the file's is
    empty (InputError when there is none)."""
    text = data.decode("utf-8", errors="replace")
    if not text.strip():
        try:
            text = _schema.full_definition(name)
        except InputError:
            raise InputError(f"schema {name!r} is empty and not bundled with gaitsym") from None
    return text


def ros2_decoder(name: str, text: str) -> Any:
    """mcap-ros2-support's decoder function of message ``name`` (definition ``text``);
    InputError saying why when it cannot parse the definition."""
    import contextlib
    import io

    from mcap_ros2._dynamic import generate_dynamic

    try:
        # the vendored rosidl parser prints to stdout on errors: keep it quiet
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            decoders = generate_dynamic(name, text)
        return decoders[name]
    except Exception as exc:
        detail = str(exc).strip() or type(exc).__name__
        if "/srv/" in name or detail.startswith("---"):
            detail = "service definitions (request --- response) are not supported"
        raise InputError(f"mcap-ros2-support cannot parse schema {name!r}: {detail}") from None


def make_decoder(name: str, encoding: str, data: bytes) -> Decoder:
    """The decoder of schema ``name`` (``encoding``, text ``data``): the fixed-layout fast path
    when the message has a fixed size, else mcap-ros2-support; kind "none" with the reason
    when neither can decode it."""
    if encoding != "ros2msg":
        return Decoder("none", error=f"schema encoding {encoding!r} is not 'ros2msg'")
    try:
        text = schema_text(name, data)
    except InputError as exc:
        return Decoder("none", error=str(exc))
    try:
        full = _schema.normalize_name(name)
        defs = _schema.parse_definition(full, text)
        layout = FixedLayout.from_definitions(defs, full)
    except InputError:
        layout = None
    if layout is not None:
        return Decoder("fast", layout=layout)
    try:
        return Decoder("ros2", fn=ros2_decoder(name, text))
    except InputError as exc:
        return Decoder("none", error=str(exc))


def message_to_dict(message: Any) -> Any:
    """An mcap-ros2-support message object as plain dicts/lists (recursively)."""
    slots = getattr(type(message), "__slots__", None)
    if slots is not None and not isinstance(message, (str, bytes, list, tuple)):
        return {name: message_to_dict(getattr(message, name)) for name in slots}
    if isinstance(message, list):
        return [message_to_dict(item) for item in message]
    return message
