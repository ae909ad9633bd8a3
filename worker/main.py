"""The worker process: an RQ SimpleWorker on the singmap queue, plus the lease reaper.

SimpleWorker runs tasks in its own process, so the per-process cache of compiled jobs
(worker.context) survives from one task to the next, and a SIGKILL takes the task with it.
"""

from __future__ import annotations

import logging

from redis import Redis
from rq import Queue, SimpleWorker

from service.config import Settings
from worker.lease import start_reaper
from worker.tasks import store


def run_worker(burst: bool = False) -> None:
    """Serve tasks until stopped (or, with ``burst``, until the queue is empty)."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    jobs = store()
    settings: Settings = jobs.settings
    start_reaper(jobs)
    connection = Redis.from_url(settings.redis_url)
    queue = Queue(settings.queue, connection=connection)
    SimpleWorker([queue], connection=connection).work(burst=burst, with_scheduler=False)
