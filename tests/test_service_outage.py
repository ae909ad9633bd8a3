"""Redis outages and dying worker processes: the workers come back by themselves, and the job
still ends with exactly the CLI's boxes."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from service_support import (
    all_boxes,
    box_set,
    children,
    free_port,
    mechanism,
    solved_records,
    start_redis,
    submit,
    wait_for_log,
    wait_until,
)

from service.app import create_app
from worker.main import RETRY_FIRST

OUTAGE_SECONDS = 3.0
SIGMA = 0.01  # about 4,000 boxes: the job is still solving when Redis goes away


class DurableRedis:
    """A private redis-server fsyncing every write to its AOF, killed and started again on the
    same port and files."""

    def __init__(self, workdir: Path):
        self.port, self.workdir = free_port(), workdir
        self.start()

    @property
    def url(self) -> str:
        """Its URL."""
        return f"redis://127.0.0.1:{self.port}/0"

    def start(self) -> None:
        """Start the server (it reloads its AOF)."""
        self.proc = start_redis(self.port, self.workdir, "--save", "", "--appendonly", "yes",
                                "--appendfsync", "always")

    def kill(self) -> None:
        """SIGKILL the server."""
        self.proc.kill()
        self.proc.wait()


@pytest.fixture
def durable_redis(tmp_path: Path):
    """A DurableRedis for one test, killed at teardown."""
    server = DurableRedis(tmp_path)
    yield server
    server.kill()


def test_workers_outlive_a_redis_outage(durable_redis, service_settings, fleet_factory,
                                        tmp_path):
    settings = service_settings.model_copy(update={"redis_url": durable_redis.url})
    workers = fleet_factory(settings).start(2)
    with TestClient(create_app(settings)) as client:
        job_id = submit(client, mechanism("arm2r"), sigma=SIGMA, classify=False)
        info = wait_until(client, job_id, until=lambda info: info["progress"]["tasks_done"] >= 2)
        assert info["status"] == "solving", info
        durable_redis.kill()  # mid-job: the workers' tasks and RQ loops all hit the outage
        time.sleep(OUTAGE_SECONDS)
        durable_redis.start()
        info = wait_until(client, job_id)
        assert info["status"] == "done", info
        assert box_set(all_boxes(client, job_id, limit=100)) == box_set(
            solved_records("arm2r", SIGMA))
    assert [worker.poll() for worker in workers] == [None, None]
    logs = [path.read_text() for path in sorted(tmp_path.glob("worker-*.log"))]
    # a worker whose task or heartbeat hit the outage restarts its RQ loop; one waiting in RQ's
    # dequeue at that moment (an idle host finishes tasks fast) is retried by RQ itself
    said = ("redis answers: restarting the RQ worker", "could not connect to Redis instance")
    assert all(any(line in log for line in said) for log in logs), logs[0][-3000:]
    assert any(said[0] in log for log in logs), logs[0][-3000:]


def test_a_worker_started_while_redis_is_down_waits_for_it(durable_redis, service_settings,
                                                           fleet_factory, tmp_path):
    settings = service_settings.model_copy(update={"redis_url": durable_redis.url})
    durable_redis.kill()
    (worker,) = fleet_factory(settings).start(1)
    log = tmp_path / "worker-0.log"
    wait_for_log(log, "worker.main redis unreachable", proc=worker)  # its RQ worker was refused
    durable_redis.start()
    with TestClient(create_app(settings)) as client:
        job_id = submit(client, mechanism("arm2r"), sigma=0.1, classify=False)
        info = wait_until(client, job_id)
        assert info["status"] == "done", info
        assert box_set(all_boxes(client, job_id, limit=100)) == box_set(
            solved_records("arm2r", 0.1))
    assert worker.poll() is None, log.read_text()[-3000:]


def settle(pool: subprocess.Popen, log: Path, count: int, started: int,
           timeout: float = 60.0) -> list[int]:
    """Wait until the pool has ``count`` children and ``started`` RQ workers were listening
    (the log says so); the children's ids."""
    deadline = time.monotonic() + timeout
    while True:
        pids = children(pool.pid)
        if len(pids) == count and log.read_text().count("Listening on") == started:
            return pids
        assert time.monotonic() < deadline and pool.poll() is None, pids
        time.sleep(0.1)


def test_the_pool_restarts_a_worker_that_died_but_not_one_that_was_stopped(service_settings,
                                                                            tmp_path):
    env = {**os.environ, **service_settings.to_env()}
    log = tmp_path / "pool.log"
    with open(log, "w") as out:
        pool = subprocess.Popen([sys.executable, "-m", "worker", "2"], env=env, stdout=out,
                                stderr=subprocess.STDOUT, start_new_session=True)
    try:
        killed, stopped = settle(pool, log, 2, 2)
        os.kill(killed, signal.SIGKILL)
        assert killed not in settle(pool, log, 2, 3)
        os.kill(stopped, signal.SIGTERM)  # a warm shutdown: that worker is meant to end
        time.sleep(2 * RETRY_FIRST)
        assert stopped not in settle(pool, log, 1, 3)
        pool.send_signal(signal.SIGTERM)
        assert pool.wait(timeout=30) == 0
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(pool.pid, signal.SIGKILL)
        pool.wait()
    text = log.read_text()
    assert text.count("exited with status -9, restarting in 1 s") == 1, text[-3000:]
    assert text.count(", restarting") == 1
