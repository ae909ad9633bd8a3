"""Redis key names: every key of a job lives under ``singmap:{<id>}``, hash-tagged by the job id
so that a job's keys share one Redis Cluster slot (each Lua script touches one job only)."""

from __future__ import annotations

import re
import secrets
from dataclasses import dataclass

ROOT = "singmap"
JOBS = f"{ROOT}:jobs"
ACTIVE = f"{ROOT}:live"
TASK_SECONDS = f"{ROOT}:metrics:task_seconds"  # hash: histogram bucket -> tasks, and "sum"
JOB_ID = re.compile(r"[A-Za-z0-9_-]{22}")
"""What :func:`new_job_id` makes; any other id names no job (and reads no key)."""


def new_job_id() -> str:
    """A fresh, unguessable job id (128 random bits)."""
    return secrets.token_urlsafe(16)


@dataclass(frozen=True)
class JobKeys:
    """The keys of one job."""

    job_id: str

    @property
    def prefix(self) -> str:
        """The common prefix of the job's keys."""
        return f"{ROOT}:{{{self.job_id}}}"

    @property
    def job(self) -> str:
        """Hash: status, options, counters, timestamps."""
        return self.prefix

    @property
    def running(self) -> str:
        """Hash: task id -> phase (``solving`` / ``classifying``) of the tasks holding a lease."""
        return f"{self.prefix}:running"

    @property
    def boxes(self) -> str:
        """Hash: box key -> box record (JSON)."""
        return f"{self.prefix}:boxes"

    @property
    def order(self) -> str:
        """Sorted set (all scores 0): every box key, in lexicographic order."""
        return f"{self.prefix}:order"

    @property
    def result_order(self) -> str:
        """Sorted set (all scores 0): ``<rank> <box key>`` per box (jobs.records.rank), whose
        lexicographic order is the CLI's order (solver.io.record_key)."""
        return f"{self.prefix}:ranked"

    @property
    def tally(self) -> str:
        """Hash: summary counter (jobs.records.tally) -> boxes counted."""
        return f"{self.prefix}:tally"

    @property
    def trace(self) -> str:
        """Hash: task id -> JSON of its successful run (jobs.trace), for the fleet simulation."""
        return f"{self.prefix}:trace"

    def task(self, task_id: str) -> str:
        """Hash: a task's system, boxes, state, run count and the RQ job that claimed it."""
        return f"{self.prefix}:task:{task_id}"

    def lease(self, task_id: str) -> str:
        """String with a TTL: the token of the worker running a task."""
        return f"{self.prefix}:lease:{task_id}"

    def index(self, kind: str, value: str) -> str:
        """Sorted set (scores 0): keys of the boxes whose ``kind`` (class, source) has ``value``."""
        return f"{self.prefix}:idx:{kind}:{value}"
