"""The task trace of a job, for the fleet simulation: per successful task run, its parent, kind,
system, wall seconds, start time and the children it registered (one hash field per task,
under the job's keys, expiring with the job)."""

from __future__ import annotations

import json

from jobs.schema import Outcome, Task


def trace_entry(task: dict[str, str], outcome: Outcome, kept: list[Task]) -> str:
    """The JSON text recorded for a task's committed run (``task`` is its hash)."""
    return json.dumps({
        "parent": task.get("parent") or None,
        "kind": task.get("kind"),
        "system": task.get("system") or None,
        "seconds": outcome.seconds,
        "started": outcome.started,
        "children": [t.task_id for t in kept],
    })


def trace_tasks(entries: dict[str, str]) -> list[dict]:
    """The trace's task runs (the stored hash: task id -> entry), in the order they started."""
    tasks = [{"task": task_id, **json.loads(text)} for task_id, text in entries.items()]
    return sorted(tasks, key=lambda t: (t["started"], t["task"]))
