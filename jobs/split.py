"""How open boxes, solution boxes and the box budget are dealt into tasks, so the whole fleet
shares them."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from jobs.schema import Task


def chunks(items: np.ndarray, parts: int) -> list[np.ndarray]:
    """Deal items into at most ``parts`` non-empty lists (neighbours go to different lists)."""
    n = min(parts, len(items))
    return [items[i::n] for i in range(n)]


def split_work(prefix: str, system: str, frontier: np.ndarray, solutions: np.ndarray, parts: int,
               classify_boxes: int) -> list[Task]:
    """Tasks ``<prefix>.<i>`` paving ``frontier`` in ``parts``, and tasks ``<prefix>.c<j>``
    classifying ``solutions``, ``classify_boxes`` at a time."""
    tasks = [Task(f"{prefix}.{i}", system, boxes=part)
             for i, part in enumerate(chunks(frontier, parts))]
    tasks += [Task(f"{prefix}.c{j}", system, solutions=solutions[k:k + classify_boxes])
              for j, k in enumerate(range(0, len(solutions), classify_boxes))]
    return tasks


def deal_budget(tasks: list[Task], budget: int) -> list[Task]:
    """The tasks, the ones that pave sharing ``budget`` boxes (shares differ by at most one), so
    that together they never process more."""
    paving = [k for k, task in enumerate(tasks) if len(task.boxes)]
    dealt = list(tasks)
    for rank, k in enumerate(paving):
        share = budget // len(paving) + (rank < budget % len(paving))
        dealt[k] = replace(tasks[k], budget=share)
    return dealt
