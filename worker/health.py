"""``python -m worker --check``: whether Redis answers and this host runs a live RQ worker."""

from __future__ import annotations

import os
import socket

from redis import Redis
from redis.exceptions import RedisError
from rq import Queue, SimpleWorker

from jobs.config import Settings

TIMEOUT_SECONDS = 3.0


def alive(pid: int | None) -> bool:
    """Whether a process with this id runs on this host."""
    if not pid:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def live_workers(settings: Settings) -> list[str]:
    """Names of the RQ workers of this host on the singmap queue whose heartbeat key is current
    (RQ lets it expire when the worker stops beating) and whose process is running."""
    connection = Redis.from_url(settings.redis_url, socket_timeout=TIMEOUT_SECONDS,
                                socket_connect_timeout=TIMEOUT_SECONDS)
    connection.ping()
    host = socket.gethostname()
    queue = Queue(settings.queue, connection=connection)
    return [w.name for w in SimpleWorker.all(queue=queue)
            if w.hostname == host and alive(w.pid)]


def check() -> int:
    """Print the health of this host's workers; exit status 0 when healthy, else 1."""
    try:
        names = live_workers(Settings.from_env())
    except (RedisError, OSError, ValueError) as err:
        print(f"unhealthy: {type(err).__name__}: {err}")
        return 1
    if not names:
        print(f"unhealthy: no live singmap worker on {socket.gethostname()}")
        return 1
    print(f"ok: {len(names)} live worker(s): {', '.join(sorted(names))}")
    return 0
