"""A job's tasks: its first ones (a pre-pave per system), and a task's children: its open
frontier dealt by the frontier policy (jobs.frontier) into paving tasks, and the solution boxes
it leaves in classifying tasks."""

from __future__ import annotations

import numpy as np

from jobs.frontier import Policy, shares
from jobs.schema import Task
from solver.run import SYSTEMS


def child_tasks(policy: Policy, parent: Task, frontier: np.ndarray, budget: int,
                solutions: np.ndarray, classify_boxes: int) -> list[Task]:
    """Tasks ``<parent>.<i>`` paving the pieces of ``frontier`` with their shares of
    ``budget``, and tasks ``<parent>.c<j>`` classifying ``solutions``, ``classify_boxes`` at a
    time."""
    first = parent.kind == "prepave"
    tasks = [Task(f"{parent.task_id}.{i}", parent.system, "solve", parent.task_id, boxes=part,
                  budget=share)
             for i, (part, share) in enumerate(policy.split(first, frontier, budget))]
    tasks += [Task(f"{parent.task_id}.c{j}", parent.system, "classify", parent.task_id,
                   solutions=solutions[k:k + classify_boxes])
              for j, k in enumerate(range(0, len(solutions), classify_boxes))]
    return tasks


def first_tasks(system: str, max_boxes: int) -> list[Task]:
    """A job's first tasks: a pre-pave of each system of ``system`` (``singular``: forward and
    inverse), sharing ``max_boxes``."""
    sources = SYSTEMS[system]
    return [Task(source, source, "prepave", budget=share)
            for source, share in zip(sources, shares(max_boxes, len(sources)), strict=True)]
