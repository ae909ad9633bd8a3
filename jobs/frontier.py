"""The frontier policy, one for the RQ workers and the in-process pool (jobs.pipeline): how a
system's initial box is pre-paved, how an open frontier is dealt into tasks with shares of the
box budget, and when a task's slice ends.

A run is a tree of paving tasks.  Its root pre-paves the initial box (``prepave_boxes`` boxes,
``prepave_seconds`` at most) and deals its open frontier into ``initial_tasks`` pieces; every
other task paves its boxes for one slice (``slice_seconds``) and deals what is still open into
``fanout`` pieces.  Dealing is strided (neighbouring boxes go to different pieces), and a
task's box budget, less what it processed, is shared by its pieces (shares differ by at most
one), so the tasks together never process more than the run's budget.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.deadline import seconds_left
from solver.paver import Limits


@dataclass(frozen=True)
class Policy:
    """How a run's frontier is pre-paved, dealt and sliced (the defaults are the service's)."""

    prepave_boxes: int = 16
    prepave_seconds: float = 1.0
    initial_tasks: int = 16
    fanout: int = 4
    slice_seconds: float = 5.0

    def limits(self, first: bool, budget: int | None, deadline: float | None) -> Limits:
        """The paver limits of one task run: the pre-pave (``first``) or a slice, within the
        task's box budget and the run's ``deadline`` (``solver.deadline``; None: no limit),
        which also stops the run inside a box."""
        boxes = _smaller(self.prepave_boxes, budget) if first else budget
        seconds = min(self.prepave_seconds if first else self.slice_seconds,
                      seconds_left(deadline))
        return Limits(max_boxes=boxes, max_seconds=seconds, deadline=deadline)

    def split(self, first: bool, frontier: np.ndarray,
              budget: int | None) -> list[tuple[np.ndarray, int | None]]:
        """The open frontier a task left, dealt into pieces (``initial_tasks`` after the
        pre-pave, else ``fanout``), each with its share of the ``budget`` left."""
        pieces = chunks(frontier, self.initial_tasks if first else self.fanout)
        return list(zip(pieces, shares(budget, len(pieces)), strict=True))


DEFAULT = Policy()
"""The policy of the in-process pool, and the service's default settings (jobs.config)."""


def chunks(items: np.ndarray, parts: int) -> list[np.ndarray]:
    """Deal items into at most ``parts`` non-empty lists (neighbours go to different lists)."""
    n = min(parts, len(items))
    return [items[i::n] for i in range(n)]


def shares(budget: int | None, parts: int) -> list[int | None]:
    """``budget`` dealt into ``parts`` shares differing by at most one (None: no limit)."""
    if budget is None:
        return [None] * parts
    return [budget // parts + (rank < budget % parts) for rank in range(parts)]


def stays_open(budget: int | None, seconds_left: float | None) -> bool:
    """Whether a piece is left open instead of paved: no box budget or no time left."""
    return budget == 0 or (seconds_left is not None and seconds_left <= 0)


def _smaller(a: int, b: int | None) -> int:
    """The smaller of ``a`` and ``b``, ignoring an undefined ``b``."""
    return a if b is None else min(a, b)
