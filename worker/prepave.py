"""A job's first tasks: a short pre-pave of each system, its open frontier dealt into tasks."""

from __future__ import annotations

from jobs.config import Settings
from jobs.schema import Task
from jobs.split import deal_budget, split_work
from solver.paver import Limits
from worker.context import JobContext


def initial_tasks(context: JobContext, settings: Settings,
                  max_boxes: int) -> tuple[list[Task], int, int]:
    """Tasks covering every system's initial box, and the boxes the pre-pave processed and found.

    Solution boxes found by the pre-pave go into tasks that only classify them; what is left of
    ``max_boxes`` is dealt to the tasks that pave.
    """
    tasks: list[Task] = []
    processed = found = 0
    for source, paver in context.pavers.items():
        budget = min(settings.prepave_boxes, max_boxes - processed)
        limits = Limits(max_boxes=budget, max_seconds=settings.prepave_seconds)
        result = paver.run(context.sigma, None, limits)
        processed += result.stats.boxes_processed
        found += len(result.solutions)
        tasks += split_work(source, source, result.frontier, result.solutions,
                            settings.initial_tasks, settings.classify_boxes)
    return deal_budget(tasks, max_boxes - processed), processed, found
