"""One task's computation: pave its boxes within a budget, classify the solution boxes."""

from __future__ import annotations

import time

import numpy as np

from service.config import Settings
from service.store import Outcome
from service.wire import decode_boxes
from solver.io import records_from_boxes
from solver.paver import Limits
from solver.pipeline import classify_records, refine_record
from worker.context import JobContext
from worker.lease import Lease
from worker.records import stored
from worker.split import split_work


def task_limits(job: dict[str, str], settings: Settings) -> Limits:
    """The paver limits of a task: the time slice, cut by the job's deadline and box budget."""
    seconds = settings.task_seconds
    if job.get("deadline"):
        seconds = max(0.0, min(seconds, float(job["deadline"]) - time.time()))
    boxes = None
    if job.get("max_boxes"):
        boxes = max(0, int(job["max_boxes"]) - int(job["boxes_processed"]))
    return Limits(max_boxes=boxes, max_seconds=seconds)


def execute(context: JobContext, job: dict[str, str], task_id: str, task: dict[str, str],
            lease: Lease, settings: Settings) -> Outcome:
    """Pave the task's boxes, then classify up to ``classify_boxes`` solution boxes itself.

    The open frontier and the solution boxes beyond that go back on the queue as new tasks.
    """
    system = task["system"]
    paver = context.pavers[system]
    n_x = paver.system.n_x
    boxes = decode_boxes(task["boxes"], n_x)
    result = paver.run(context.sigma, boxes, task_limits(job, settings))
    solved = decode_boxes(task["solutions"], n_x)
    solutions = np.concatenate([solved, result.solutions])
    own = solutions[: settings.classify_boxes] if context.classify else solutions
    children = split_work(task_id, system, result.frontier, solutions[len(own):],
                          settings.fanout, settings.classify_boxes)
    records = records_from_boxes(context.model, paver.system, own)
    if context.classify and records:
        lease.set_phase("classifying")
        records = classified(context, records, job.get("refine_floor"))
    return Outcome(
        records=[stored(context.model, r) for r in records],
        children=children,
        found=len(result.solutions),
        classified=len(own) if context.classify else 0,
        processed=result.stats.boxes_processed,
    )


def classified(context: JobContext, records: list[dict], refine_floor: str | None) -> list[dict]:
    """Records classified as by ``singmap classify [--refine-floor F]`` (solver.pipeline)."""
    if refine_floor is None:
        return classify_records(context.classifier, context.model, records)
    floor = float(refine_floor)
    return [leaf for r in records
            for leaf in refine_record(context.classifier, context.model, r, floor)]
