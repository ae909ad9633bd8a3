"""Worker processes: an RQ SimpleWorker on the singmap queue plus the lease reaper, or a pool.

SimpleWorker runs tasks in its own process, so the per-process cache of compiled jobs
(worker.context) survives from one task to the next, and a SIGKILL takes the task with it.
"""

from __future__ import annotations

import logging
import signal
import subprocess
import sys

from redis import Redis
from rq import Queue, SimpleWorker

from worker.lease import start_reaper
from worker.tasks import store


def run_worker(burst: bool = False) -> None:
    """Serve tasks until stopped (or, with ``burst``, until the queue is empty)."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    jobs = store()
    connection = Redis.from_url(jobs.settings.redis_url)
    start_reaper(jobs, connection)
    queue = Queue(jobs.settings.queue, connection=connection)
    SimpleWorker([queue], connection=connection).work(burst=burst, with_scheduler=False)


def run_pool(processes: int, env: dict[str, str]) -> int:
    """Run ``processes`` worker processes and wait for them. SIGTERM is passed on, and Ctrl-C
    reaches them as the terminal's process group: RQ's warm shutdown lets each finish its task.
    Returns the worst exit status."""
    procs = [subprocess.Popen([sys.executable, "-m", "worker"], env=env) for _ in range(processes)]

    def forward(signum: int, _frame: object) -> None:
        """Pass SIGTERM to every worker."""
        for proc in procs:
            if proc.poll() is None:
                proc.send_signal(signum)

    previous = {signal.SIGTERM: signal.signal(signal.SIGTERM, forward),
                signal.SIGINT: signal.signal(signal.SIGINT, signal.SIG_IGN)}
    try:
        return max(abs(proc.wait()) for proc in procs)
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
