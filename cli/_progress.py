"""A one-line progress bar on stderr (only on a terminal, never with --quiet)."""

from __future__ import annotations

import sys


class Progress:
    """Call with (done, total); ``close()`` clears the line. Silent when disabled."""

    def __init__(self, label: str, enabled: bool = True, width: int = 30) -> None:
        self.label = label
        self.enabled = enabled and sys.stderr.isatty()
        self.width = width
        self._last = -1

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled or total <= 0:
            return
        frac = min(max(done / total, 0.0), 1.0)
        step = int(frac * 200)
        if step == self._last:
            return
        self._last = step
        filled = int(frac * self.width)
        bar = "#" * filled + "-" * (self.width - filled)
        sys.stderr.write(f"\r{self.label} [{bar}] {frac * 100:5.1f}%")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled and self._last >= 0:
            sys.stderr.write("\r" + " " * (len(self.label) + self.width + 12) + "\r")
            sys.stderr.flush()


class ItemProgress:
    """A progress bar over the items of a batch (gaitsym.execution.Counts): done, failed and
    running items. Silent when disabled or when stderr is not a terminal."""

    def __init__(self, label: str, enabled: bool = True, width: int = 30) -> None:
        self.label = label
        self.enabled = enabled and sys.stderr.isatty()
        self.width = width
        self._last: tuple[int, int, int, int] | None = None
        self._len = 0

    def __call__(self, counts) -> None:
        state = (counts.items, counts.done, counts.failed, counts.running)
        if not self.enabled or counts.items <= 0 or state == self._last:
            return
        self._last = state
        finished = counts.done + counts.failed
        filled = int(min(finished / counts.items, 1.0) * self.width)
        bar = "#" * filled + "-" * (self.width - filled)
        text = (
            f"\r{self.label} [{bar}] {finished}/{counts.items}: {counts.done} done, "
            f"{counts.failed} failed, {counts.running} running"
        )
        self._len = max(self._len, len(text))
        sys.stderr.write(text.ljust(self._len))
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled and self._last is not None:
            sys.stderr.write("\r" + " " * self._len + "\r")
            sys.stderr.flush()
