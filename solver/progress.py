"""A one-line progress display on stderr for long runs, and a summary line when a phase ends."""

from __future__ import annotations

import sys
import time
from typing import TextIO

SHOW_AFTER = 2.0
REDRAW_EVERY = 0.1
BAR_WIDTH = 24


class Progress:
    """Progress of one phase (a solve or a classification) of a run."""

    def __init__(self, label: str, enabled: bool = True, stream: TextIO | None = None) -> None:
        """Start timing a phase named ``label``; draw nothing if not ``enabled``."""
        self.label = label
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.started = time.monotonic()
        self._drawn_at = 0.0
        self._width = 0
        self._live = self.enabled and self.stream.isatty()

    @property
    def elapsed(self) -> float:
        """Seconds since the phase started."""
        return time.monotonic() - self.started

    def update(self, done: int, total: int | None = None, note: str = "") -> None:
        """Redraw the bar: on a TTY only, once the phase is ``SHOW_AFTER`` seconds old."""
        now = time.monotonic()
        if not self._live or now - self.started < SHOW_AFTER or now - self._drawn_at < REDRAW_EVERY:
            return
        self._drawn_at = now
        if total:
            filled = BAR_WIDTH * min(done, total) // total
            bar = f"[{'#' * filled}{'.' * (BAR_WIDTH - filled)}] {done}/{total}"
        else:
            bar = f"{done}"
        self._write(f"\r{self.label}: {bar} {note} {self.elapsed:.0f} s")

    def finish(self, note: str) -> None:
        """Replace the bar by a summary line of the phase."""
        if not self.enabled:
            return
        if self._width:
            self._write("\r" + " " * self._width + "\r")
        self.stream.write(f"singmap: {self.label}: {note} in {self.elapsed:.1f} s\n")
        self.stream.flush()

    def _write(self, text: str) -> None:
        """Write without a newline, remembering the widest line drawn."""
        self._width = max(self._width, len(text))
        self.stream.write(text)
        self.stream.flush()
