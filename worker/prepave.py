"""A job's first tasks: a short pre-pave of each system, its open frontier dealt into tasks."""

from __future__ import annotations

from service.config import Settings
from service.store import Task, chunks
from solver.paver import Limits
from worker.context import JobContext


def initial_tasks(context: JobContext, settings: Settings,
                  max_boxes: int | None) -> tuple[list[Task], int]:
    """Tasks covering every system's initial box, and the number of boxes the pre-pave processed.

    Solution boxes found by the pre-pave go into one task per system that only classifies them.
    """
    budget = settings.prepave_boxes if max_boxes is None else min(settings.prepave_boxes, max_boxes)
    tasks: list[Task] = []
    processed = 0
    for source, paver in context.pavers.items():
        result = paver.run(context.sigma, None, Limits(max_boxes=budget))
        processed += result.stats.boxes_processed
        parts = chunks(result.frontier.tolist(), settings.initial_tasks)
        tasks += [Task(f"{source}.{i}", source, boxes=part) for i, part in enumerate(parts)]
        if len(result.solutions):
            tasks.append(Task(f"{source}.s", source, solutions=result.solutions.tolist()))
    return tasks, processed
