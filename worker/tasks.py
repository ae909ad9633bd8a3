"""RQ job functions (enqueued by dotted path from worker.enqueue)."""

from __future__ import annotations

import secrets
from functools import cache

from rq import get_current_job
from rq.exceptions import AbandonedJobError
from rq.job import Job

from service.config import Settings
from service.store import JobStore, Outcome, connect
from worker.context import context_for
from worker.lease import Lease
from worker.solve import execute


@cache
def store() -> JobStore:
    """This process's job store, configured from the environment."""
    settings = Settings.from_env()
    return JobStore(connect(settings.redis_url), settings)


def run_task(job_id: str, task_id: str) -> str:
    """Run one task of a singmap job: claim its lease, compute, commit; returns what happened."""
    jobs = store()
    token = secrets.token_hex(16)
    status = jobs.claim(job_id, task_id, token, get_current_job().id)
    if status in ("gone", "busy"):
        return status
    try:
        with Lease(jobs, job_id, task_id, token) as lease:
            job = jobs.job(job_id)
            task = jobs.task(job_id, task_id)
            outcome = Outcome()
            if status == "running":
                outcome = execute(context_for(job_id, job), job, task_id, task, lease,
                                  jobs.settings)
            committed = jobs.commit(job_id, task_id, token, outcome)
    except BaseException:
        jobs.release(job_id, task_id, token)
        raise
    return "committed" if committed else "duplicate"


def task_failed(job: Job, connection: object, exc_type: type, exc: BaseException,
                traceback: object) -> None:
    """RQ failure callback: a task that raised on its last retry fails its singmap job.

    Abandoned runs (a killed worker) are left to the lease reaper, which re-queues them.
    """
    if issubclass(exc_type, AbandonedJobError) or (job.retries_left or 0) > 0:
        return
    job_id, task_id = job.args
    store().end(job_id, "failed", f"task {task_id}: {exc_type.__name__}: {exc}")
