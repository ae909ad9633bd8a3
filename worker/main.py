"""Worker processes: an RQ SimpleWorker on the singmap queue plus the lease reaper, or a pool.

SimpleWorker runs tasks in its own process, so the per-process cache of compiled jobs
(worker.context) survives from one task to the next, and a SIGKILL takes the task with it.
A Redis outage ends RQ's work loop (RQ quits on most connection errors); the process waits for
Redis with backoff and starts a new one, and a pool starts again a process that died.  A worker
started while Redis is down waits for it the same way before its first loop (RQ's worker names
its connection on Redis as it is built).
"""

from __future__ import annotations

import logging
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from typing import TypeVar

from redis import Redis
from redis.exceptions import RedisError
from rq import Queue, SimpleWorker

from worker.lease import start_reaper
from worker.tasks import store

log = logging.getLogger(__name__)

RETRY_FIRST = 1.0
RETRY_MAX = 30.0
POLL_SECONDS = 0.2
STOPPED = (0, -signal.SIGTERM, -signal.SIGINT)  # exit statuses of a process asked to stop
WORKER = [sys.executable, "-m", "worker"]  # one worker process, the pool's command
T = TypeVar("T")


class TaskWorker(SimpleWorker):
    """RQ's SimpleWorker, remembering whether a warm shutdown (SIGTERM, SIGINT) was asked for."""

    stop_asked = False

    def request_stop(self, signum: int, frame: object) -> None:
        """Note the request, then stop as RQ does (after the running task)."""
        self.stop_asked = True
        super().request_stop(signum, frame)

    def unsubscribe(self) -> None:
        """Stop RQ's command thread without waiting for it: redis-py's ``stop`` joins it, and
        its poll lasts up to a minute, which held every warm shutdown (and restart) that long.
        The daemon thread closes its connection when that poll ends."""
        if self.pubsub_thread:
            self.pubsub_thread._running.clear()  # what PubSubWorkerThread.stop does, unjoined


def run_worker(burst: bool = False) -> None:
    """Serve tasks until stopped (or, with ``burst``, until the queue is empty); a work loop that
    ended any other way (Redis went away) is started again once Redis answers."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    jobs = store()
    connection = Redis.from_url(jobs.settings.redis_url)
    start_reaper(jobs, connection)
    queue = Queue(jobs.settings.queue, connection=connection)
    while True:
        worker = when_redis_answers(lambda: TaskWorker([queue], connection=connection))
        try:
            worker.work(burst=burst, with_scheduler=False)
            if burst:
                return
        except RedisError as err:
            log.warning("worker %s lost redis: %s", worker.name, err)
        if worker.stop_asked:
            return
        for signum in (signal.SIGTERM, signal.SIGINT):
            signal.signal(signum, leave)
        recover(worker)


def leave(signum: int, _frame: object) -> None:
    """Signal handler between two work loops: no task runs, so stop at once."""
    raise SystemExit(0)


def recover(worker: TaskWorker) -> None:
    """After RETRY_FIRST seconds, finish the ended work loop's teardown once Redis answers: RQ
    could not do it without Redis (marks the RQ worker dead, stops its pubsub thread)."""
    time.sleep(RETRY_FIRST)
    when_redis_answers(worker.teardown)
    log.warning("redis answers: restarting the RQ worker")


def when_redis_answers(action: Callable[[], T]) -> T:
    """The result of ``action``, called again while it fails for want of Redis (backoff from
    RETRY_FIRST to RETRY_MAX seconds)."""
    delay = RETRY_FIRST
    while True:
        try:
            return action()
        except RedisError as err:
            log.warning("redis unreachable (%s), retrying in %.0f s", err, delay)
            time.sleep(delay)
            delay = min(2 * delay, RETRY_MAX)


class Child:
    """One process of a pool, started again after a pause when it dies unasked."""

    def __init__(self, name: str, command: list[str], env: dict[str, str],
                 logger: logging.Logger = log):
        """Start ``command``; ``name`` is what ``logger``'s restart lines call it."""
        self.name, self.command, self.env, self.log = name, command, env, logger
        self.delay = RETRY_FIRST
        self.start()

    def start(self) -> None:
        """Start the process."""
        self.proc = subprocess.Popen(self.command, env=self.env)
        self.started = time.monotonic()
        self.restart_at: float | None = None
        self.signalled = False

    def stop(self, signum: int) -> None:
        """Pass a stop signal on, once per process."""
        if self.proc.poll() is None and not self.signalled:
            self.proc.send_signal(signum)
            self.signalled = True

    def check(self, stopping: bool) -> bool:
        """Restart the process if it exited abnormally (not on a stop request, and the pool is
        not stopping) once its pause is over; False when it has ended for good. The pause
        doubles, up to RETRY_MAX, while the process keeps dying within RETRY_MAX s of its start."""
        status = self.proc.poll()
        if status is None:
            return True
        if stopping or status in STOPPED:
            return False
        now = time.monotonic()
        if self.restart_at is None:
            if now - self.started > RETRY_MAX:
                self.delay = RETRY_FIRST
            self.restart_at = now + self.delay
            self.log.warning("%s exited with status %d, restarting in %.0f s",
                             self.name, status, self.delay)
            self.delay = min(2 * self.delay, RETRY_MAX)
        elif now >= self.restart_at:
            self.start()
        return True


def run_pool(processes: int, env: dict[str, str]) -> int:
    """Run ``processes`` worker processes until they end (``supervise``): RQ's warm shutdown
    lets each finish its task. Returns the worst exit status."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    return supervise([Child(f"worker {number}", WORKER, env) for number in range(processes)])


def supervise(children: list[Child]) -> int:
    """Watch started processes until they end, restarting any that dies abnormally.

    SIGTERM is passed on; Ctrl-C reaches them as the terminal's process group (the pool only
    notes it). None is restarted after a stop. Returns the worst exit status, a process that
    ended as asked (STOPPED) counting as 0.
    """
    asked: list[int] = []

    def note(signum: int, _frame: object) -> None:
        """Remember a stop request (the loop below passes SIGTERM on)."""
        asked.append(signum)

    previous = {signum: signal.signal(signum, note) for signum in (signal.SIGTERM, signal.SIGINT)}
    try:
        while True:
            if signal.SIGTERM in asked:
                for child in children:
                    child.stop(signal.SIGTERM)
            if not any([child.check(bool(asked)) for child in children]):
                return max(0 if child.proc.returncode in STOPPED else abs(child.proc.returncode)
                           for child in children)
            time.sleep(POLL_SECONDS)
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
