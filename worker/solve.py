"""One task's computation: pave its boxes within a budget, classify the solution boxes."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from jobs.config import Settings
from jobs.records import stored
from jobs.schema import Outcome
from jobs.split import deal_budget, split_work
from jobs.wire import decode_boxes
from solver.io import records_from_boxes
from solver.paver import Limits
from solver.run import classify_records, refine_record
from worker.context import JobContext
from worker.lease import Lease

CLASSIFY_BATCH = 16  # records classified between two stop checks (without a refine floor)


def task_limits(job: dict[str, str], task: dict[str, str], settings: Settings) -> Limits:
    """The paver limits of a task: the time slice, cut by the job's deadline, and the task's
    share of the job's box budget."""
    seconds = max(0.0, min(settings.task_seconds, float(job["deadline"]) - time.time()))
    return Limits(max_boxes=int(task.get("budget") or 0), max_seconds=seconds)


def execute(context: JobContext, job: dict[str, str], task_id: str, task: dict[str, str],
            lease: Lease, settings: Settings) -> Outcome:
    """Pave the task's boxes, then classify up to ``classify_boxes`` solution boxes itself.

    The open frontier (with what is left of the task's box budget) and the solution boxes beyond
    that go back on the queue as new tasks.  Classification stops early when the job is no longer
    running, its deadline has passed or the lease was lost (``Outcome.cut``).
    """
    started = time.perf_counter()
    system = task["system"]
    paver = context.pavers[system]
    n_x = paver.system.n_x
    boxes = decode_boxes(task["boxes"], n_x)
    result = paver.run(context.sigma, boxes, task_limits(job, task, settings))
    solved = decode_boxes(task["solutions"], n_x)
    solutions = np.concatenate([solved, result.solutions])
    own = solutions[: settings.classify_boxes] if context.classify else solutions
    children = split_work(task_id, system, result.frontier, solutions[len(own):],
                          settings.fanout, settings.classify_boxes)
    left = max(0, int(task.get("budget") or 0) - result.stats.boxes_processed)
    records = records_from_boxes(context.model, paver.system, own)
    done = len(records)
    if context.classify and records:
        lease.set_phase("classifying")
        records, done = classified(context, records, job.get("refine_floor"),
                                   stop_check(lease, job))
    return Outcome(
        records=[stored(context.model, r) for r in records],
        children=deal_budget(children, left),
        found=len(result.solutions),
        classified=done if context.classify else 0,
        processed=result.stats.boxes_processed,
        cut=done < len(own),
        seconds=time.perf_counter() - started,
    )


def stop_check(lease: Lease, job: dict[str, str]) -> Callable[[], bool]:
    """Whether a task should stop now: its lease was lost, its job is no longer running (it was
    cancelled) or the job's deadline has passed."""
    deadline = float(job["deadline"])
    return lambda: (lease.lost or time.time() >= deadline
                    or lease.store.status(lease.job_id) != "running")


def classified(context: JobContext, records: list[dict], refine_floor: str | None,
               stop: Callable[[], bool]) -> tuple[list[dict], int]:
    """Records classified as by ``singmap classify [--refine-floor F]`` (jobs.pipeline),
    ``CLASSIFY_BATCH`` at a time (one at a time with a floor) until ``stop()``; the classified
    records and how many of ``records`` they cover."""
    floor = None if refine_floor is None else float(refine_floor)
    step = CLASSIFY_BATCH if floor is None else 1
    leaves: list[dict] = []
    for k in range(0, len(records), step):
        if stop():
            return leaves, k
        if floor is None:
            leaves += classify_records(context.classifier, context.model, records[k:k + step])
        else:
            leaves += refine_record(context.classifier, context.model, records[k], floor)
    return leaves, len(records)
