"""Task leases: a heartbeat thread keeps a running task's lease; a reaper re-queues lost ones.

A worker process killed with SIGKILL stops beating; its lease key expires after
``lease_seconds`` and the reaper of any live worker puts the task back on the queue. A worker
killed after RQ took a task's job off the queue but before the task's claim leaves no lease:
the reaper finds that RQ job still in flight (RQ's intermediate list or started registry) two
rounds in a row with its task unclaimed, and puts it back on the queue.
"""

from __future__ import annotations

import logging
import threading
import time

from redis import Redis
from redis.exceptions import RedisError
from rq.job import Job

from jobs.enqueue import TASK_FUNCTION
from jobs.store import JobStore

log = logging.getLogger(__name__)


class Lease:
    """Context manager: extends a task's lease every third of its length while the task runs;
    ``lost`` once a heartbeat found the lease taken (the task's commit will then be refused)."""

    def __init__(self, store: JobStore, job_id: str, task_id: str, token: str):
        self.store, self.job_id, self.task_id, self.token = store, job_id, task_id, token
        self.phase = "solving"
        self.lost = False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._beat, name=f"lease {task_id}", daemon=True)

    def set_phase(self, phase: str) -> None:
        """Record the task's phase (``solving`` or ``classifying``) now."""
        self.phase = phase
        self._extend()

    def _extend(self) -> None:
        """One heartbeat; notes (and logs) a lost lease."""
        if not self.store.heartbeat(self.job_id, self.task_id, self.token, self.phase):
            self.lost = True
            log.warning("task %s of job %s lost its lease", self.task_id, self.job_id)

    def _beat(self) -> None:
        """Heartbeat loop of the background thread."""
        while not self._stop.wait(self.store.settings.lease_seconds / 3):
            try:
                self._extend()
            except RedisError as err:
                log.warning("heartbeat of task %s failed (%s); trying again", self.task_id, err)

    def __enter__(self) -> Lease:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()


def reap_all(store: JobStore) -> int:
    """Re-queue the abandoned tasks of every active job; returns how many."""
    count = 0
    for job_id in store.active_jobs():
        requeued = store.reap(job_id)
        if requeued:
            log.warning("job %s: re-queued abandoned tasks %s", job_id, requeued)
        count += len(requeued)
    return count


class Reaper:
    """Re-queues lost tasks: expired leases, and RQ jobs whose worker died before the claim."""

    def __init__(self, store: JobStore, connection: Redis):
        self.store, self.connection = store, connection
        self.seen: set[str] = set()

    def round(self) -> int:
        """One reaper round; returns how many tasks went back on the queue."""
        return reap_all(self.store) + self.rescue()

    def rescue(self) -> int:
        """Re-queue the task RQ jobs in flight both now and last round whose task is unclaimed.

        Between RQ's dequeue and the claim a live worker spends milliseconds, a round is half a
        lease; a job still in flight a round later, unclaimed, was taken by a dead worker.
        """
        now = self.store.in_flight()
        stale, self.seen = sorted(now & self.seen), now
        rescued = [job.id for job in Job.fetch_many(stale, connection=self.connection)
                   if job is not None and job.func_name == TASK_FUNCTION
                   and self.store.rescue(job)]
        if rescued:
            log.warning("re-queued RQ jobs whose worker died before claiming them: %s", rescued)
        return len(rescued)


def start_reaper(store: JobStore, connection: Redis) -> threading.Thread:
    """Start a daemon thread that reaps every half lease length (``connection`` reads RQ jobs)."""
    reaper = Reaper(store, connection)
    period = store.settings.lease_seconds / 2

    def loop() -> None:
        """Reap forever; a Redis hiccup only skips one round."""
        while True:
            try:
                reaper.round()
            except RedisError as err:
                log.warning("reaper: redis unreachable (%s), next round in %.1f s", err, period)
            except Exception:
                log.exception("reaper round failed")
            time.sleep(period)

    thread = threading.Thread(target=loop, name="singmap reaper", daemon=True)
    thread.start()
    return thread
