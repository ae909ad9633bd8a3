"""Operating the service: the worker healthcheck, /metrics, request logs, the token warning."""

from __future__ import annotations

import logging
import os
import subprocess
import sys
import time

import pytest
from service_support import mechanism, submit

from jobs.schema import Outcome
from service.access import exposure_warning


def check(env: dict[str, str]) -> subprocess.CompletedProcess:
    """Run ``python -m worker --check``."""
    return subprocess.run([sys.executable, "-m", "worker", "--check"], env=env,
                          capture_output=True, text=True, timeout=120)


def test_worker_check_needs_redis_and_a_live_worker_on_this_host(fleet, service_settings):
    env = {**os.environ, **service_settings.to_env()}
    idle = check(env)
    assert idle.returncode == 1 and "no live singmap worker" in idle.stdout
    (proc,) = fleet.start(1)
    deadline = time.monotonic() + 60
    while (healthy := check(env)).returncode != 0:
        assert time.monotonic() < deadline, healthy.stdout
        time.sleep(0.5)
    assert healthy.stdout.startswith("ok: 1 live worker")
    proc.kill()
    proc.wait()
    dead = check(env)  # its RQ registration outlives it; its process does not
    assert dead.returncode == 1 and "no live singmap worker" in dead.stdout
    cut_off = check({**env, "REDIS_URL": "redis://127.0.0.1:1/0"})
    assert cut_off.returncode == 1 and "ConnectionError" in cut_off.stdout


def metric(text: str, name: str) -> float:
    """The value of one sample in Prometheus text."""
    [line] = [line for line in text.splitlines() if line.startswith(name + " ")]
    return float(line.rsplit(" ", 1)[1])


def test_metrics_show_jobs_tasks_boxes_and_task_durations(client):
    job_id = submit(client, mechanism("arm2r"), sigma=0.5, classify=False)
    store = client.app.state.store
    assert store.claim(job_id, "inverse", "tok") == "running"
    processed = int(store.job(job_id)["boxes_processed"])
    assert store.commit(job_id, "inverse", "tok", Outcome(processed=5, seconds=0.3))
    text = client.get("/metrics").text
    assert metric(text, 'singmap_jobs{status="running"}') == 1
    assert metric(text, 'singmap_jobs{status="done"}') == 0
    assert metric(text, "singmap_tasks_queued") == store.queue.count > 0
    assert metric(text, "singmap_tasks_running") == 0
    assert metric(text, "singmap_boxes_processed") == processed + 5
    assert metric(text, 'singmap_task_seconds_bucket{le="0.25"}') == 0
    assert metric(text, 'singmap_task_seconds_bucket{le="0.5"}') == 1
    assert metric(text, "singmap_task_seconds_count") == 1
    assert metric(text, "singmap_task_seconds_sum") == pytest.approx(0.3)


def test_each_request_logs_one_line_with_its_job_id(client, caplog):
    caplog.set_level(logging.INFO, logger="singmap.api")
    job_id = submit(client, mechanism("fourbar"), sigma=0.2)
    client.get(f"/v1/jobs/{job_id}/boxes")
    client.get("/v1/jobs/nope")
    lines = [r.getMessage() for r in caplog.records if r.name == "singmap.api"]
    assert len(lines) == 3
    assert lines[0].startswith("POST /v1/jobs 202 ") and lines[0].endswith(f"job={job_id}")
    assert lines[1].startswith(f"GET /v1/jobs/{job_id}/boxes 200 ")
    assert lines[2].startswith("GET /v1/jobs/nope 404 ") and lines[2].endswith("job=nope")


@pytest.mark.parametrize(("host", "token", "warns"), [
    ("0.0.0.0", None, True), ("10.0.0.5", None, True), ("api.example", None, True),
    ("0.0.0.0", "tok", False), ("127.0.0.1", None, False), ("::1", None, False),
    ("localhost", None, False),
])
def test_listening_beyond_loopback_without_a_token_warns(service_settings, host, token, warns):
    settings = service_settings.model_copy(update={"api_token": token})
    warning = exposure_warning(host, settings)
    assert (warning is not None) == warns
    assert warning is None or ("SINGMAP_API_TOKEN" in warning and host in warning)
