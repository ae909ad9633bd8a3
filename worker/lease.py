"""Task leases: a heartbeat thread keeps a running task's lease; a reaper re-queues lost ones.

A worker process killed with SIGKILL stops beating; its lease key expires after
``lease_seconds`` and the reaper of any live worker puts the task back on the queue.
"""

from __future__ import annotations

import logging
import threading
import time

from redis.exceptions import RedisError

from service.store import JobStore

log = logging.getLogger(__name__)


class Lease:
    """Context manager: extends a task's lease every third of its length while the task runs."""

    def __init__(self, store: JobStore, job_id: str, task_id: str, token: str):
        self.store, self.job_id, self.task_id, self.token = store, job_id, task_id, token
        self.phase = "solving"
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._beat, name=f"lease {task_id}", daemon=True)

    def set_phase(self, phase: str) -> None:
        """Record the task's phase (``solving`` or ``classifying``) now."""
        self.phase = phase
        self.store.heartbeat(self.job_id, self.task_id, self.token, phase)

    def _beat(self) -> None:
        """Heartbeat loop of the background thread."""
        while not self._stop.wait(self.store.settings.lease_seconds / 3):
            try:
                if not self.store.heartbeat(self.job_id, self.task_id, self.token, self.phase):
                    log.warning("task %s of job %s lost its lease", self.task_id, self.job_id)
            except RedisError:
                log.exception("heartbeat of task %s failed; trying again", self.task_id)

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


def start_reaper(store: JobStore) -> threading.Thread:
    """Start a daemon thread that reaps every half lease length."""

    def loop() -> None:
        """Reap forever; a Redis hiccup only skips one round."""
        while True:
            try:
                reap_all(store)
            except Exception:
                log.exception("reaper round failed")
            time.sleep(store.settings.lease_seconds / 2)

    thread = threading.Thread(target=loop, name="singmap reaper", daemon=True)
    thread.start()
    return thread
