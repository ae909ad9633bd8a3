"""Helpers of the service tests: submit, poll, compare box sets."""

from __future__ import annotations

import json
import socket
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ENDED = ("done", "failed", "cancelled", "truncated")


def free_port() -> int:
    """A TCP port that was free a moment ago."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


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
