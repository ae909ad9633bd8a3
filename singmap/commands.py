"""What ``singmap serve``, ``singmap worker`` and ``singmap submit`` do (singmap.cli parses)."""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path
from typing import BinaryIO

import httpx

from solver.progress import Progress

POLL_SECONDS = 1.0
ENDED = ("done", "failed", "cancelled", "truncated")


class ServiceError(OSError):
    """The service could not be reached, or refused or failed a job (``filename`` is the URL)."""

    def __init__(self, url: str, message: str):
        super().__init__(None, message, url)


def serve(host: str = "127.0.0.1", port: int = 8000, workers: int | None = None) -> int:
    """Run the API until stopped, in one process or in ``workers`` (default:
    SINGMAP_API_WORKERS) each on its own socket of the port (singmap.serving); settings from the
    environment, checked first (SettingsError), then the port (ServiceError when it is taken).
    Warns once, here, when it listens beyond loopback without a token. Returns the exit
    status."""
    from jobs.config import Settings
    from service.access import configure_logging, exposure_warning, log
    from singmap.serving import listening, run_processes, run_server

    settings = Settings.from_env()
    count = workers or settings.api_workers
    try:
        sock = listening(host, port)
    except OSError as err:
        raise ServiceError(f"{host}:{port}", f"cannot listen: {err.strerror}") from None
    configure_logging()
    log.info("listening on %s:%d, %d API process%s", host, port, count, "es" * (count > 1))
    warning = exposure_warning(host, settings)
    if warning:
        log.warning(warning)
    if count == 1:
        return run_server(sock)
    sock.close()  # it only checked the port: each API process listens on its own
    return run_processes(host, port, count)


def run_workers(processes: int | None = None, redis_url: str | None = None) -> int:
    """Run ``processes`` worker processes (default: one per core) against ``redis_url``;
    SettingsError for bad settings and ServiceError if Redis cannot be reached, at once."""
    from redis import Redis
    from redis.exceptions import RedisError

    from jobs.config import Settings
    from worker.main import run_pool

    settings = Settings.from_env()  # every setting the pool's processes read, checked here
    url = redis_url or settings.redis_url
    try:
        Redis.from_url(url, socket_connect_timeout=5).ping()
    except RedisError as err:
        raise ServiceError("REDIS_URL", f"cannot reach Redis: {err}") from None
    env = dict(os.environ)
    if redis_url:
        env["REDIS_URL"] = redis_url
    return run_pool(processes or os.cpu_count() or 1, env)


def submit(path: str | Path, url: str, wait: bool = False, output: str | Path = "result.json",
           token: str | None = None, options: dict | None = None) -> int:
    """POST a mechanism file as a job; with ``wait``, poll with a progress bar, write the result
    document to ``output`` (``-``: standard output) and print what it holds. Returns the exit
    status of the result (solver.report.exit_status; 0 without ``wait``); raises ServiceError on
    refusal or failure."""
    from solver.report import exit_status, paragraph

    mechanism = json.loads(Path(path).read_text())
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    with httpx.Client(base_url=url, headers=headers, timeout=60.0) as http:
        answer = _call(http, "POST", "/v1/jobs", json={"mechanism": mechanism,
                                                       "options": options or {}})
        job_id, location = answer.json()["id"], answer.headers["location"]
        print(f"singmap: job {job_id} accepted: {url.rstrip('/')}{location}", file=sys.stderr)
        if not wait:
            return 0
        info = _poll(http, location)
        if info["status"] not in ("done", "truncated"):
            raise ServiceError(f"{url.rstrip('/')}{location}",
                               f"job {info['status']}: {info.get('error') or 'no result'}")
        with http.stream("GET", f"{location}/result") as result, _opened(output) as out:
            _check(result, f"{location}/result")
            for chunk in result.iter_bytes():
                out.write(chunk)
        print(f"singmap: job {info['status']}, wrote {output}", file=sys.stderr)
        print(paragraph(info["mechanism"], info["summary"], info["complete"], info["warnings"],
                        info["progress"]["elapsed_seconds"]), file=sys.stderr)
    return exit_status(info["complete"], info["warnings"])


def _opened(output: str | Path) -> BinaryIO:
    """The binary file to write a result to; standard output (kept open) for ``-``."""
    if str(output) == "-":
        return os.fdopen(os.dup(sys.stdout.fileno()), "wb")
    return open(output, "wb")


def _poll(http: httpx.Client, location: str) -> dict:
    """Poll a job until it ends, drawing its progress; its last status."""
    solving = Progress("job", True)
    while True:
        info = _call(http, "GET", location).json()
        p = info["progress"]
        total = p["boxes_found"] if info["status"] == "classifying" else None
        done = p["boxes_classified"] if total else p["boxes_processed"]
        solving.update(done, total, note=f"{info['status']}, {p['boxes_found']} boxes, "
                                         f"{p['tasks_running']} tasks running")
        if info["status"] in ENDED:
            solving.finish(f"{info['status']}, {p['boxes_found']} boxes")
            return info
        time.sleep(POLL_SECONDS)


def _call(http: httpx.Client, method: str, path: str, **kwargs: object) -> httpx.Response:
    """One request; ServiceError when the service is unreachable or answers an error."""
    try:
        response = http.request(method, path, **kwargs)
    except httpx.HTTPError as err:
        raise ServiceError(str(http.base_url), f"cannot reach the service: {err}") from None
    _check(response, path)
    return response


def _check(response: httpx.Response, path: str) -> None:
    """Raise ServiceError for an error answer, with the service's own message."""
    if response.is_success:
        return
    response.read()
    try:
        detail = response.json().get("detail", response.text)
    except ValueError:
        detail = response.text
    if isinstance(detail, list):
        detail = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in detail)
    raise ServiceError(f"{response.request.url}", f"HTTP {response.status_code}: {detail}")
