"""RQ job functions (enqueued by dotted path from jobs.enqueue)."""

from __future__ import annotations

import json
import logging
import secrets
import time
from dataclasses import replace
from functools import cache

from rq import get_current_job
from rq.exceptions import AbandonedJobError
from rq.job import Job

from jobs.config import Settings
from jobs.schema import TERMINAL, Outcome
from jobs.store import JobStore, connect
from jobs.versions import differences
from worker.context import context_for
from worker.lease import Lease
from worker.solve import execute

log = logging.getLogger(__name__)

DEFER_SECONDS = 1.0  # pause before a refused task goes back on the queue (at most lease / 4)
_refused: set[str] = set()  # jobs whose refusal this process has logged


@cache
def store() -> JobStore:
    """This process's job store, configured from the environment."""
    settings = Settings.from_env()
    return JobStore(connect(settings.redis_url), settings)


def run_task(job_id: str, task_id: str) -> str:
    """Run one task of a singmap job: claim its lease, compute, commit; returns what happened."""
    jobs = store()
    if not runs_here(jobs, job_id, task_id):
        return "deferred"
    token = secrets.token_hex(16)
    status = jobs.claim(job_id, task_id, token, get_current_job().id)
    if status in ("gone", "busy"):
        return status
    try:
        with Lease(jobs, job_id, task_id, token) as lease:
            job = jobs.job(job_id)
            task = jobs.task(job_id, task_id)
            started, clock = time.time(), time.perf_counter()
            outcome = Outcome()
            if status == "running":
                outcome = execute(context_for(job_id, job), job, task_id, task, lease,
                                  jobs.settings)
            outcome = replace(outcome, started=started, seconds=time.perf_counter() - clock)
            committed = jobs.commit(job_id, task_id, token, outcome)
    except BaseException:
        jobs.release(job_id, task_id, token)
        raise
    return "committed" if committed else "duplicate"


def runs_here(jobs: JobStore, job_id: str, task_id: str) -> bool:
    """Whether this worker's library versions match the ones the job was created with (a job
    that has ended, or one that recorded none, runs anywhere).  If not, the task is left
    unclaimed and goes back to the end of the queue after a pause, for a matching worker; the
    reason is logged once per job.

    The pause (``DEFER_SECONDS``, at most a quarter lease) keeps a fleet without a matching
    worker from spinning, and is shorter than a reaper round, so the reaper never takes the
    deferring RQ job for one whose worker died before its claim.
    """
    job = jobs.job(job_id)
    if job is None or job["status"] in TERMINAL or "versions" not in job:
        return True
    differ = differences(json.loads(job["versions"]))
    if not differ:
        return True
    if job_id not in _refused:
        _refused.add(job_id)
        log.warning("job %s: not running its tasks here, the versions differ (job, worker): %s",
                    job_id, differ)
    time.sleep(min(DEFER_SECONDS, jobs.settings.lease_seconds / 4))
    jobs.defer(job_id, task_id)
    return False


def task_failed(job: Job, connection: object, exc_type: type, exc: BaseException,
                traceback: object) -> None:
    """RQ failure callback: a task that raised on its last retry fails its singmap job.

    Abandoned runs (a killed worker) are left to the lease reaper, which re-queues them.
    """
    if issubclass(exc_type, AbandonedJobError) or (job.retries_left or 0) > 0:
        return
    job_id, task_id = job.args
    store().end(job_id, "failed", f"task {task_id}: {exc_type.__name__}: {exc}")
