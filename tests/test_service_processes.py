"""``singmap serve`` with two API processes (``SINGMAP_API_WORKERS=2``), as an operator runs it:
jobs end to end, /metrics, request logs and the start-up warning, whichever process answers; a
burst of connections shared by both, a killed process started again, SIGTERM, a taken port."""

from __future__ import annotations

import contextlib
import os
import re
import signal
import socket
import subprocess
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterator
from pathlib import Path

import httpx
import pytest
from service_support import ROOT, box_set, children, free_port, mechanism

from jobs import pipeline
from solver.model import compile_mechanism, load_mechanism

STARTED = "Application startup complete."  # uvicorn's line, once per API process
LINE = re.compile(r"singmap\.api\[(\d+)\] INFO (\S+) (\S+) (\d+) [\d.]+ ms client=\S+ job=(\S+)$")
RESTARTED = re.compile(r"API process \d exited with status -9, restarting in 1 s")


class Api:
    """A running ``python -m singmap serve``, its port and its log."""

    def __init__(self, proc: subprocess.Popen, port: int, log: Path):
        self.proc, self.port, self.log = proc, port, log
        self.url = f"http://127.0.0.1:{port}"

    def requests(self) -> list[tuple[str, str, str, str, str]]:
        """(pid, method, path, status, job) of every request line logged so far."""
        return [m.groups() for m in map(LINE.search, self.log.read_text().splitlines()) if m]

    def fresh(self) -> httpx.Client:
        """A client that opens a new connection for every request (so the kernel hands each one
        to either API process)."""
        return httpx.Client(base_url=self.url, timeout=30.0,
                            limits=httpx.Limits(max_keepalive_connections=0))


def stop(proc: subprocess.Popen) -> None:
    """SIGTERM a process group's leader, then SIGKILL whatever is left of the group."""
    proc.send_signal(signal.SIGTERM)
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout=10)
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()


@pytest.fixture
def env(service_settings) -> dict[str, str]:
    """The environment of the service's processes: two API processes, no token."""
    settings = {**service_settings.to_env(), "SINGMAP_API_WORKERS": "2"}
    return {**{k: v for k, v in os.environ.items() if k != "SINGMAP_API_TOKEN"}, **settings}


