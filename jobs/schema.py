"""The job schema shared by the API and the workers: a task, a stored box record, a task's
outcome, and the statuses a job ends in."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from jobs.wire import encode_boxes

TERMINAL = ("done", "failed", "cancelled", "truncated")


@dataclass(frozen=True)
class Task:
    """A unit of work on one system, of a ``kind``: ``prepave`` its initial box and deal the
    frontier, ``solve`` (pave ``boxes``, processing at most ``budget`` of them) or ``classify``
    its ``solutions``; ``parent`` is the task that left it (None for a job's first tasks)."""

    task_id: str
    system: str
    kind: str = "solve"
    parent: str | None = None
    boxes: np.ndarray = field(default_factory=lambda: np.empty((0, 2, 0)))
    solutions: np.ndarray = field(default_factory=lambda: np.empty((0, 2, 0)))
    budget: int = 0

    def fields(self) -> dict[str, str | int]:
        """The task's hash fields when it is registered."""
        return {
            "system": self.system,
            "kind": self.kind,
            "parent": self.parent or "",
            "boxes": encode_boxes(self.boxes),
            "solutions": encode_boxes(self.solutions),
            "budget": self.budget,
            "state": "queued",
            "runs": 0,
        }


@dataclass(frozen=True)
class BoxRecord:
    """One stored box: its key (the stable order), its JSON record, its index values, its place
    in the result's order and the summary counters it adds to (jobs.records)."""

    key: str
    record: str
    indexes: tuple[tuple[str, str], ...]
    rank: str
    tally: tuple[str, ...]


@dataclass
class Outcome:
    """What a task run produced: its box records, the tasks it leaves, and counters; ``cut``
    when it stopped before classifying all its boxes (the job then ends truncated); ``started``
    (unix time) and ``seconds`` (wall) of its run."""

    records: list[BoxRecord] = field(default_factory=list)
    children: list[Task] = field(default_factory=list)
    found: int = 0
    classified: int = 0
    processed: int = 0
    cut: bool = False
    started: float = 0.0
    seconds: float = 0.0
