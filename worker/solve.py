"""One task's computation: pre-pave or pave its boxes within a budget, classify the solution
boxes."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from jobs.config import Settings
from jobs.records import stored
from jobs.schema import Outcome, Task
from jobs.split import child_tasks
from jobs.wire import decode_boxes
from solver.deadline import after
from solver.io import records_from_boxes
from solver.run import classify_until
from worker.context import JobContext
from worker.lease import Lease


def seconds_left(job: dict[str, str]) -> float:
    """Seconds until the job's deadline."""
    return float(job["deadline"]) - time.time()


def execute(context: JobContext, job: dict[str, str], task_id: str, task: dict[str, str],
            lease: Lease, settings: Settings) -> Outcome:
    """Run a task as the frontier policy says (jobs.frontier): a ``prepave`` task paves its
    system's initial box, a ``solve`` task its boxes, for one slice within its box budget; then
    classify up to ``classify_boxes`` solution boxes itself (a pre-pave leaves them all to
    ``classify`` tasks, so that its frontier is dealt at once).

    The open frontier (with what is left of the task's box budget) and the solution boxes beyond
    that go back on the queue as new tasks.  Classification stops early when the job is no longer
    running, its deadline has passed or the lease was lost (``Outcome.cut``).
    """
    parent = Task(task_id, task["system"], task["kind"])
    first = parent.kind == "prepave"
    paver = context.pavers[parent.system]
    n_x, budget = paver.system.n_x, int(task["budget"])
    boxes = paver.system.initial_box[None] if first else decode_boxes(task["boxes"], n_x)
    policy = settings.policy()
    deadline = after(seconds_left(job))
    result = paver.run(context.sigma, boxes, policy.limits(first, budget, deadline))
    solved = decode_boxes(task["solutions"], n_x)
    solutions = np.concatenate([solved, result.solutions])
    own = solutions[: 0 if first else settings.classify_boxes] if context.classify else solutions
    children = child_tasks(policy, parent, result.frontier,
                           max(0, budget - result.stats.boxes_processed), solutions[len(own):],
                           settings.classify_boxes)
    records = records_from_boxes(context.model, paver.system, own)
    done = len(records)
    if context.classify and records:
        lease.set_phase("classifying")
        floor = job.get("refine_floor")
        records, done = classify_until(context.classifier, context.model, records,
                                       None if floor is None else float(floor),
                                       deadline, stop_check(lease, job))
    return Outcome(
        records=[stored(context.model, r) for r in records],
        children=children,
        found=len(result.solutions),
        classified=done if context.classify else 0,
        processed=result.stats.boxes_processed,
        cut=done < len(own),
    )


def stop_check(lease: Lease, job: dict[str, str]) -> Callable[[], bool]:
    """Whether a task should stop now: its lease was lost, its job is no longer running (it was
    cancelled) or the job's deadline has passed."""
    deadline = float(job["deadline"])
    return lambda: (lease.lost or time.time() >= deadline
                    or lease.store.status(lease.job_id) != "running")
