"""A one-line progress bar on stderr (only on a terminal, never with --quiet).

:class:`Progress` is the library's one progress-callback shape
(:data:`gaitsym.vocabulary.ProgressFn`): call it with ``(done, total)``.
"""

from __future__ import annotations

import sys


class Progress:
    """Call with ``(done, total)`` (:data:`gaitsym.vocabulary.ProgressFn`); ``close()``
    clears the line. Silent when disabled or when stderr is not a terminal.

    ``items``: the work is counted in items (subjects, inputs): the bar shows
    ``done/total`` instead of a percentage (the bytes of a replay), and the failed and
    running items that :meth:`item_status` reports.
    """

    def __init__(
        self, label: str, enabled: bool = True, width: int = 30, items: bool = False
    ) -> None:
        self.label = label
        self.enabled = enabled and sys.stderr.isatty()
        self.width = width
        self.items = items
        self._last: tuple[int, ...] | None = None
        self._len = 0
        self._status: tuple[int, int] | None = None

    def item_status(self, failed: int, running: int) -> None:
        """The failed items among those done and the items running now (called by the
        execution layer before each ``(done, total)``; :data:`gaitsym.vocabulary.ProgressFn`)."""
        self._status = (failed, running)

    def __call__(self, done: int, total: int | None) -> None:
        if not self.enabled or not total or total <= 0:
            return
        frac = min(max(done / total, 0.0), 1.0)
        state = (done, total, *(self._status or ())) if self.items else (int(frac * 200), total)
        if state == self._last:
            return
        self._last = state
        filled = int(frac * self.width)
        bar = "#" * filled + "-" * (self.width - filled)
        tail = f"{done}/{total}" if self.items else f"{frac * 100:5.1f}%"
        if self.items and self._status is not None:
            tail += f" ({self._status[0]} failed, {self._status[1]} running)"
        text = f"\r{self.label} [{bar}] {tail}"
        self._len = max(self._len, len(text))
        sys.stderr.write(text.ljust(self._len))
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled and self._last is not None:
            sys.stderr.write("\r" + " " * self._len + "\r")
            sys.stderr.flush()