@pytest.fixture
def api(env, tmp_path) -> Iterator[Api]:
    """``serve --host 0.0.0.0`` (the compose file's; requests go to 127.0.0.1) once both of its
    API processes have started; stopped at teardown."""
    port, log = free_port(), tmp_path / "api.log"
    with open(log, "wb") as out:
        proc = subprocess.Popen([sys.executable, "-m", "singmap", "serve", "--host", "0.0.0.0",
                                 "--port", str(port)], env=env, cwd=ROOT, stdout=out,
                                stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while log.read_text().count(STARTED) < 2:
            assert time.monotonic() < deadline and proc.poll() is None, log.read_text()
            time.sleep(0.1)
        yield Api(proc, port, log)
    finally:
        stop(proc)


def from_both(api: Api, path: str, send: Callable[[], object], most: int = 40) -> list:
    """Call ``send`` (a request of ``path`` on a new connection) until both API processes have
    logged one (``most`` calls at most); what it returned."""
    answers = []
    while len({pid for pid, _, p, _, _ in api.requests() if p == path}) < 2:
        assert len(answers) < most, f"one process answered every {path}"
        answers.append(send())
        time.sleep(0.05)
    return answers


def burst(api: Api, connections: int = 40) -> Counter:
    """Open ``connections`` connections at once, then send a /healthz on each and read every
    answer (200); how many of them each API process logged."""
    before = len(api.requests())
    opened = [socket.create_connection(("127.0.0.1", api.port)) for _ in range(connections)]
    for sock in opened:
        sock.sendall(b"GET /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
    for sock in opened:
        with sock, sock.makefile("rb") as answer:
            assert answer.readline().split()[1] == b"200"
    time.sleep(0.5)  # a line is written once its answer has been sent
    return Counter(pid for pid, _, path, _, _ in api.requests()[before:] if path == "/healthz")


def wait_for(check: Callable[[], bool], what: str, seconds: float = 60.0) -> None:
    """Poll ``check()`` until it is true; fail naming ``what`` after ``seconds``."""
    deadline = time.monotonic() + seconds
    while not check():
        assert time.monotonic() < deadline, what
        time.sleep(0.05)


def test_two_api_processes_serve_jobs_end_to_end_and_agree_on_metrics(api, env, tmp_path):
    with open(tmp_path / "workers.log", "wb") as out:
        pool = subprocess.Popen([sys.executable, "-m", "singmap", "worker", "--processes", "2"],
                                env=env, cwd=ROOT, stdout=out, stderr=subprocess.STDOUT,
                                start_new_session=True)
    try:
        with api.fresh() as http:
            body = {"mechanism": mechanism("fourbar"), "options": {"sigma": 0.05}}
            ids = from_both(api, "/v1/jobs",
                            lambda: http.post("/v1/jobs", json=body).json()["id"], most=12)
            infos = {}
            deadline = time.monotonic() + 240
            while len(infos) < len(ids):
                assert time.monotonic() < deadline, f"jobs still running: {set(ids) - set(infos)}"
                for job_id in set(ids) - set(infos):
                    info = http.get(f"/v1/jobs/{job_id}").json()
                    if info["status"] not in ("queued", "solving", "classifying"):
                        infos[job_id] = info
                time.sleep(0.2)
            results = [http.get(f"/v1/jobs/{job_id}/result").json() for job_id in ids]
            scrapes = from_both(api, "/metrics", lambda: http.get("/metrics").text)
    finally:
        stop(pool)
    model = compile_mechanism(load_mechanism(mechanism("fourbar")))
    document = pipeline.classify(model, sigma=0.05, processes=1)
    assert {info["status"] for info in infos.values()} == {"done"}
    for served in results:
        assert box_set(served["boxes"]) == box_set(document["boxes"])
        assert served["summary"] == document["summary"]
    assert len(set(scrapes)) == 1  # the same figures from either process
    text = scrapes[0]
    assert metric(text, 'singmap_jobs{status="done"}') == len(ids)
    assert metric(text, "singmap_tasks_queued") == metric(text, "singmap_tasks_running") == 0
    processed = sum(info["progress"]["boxes_processed"] for info in infos.values())
    assert metric(text, "singmap_boxes_processed") == processed
    done = sum(info["progress"]["tasks_done"] for info in infos.values())
    assert metric(text, "singmap_task_seconds_count") == done


def metric(text: str, name: str) -> float:
    """The value of one sample in Prometheus text."""
    [line] = [line for line in text.splitlines() if line.startswith(name + " ")]
    return float(line.rsplit(" ", 1)[1])


def test_two_api_processes_log_each_request_once_and_warn_once(api):
    with api.fresh() as http:
        job_id = http.post("/v1/jobs", json={"mechanism": mechanism("fourbar"),
                                             "options": {"sigma": 0.2}}).json()["id"]
        for _ in range(10):
            assert http.get(f"/v1/jobs/{job_id}").status_code == 200
        assert http.get("/v1/jobs/nope").status_code == 404
        from_both(api, "/healthz", lambda: http.get("/healthz"))
    time.sleep(0.5)  # a line is written once its answer has been sent
    lines = [line for line in api.requests() if line[2] != "/healthz"]
    assert Counter((method, path, status, job) for _, method, path, status, job in lines) == {
        ("POST", "/v1/jobs", "202", job_id): 1,
        ("GET", f"/v1/jobs/{job_id}", "200", job_id): 10,
        ("GET", "/v1/jobs/nope", "404", "nope"): 1,
    }
    text = api.log.read_text()
    assert "HTTP/1.1" not in text  # no second, uvicorn access line per request
    assert text.count("with no SINGMAP_API_TOKEN") == 1  # from the parent, not per process


def test_a_burst_of_connections_is_shared_by_both_api_processes(api):
    shares = burst(api)
    assert set(shares) == {str(pid) for pid in children(api.proc.pid)}, shares
    assert min(shares.values()) >= 5, shares  # one listening socket each: the kernel deals them


def test_a_killed_api_process_is_started_again_and_the_port_keeps_answering(api):
    first, second = children(api.proc.pid)
    os.kill(first, signal.SIGKILL)
    wait_for(lambda: first not in children(api.proc.pid), "the killed process reaped")
    with api.fresh() as http:
        assert {http.get("/healthz").status_code for _ in range(20)} == {200}
    wait_for(lambda: api.log.read_text().count(STARTED) == 3, "a third start")
    assert len(RESTARTED.findall(api.log.read_text())) == 1, api.log.read_text()[-3000:]
    now = children(api.proc.pid)
    assert second in now and first not in now and len(now) == 2
    assert set(burst(api)) == {str(pid) for pid in now}


def test_sigterm_stops_every_api_process_and_serve_exits_0(api):
    pids = children(api.proc.pid)
    api.proc.send_signal(signal.SIGTERM)
    assert api.proc.wait(timeout=30) == 0
    assert not [pid for pid in pids if Path(f"/proc/{pid}").exists()]
    assert api.log.read_text().count("Finished server process") == 2


def test_serve_refuses_a_port_that_is_taken_naming_it(api, env):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        # a plain socket, and the SO_REUSEPORT sockets of another serve: neither is joined
        for busy, workers in ((port, "1"), (port, "2"), (api.port, "2")):
            run = subprocess.run([sys.executable, "-m", "singmap", "serve", "--port", str(busy),
                                  "--workers", workers], env=env, cwd=ROOT, capture_output=True,
                                 text=True, timeout=60)
            assert run.returncode == 2, run.stderr
            assert run.stderr == (f"singmap: error: 127.0.0.1:{busy}: cannot listen: "
                                  "Address already in use\n")


def test_a_bad_api_workers_setting_stops_serve_at_once_naming_it(env):
    for value, rule in (("0", "greater than or equal to 1"), ("two", "valid integer")):
        run = subprocess.run([sys.executable, "-m", "singmap", "serve", "--port",
                              str(free_port())], env={**env, "SINGMAP_API_WORKERS": value},
                             cwd=ROOT, capture_output=True, text=True, timeout=60)
        assert run.returncode == 2, run.stderr
        assert run.stderr.startswith("singmap: error: environment: invalid settings: ")
        assert f"SINGMAP_API_WORKERS={value!r}" in run.stderr and rule in run.stderr
        assert "Traceback" not in run.stderr and "Uvicorn running" not in run.stderr


def test_a_bad_setting_stops_the_worker_pool_before_any_process_starts(env):
    bad = {**env, "SINGMAP_TASK_SECONDS": "five"}
    pool = subprocess.run([sys.executable, "-m", "singmap", "worker", "--processes", "2"],
                          env=bad, cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert pool.returncode == 2
    assert "SINGMAP_TASK_SECONDS='five': Input should be a valid number" in pool.stderr
    assert "restarting" not in pool.stderr and "Traceback" not in pool.stderr
    module = subprocess.run([sys.executable, "-m", "worker", "2"], env=bad, cwd=ROOT,
                            capture_output=True, text=True, timeout=60)
    assert module.returncode == 1
    assert module.stderr.strip() == ("worker: invalid settings: SINGMAP_TASK_SECONDS='five': "
                                     "Input should be a valid number, unable to parse string "
                                     "as a number")
