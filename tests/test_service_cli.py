"""The whole stack as a user runs it: ``serve`` (uvicorn), a ``run_workers`` pool, ``submit``."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time

import httpx
import pytest
from service_support import ROOT, box_set, free_port, mechanism

from jobs import pipeline
from singmap.commands import ServiceError, submit
from solver.model import compile_mechanism, load_mechanism


def start(code: str, env: dict) -> subprocess.Popen:
    """A Python subprocess running ``code``, leading its own process group."""
    return subprocess.Popen([sys.executable, "-c", code], env=env, cwd=ROOT,
                            start_new_session=True)


@pytest.fixture
def stack(service_settings, tmp_path):
    """URL of a uvicorn API with a two-process worker pool; all stopped at teardown."""
    env = {**os.environ, **service_settings.to_env(), "SINGMAP_API_TOKEN": "tok"}
    port = free_port()
    api = start(f"from singmap.commands import serve; serve('127.0.0.1', {port})", env)
    pool = start("from singmap.commands import run_workers; run_workers(2)", env)
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 30
        while True:
            try:
                if httpx.get(f"{url}/healthz").status_code == 200:
                    break
            except httpx.HTTPError:
                assert time.monotonic() < deadline and api.poll() is None
                time.sleep(0.1)
        yield url
    finally:
        pool.send_signal(signal.SIGTERM)
        api.send_signal(signal.SIGTERM)
        for proc in (pool, api):
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(timeout=5)
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)  # and any worker left in the group
            proc.wait()


def test_submit_and_wait_writes_the_cli_result(stack, tmp_path):
    path = ROOT / "examples" / "fourbar.json"
    output = tmp_path / "result.json"
    submit(path, stack, wait=True, output=output, token="tok", options={"sigma": 0.05})
    served = json.loads(output.read_text())
    model = compile_mechanism(load_mechanism(mechanism("fourbar")))
    document = pipeline.classify(model, sigma=0.05, processes=1)
    assert box_set(served["boxes"]) == box_set(document["boxes"])
    assert served["summary"] == document["summary"]


def test_submit_reports_refusals(stack, tmp_path):
    with pytest.raises(ServiceError, match="401"):
        submit(ROOT / "examples" / "fourbar.json", stack, token="wrong")
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({**mechanism("fourbar"), "equations": ["t1 = t9", "t2 = 0"]}))
    with pytest.raises(ServiceError, match=r"mechanism\.equations\.0"):
        submit(bad, stack, token="tok")
    with pytest.raises(ServiceError, match="cannot reach"):
        submit(bad, f"http://127.0.0.1:{free_port()}")


def test_submit_wait_exits_3_on_a_truncated_job(stack, tmp_path, capsys):
    output = tmp_path / "result.json"
    status = submit(ROOT / "examples" / "planar_2dof.json", stack, wait=True, output=output,
                    token="tok", options={"sigma": 0.1, "max_seconds": 1})
    served = json.loads(output.read_text())
    assert status == 3 and served["complete"] is False and served["exit_status"] == 3
    assert [w["code"] for w in served["warnings"]] == ["truncated"]
    assert "INCOMPLETE" in capsys.readouterr().err
