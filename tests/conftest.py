"""Shared fixtures: a private redis-server, real RQ worker subprocesses, the service's app."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from redis import Redis
from service_support import free_port, start_redis

from solver.compiled import warm


def pytest_sessionstart(session: pytest.Session) -> None:
    """Compile the numba contractors once, before any test or worker process needs them (a
    fresh checkout would otherwise compile them in every process that starts at once)."""
    warm()


@pytest.fixture(scope="session")
def redis_url(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """URL of a private redis-server (no persistence) for the whole session, killed at the end."""
    port = free_port()
    server = start_redis(port, tmp_path_factory.mktemp("redis"), "--save", "",
                         "--appendonly", "no")
    try:
        yield f"redis://127.0.0.1:{port}/0"
    finally:
        server.kill()
        server.wait()


class Fleet:
    """Real ``python -m worker`` processes (RQ SimpleWorkers), all killed at teardown."""

    def __init__(self, env: dict[str, str], logs: Path):
        self.env, self.logs = env, logs
        self.procs: list[subprocess.Popen] = []

    def start(self, count: int = 1) -> list[subprocess.Popen]:
        """Start ``count`` worker processes."""
        started = []
        for _ in range(count):
            with open(self.logs / f"worker-{len(self.procs)}.log", "w") as log:
                proc = subprocess.Popen([sys.executable, "-m", "worker"], env=self.env,
                                        stdout=log, stderr=subprocess.STDOUT)
            self.procs.append(proc)
            started.append(proc)
        return started

    def stop(self) -> None:
        """Kill every worker started here."""
        for proc in self.procs:
            if proc.poll() is None:
                proc.kill()
            proc.wait()


@pytest.fixture
def fleet_factory(tmp_path: Path) -> Iterator:
    """Build fleets for given service settings; every process is killed at teardown."""
    fleets: list[Fleet] = []

    def make(settings) -> Fleet:
        """A fleet whose workers read ``settings`` from their environment."""
        fleet = Fleet({**os.environ, **settings.to_env()}, tmp_path)
        fleets.append(fleet)
        return fleet

    yield make
    for fleet in fleets:
        fleet.stop()


@pytest.fixture
def service_settings(redis_url: str):
    """Service settings for tests on an emptied database: short slices and leases, small fan-out."""
    from jobs.config import Settings

    Redis.from_url(redis_url).flushdb()
    return Settings(redis_url=redis_url, task_seconds=0.3, lease_seconds=1.5, prepave_boxes=8,
                    initial_tasks=4, fanout=2, classify_boxes=2, job_ttl=3600)


@pytest.fixture
def client(service_settings):
    """A test client of the app for ``service_settings``."""
    from fastapi.testclient import TestClient

    from service.app import create_app

    with TestClient(create_app(service_settings)) as test_client:
        yield test_client


@pytest.fixture
def fleet(fleet_factory, service_settings) -> Fleet:
    """A fleet of workers for ``service_settings`` (none started yet)."""
    return fleet_factory(service_settings)
