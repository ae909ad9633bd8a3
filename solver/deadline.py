"""Deadlines of a run: a ``time.monotonic()`` value (None: no limit) that long solver steps
check, so that a time limit holds inside a box's LP shrink or a classification, not only
between boxes.

A step that finds its deadline passed raises :class:`DeadlineError` and its caller discards
that step's work (a box goes back on the frontier as it was, a chunk of records stays
unclassified): what a cut run returns is what a run stopped just before that step returns.
"""

from __future__ import annotations

import math
import time


class DeadlineError(Exception):
    """A run's deadline passed inside a step; the step's partial work is to be discarded."""


def after(seconds: float | None) -> float | None:
    """The deadline ``seconds`` from now (None: no limit)."""
    return None if seconds is None else time.monotonic() + seconds


def seconds_left(deadline: float | None) -> float:
    """Seconds until ``deadline`` (infinite without one, zero once it has passed)."""
    return math.inf if deadline is None else max(0.0, deadline - time.monotonic())


def check(deadline: float | None) -> None:
    """Raise :class:`DeadlineError` if ``deadline`` has passed."""
    if deadline is not None and time.monotonic() >= deadline:
        raise DeadlineError
