"""How tasks go on the RQ queue: the one place their timeouts, retries and TTLs are declared."""

from __future__ import annotations

from collections.abc import Iterable

from redis.client import Pipeline
from rq import Callback, Queue, Retry

from jobs.config import Settings

TASK_FUNCTION = "worker.tasks.run_task"
FAILURE_CALLBACK = "worker.tasks.task_failed"
RESULT_TTL = 600


def enqueue_tasks(queue: Queue, settings: Settings, job_id: str, task_ids: Iterable[str],
                  pipeline: Pipeline) -> None:
    """Put one RQ job per task on ``queue`` in ``pipeline`` (sent when the caller executes it)."""
    datas = [
        Queue.prepare_data(
            TASK_FUNCTION,
            args=(job_id, task_id),
            timeout=settings.job_timeout,
            result_ttl=RESULT_TTL,
            failure_ttl=settings.job_ttl,
            ttl=settings.job_ttl,
            description=f"singmap job {job_id} task {task_id}",
            retry=Retry(max=settings.task_retries),
            on_failure=Callback(FAILURE_CALLBACK),
        )
        for task_id in task_ids
    ]
    if datas:
        queue.enqueue_many(datas, pipeline=pipeline)
