"""Helpers of the service tests: a redis-server, submit, poll, reference boxes, box sets."""

from __future__ import annotations

import json
import shutil
import socket
import subprocess
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from functools import cache
from pathlib import Path

import pytest
from redis import Redis
from redis.exceptions import ConnectionError as RedisConnectionError

from jobs import pipeline
from solver.model import compile_mechanism, load_mechanism

ROOT = Path(__file__).resolve().parent.parent
ENDED = ("done", "failed", "cancelled", "truncated")
REDIS_START_SECONDS = 10.0


def free_port() -> int:
    """A TCP port that was free a moment ago."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def children(pid: int) -> list[int]:
    """The ids of a process's live child processes."""
    return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]


def start_redis(port: int, workdir: Path, *options: str) -> subprocess.Popen:
    """A redis-server on ``port`` keeping its files in ``workdir``, once it answers a PING."""
    if shutil.which("redis-server") is None:
        pytest.skip("redis-server is not installed")
    server = subprocess.Popen(
        ["redis-server", "--port", str(port), "--bind", "127.0.0.1", "--dir", str(workdir),
         *options],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + REDIS_START_SECONDS
    while True:
        try:
            Redis(host="127.0.0.1", port=port).ping()
            return server
        except RedisConnectionError:
            if time.monotonic() > deadline or server.poll() is not None:
                server.kill()
                raise
            time.sleep(0.05)


@contextmanager
def served(app) -> Iterator[str]:
    """The app on a free local port (uvicorn in a thread): its URL."""
    import uvicorn

    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not server.started:
        assert time.monotonic() < deadline and thread.is_alive()
        time.sleep(0.05)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join(10)



def wait_for_log(path: Path, text: str, timeout: float = 60.0,
                 proc: subprocess.Popen | None = None) -> str:
    """The log's text once it contains ``text`` (failing at once if ``proc`` has exited)."""
    deadline = time.monotonic() + timeout
    while text not in (log := path.read_text() if path.exists() else ""):
        assert proc is None or proc.poll() is None, f"the process exited:\n{log[-3000:]}"
        assert time.monotonic() < deadline, f"no {text!r} in the log:\n{log[-3000:]}"
        time.sleep(0.1)
    return log

def mechanism(name: str) -> dict:
    """A mechanism from examples/ or tests/data/ by file stem."""
    for folder in (ROOT / "examples", ROOT / "tests" / "data"):
        path = folder / f"{name}.json"
        if path.exists():
            return json.loads(path.read_text())
    raise FileNotFoundError(name)


def submit(client, mech: dict, **options) -> str:
    """POST a job, check the 202 answer, return its id."""
    response = client.post("/v1/jobs", json={"mechanism": mech, "options": options})
    assert response.status_code == 202, response.text
    assert response.headers["location"] == f"/v1/jobs/{response.json()['id']}"
    return response.json()["id"]


def wait_until(client, job_id: str, ended=ENDED, timeout: float = 120.0, poll: float = 0.1,
               until=None) -> dict:
    """Poll a job until its status is in ``ended`` (or ``until(info)`` holds); its last info."""
    deadline = time.monotonic() + timeout
    while True:
        info = client.get(f"/v1/jobs/{job_id}").json()
        if info["status"] in ended or (until is not None and until(info)):
            return info
        assert time.monotonic() < deadline, f"job still {info['status']}: {info['progress']}"
        time.sleep(poll)


@cache
def solved_records(name: str, sigma: float) -> list[dict]:
    """The in-process pipeline's boxes of a mechanism (solve only, as ``classify: false``)."""
    model = compile_mechanism(load_mechanism(mechanism(name)))
    return pipeline.solve(model, "singular", sigma=sigma, processes=1)[0]


def all_boxes(client, job_id: str, limit: int = 50, **filters) -> list[dict]:
    """Every box of a job, following the ``next`` links."""
    boxes: list[dict] = []
    url = f"/v1/jobs/{job_id}/boxes"
    params: dict | None = {"limit": limit, **filters}
    while url:
        page = client.get(url, params=params).json()
        boxes += page["boxes"]
        url, params = page["next"], None
    return boxes


def comparable(record: dict) -> str:
    """A record without its timing-dependent classification stats, as canonical JSON."""
    return json.dumps({k: v for k, v in record.items() if k != "stats"}, sort_keys=True)


def box_set(records: list[dict]) -> list[str]:
    """Records as a sorted list of canonical JSON (a multiset, so duplicates show)."""
    return sorted(comparable(r) for r in records)
