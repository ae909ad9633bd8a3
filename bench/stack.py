"""A private singmap stack as real processes (redis-server, the API, a worker pool), driven only
through processes and HTTP, and the CLI's ``classify`` result to compare a job with.

The benchmarks import no project module: every singmap process is started with the command
line in ``SINGMAP`` (``SINGMAP_CMD`` overrides it, e.g. ``SINGMAP_CMD="python -m singmap"``).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shlex
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import httpx

SINGMAP = shlex.split(os.environ.get("SINGMAP_CMD", "")) or [sys.executable, "-m", "singmap"]
ROOT = Path(__file__).resolve().parent.parent
ENDED = ("done", "failed", "cancelled", "truncated")
START_SECONDS = 60.0
RESTART_SECONDS = 180.0  # a pool's restart pause grows to 30 s for a process that keeps dying
REFERENCES = ROOT / "bench" / ".references"  # cached CLI results (a .gitignore inside)
STARTED = "Application startup complete."  # what uvicorn logs once per API process


def free_port() -> int:
    """A TCP port that was free a moment ago."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def environment(**extra: str) -> dict[str, str]:
    """The environment of a singmap process: ours, with this checkout first on the path."""
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    return {**os.environ, "PYTHONPATH": path, **extra}


def spawn(args: list[str], env: dict[str, str], log: Path) -> subprocess.Popen:
    """A process leading its own group, run from the checkout, its output appended to ``log``."""
    with open(log, "ab") as out:
        return subprocess.Popen(args, env=env, cwd=ROOT, start_new_session=True, stdout=out,
                                stderr=subprocess.STDOUT)


def kill_group(proc: subprocess.Popen | None, signum: int = signal.SIGKILL) -> None:
    """Send ``signum`` to a process's whole group and reap the process."""
    if proc is None:
        return
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signum)
    proc.wait()


def wait_for(check: Callable[[], bool], what: str, seconds: float = START_SECONDS) -> None:
    """Poll ``check()`` until it is true; TimeoutError naming ``what`` after ``seconds``."""
    deadline = time.monotonic() + seconds
    while True:
        with contextlib.suppress(httpx.HTTPError, OSError):
            if check():
                return
        if time.monotonic() > deadline:
            raise TimeoutError(what)
        time.sleep(0.05)


def children(pid: int) -> list[int]:
    """The live child processes of ``pid`` (from /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        with contextlib.suppress(OSError):
            fields = stat.read_text().rsplit(")", 1)[1].split()
            if int(fields[1]) == pid and fields[0] != "Z":
                found.append(int(stat.parent.name))
    return sorted(found)


class Stack:
    """redis-server (AOF when ``aof`` names an fsync policy), ``serve --workers A`` and ``worker
    --processes K``, each a process group that can be killed and started again."""

    def __init__(self, workdir: Path, workers: int = 2, aof: str | None = None,
                 token: str | None = None, api_workers: int = 1):
        """Choose ports and files; nothing starts before ``start``."""
        self.workdir, self.workers, self.aof = workdir, workers, aof
        self.api_workers = api_workers
        self.redis_port, self.api_port = free_port(), free_port()
        self.url = f"http://127.0.0.1:{self.api_port}"
        extra = {"REDIS_URL": f"redis://127.0.0.1:{self.redis_port}/0"}
        if token:
            extra["SINGMAP_API_TOKEN"] = token
        self.env = environment(**extra)
        self.redis: subprocess.Popen | None = None
        self.api: subprocess.Popen | None = None
        self.pool: subprocess.Popen | None = None

    def start(self) -> Stack:
        """Start Redis, the API and the worker pool; return once the API's /healthz is ok and
        every worker process runs."""
        self.start_redis()
        self.start_api()
        self.start_pool()
        return self

    def start_redis(self) -> None:
        """Start redis-server on its port and files (reloading its AOF if there is one)."""
        persistence = (["--appendonly", "yes", "--appendfsync", self.aof] if self.aof
                       else ["--appendonly", "no"])
        self.redis = spawn(["redis-server", "--port", str(self.redis_port), "--bind",
                            "127.0.0.1", "--dir", str(self.workdir), "--save", "",
                            *persistence], self.env, self.workdir / "redis.log")
        wait_for(lambda: self.redis_ping(), "redis-server")

    def redis_ping(self) -> bool:
        """Whether Redis answers PING (a raw RESP exchange: no client library needed)."""
        with socket.create_connection(("127.0.0.1", self.redis_port), timeout=1.0) as sock:
            sock.sendall(b"PING\r\n")
            return sock.recv(64).startswith(b"+PONG")

    def start_api(self) -> None:
        """Start ``serve`` and wait until each of its API processes has started (uvicorn's
        ``Application startup complete.`` line) and /healthz answers 200."""
        log = self.workdir / "api.log"
        started = log.read_text().count(STARTED) if log.exists() else 0
        self.api = spawn([*SINGMAP, "serve", "--host", "127.0.0.1", "--port",
                          str(self.api_port), "--workers", str(self.api_workers)], self.env, log)
        wait_for(lambda: log.read_text().count(STARTED) >= started + self.api_workers,
                 "API processes")
        wait_for(lambda: httpx.get(f"{self.url}/healthz").status_code == 200, "API /healthz")

    def start_pool(self) -> None:
        """Start ``worker --processes K`` and wait until its K worker processes run (none for
        K = 0)."""
        if not self.workers:
            return
        self.pool = spawn([*SINGMAP, "worker", "--processes", str(self.workers)], self.env,
                          self.workdir / "workers.log")
        self.wait_workers()

    def worker_pids(self) -> list[int]:
        """The pool's live worker processes."""
        return children(self.pool.pid) if self.pool else []

    def wait_workers(self) -> None:
        """Wait until the pool runs its K worker processes again."""
        wait_for(lambda: len(self.worker_pids()) == self.workers, "worker processes",
                 RESTART_SECONDS)

    def client(self, token: str | None = None, timeout: float = 60.0) -> httpx.Client:
        """An HTTP client of the API."""
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        return httpx.Client(base_url=self.url, headers=headers, timeout=timeout)

    def stop(self) -> None:
        """Kill every process group of the stack."""
        for proc in (self.pool, self.api, self.redis):
            kill_group(proc)

    def __enter__(self) -> Stack:
        """The started stack."""
        return self.start()

    def __exit__(self, *exc: object) -> None:
        """Kill the stack."""
        self.stop()


@contextlib.contextmanager
def running(workdir: Path, workers: int = 2, aof: str | None = None,
            token: str | None = None) -> Iterator[Stack]:
    """A started stack, killed on exit."""
    stack = Stack(workdir, workers, aof, token)
    try:
        yield stack.start()
    finally:
        stack.stop()


def redis_command_seconds(stack: Stack) -> float:
    """Seconds Redis has spent running commands since it started (INFO commandstats)."""
    from redis import Redis

    stats = Redis(port=stack.redis_port).info("commandstats")
    return sum(entry["usec"] for entry in stats.values()) / 1e6


def group_cpu_seconds(pgid: int) -> float:
    """User + system CPU seconds of the live processes of a process group (from /proc)."""
    ticks = 0
    for stat in Path("/proc").glob("[0-9]*/stat"):
        with contextlib.suppress(OSError):
            fields = stat.read_text().rsplit(")", 1)[1].split()
            if int(fields[2]) == pgid:
                ticks += int(fields[11]) + int(fields[12])
    return ticks / os.sysconf("SC_CLK_TCK")


def exit_on_sigterm() -> None:
    """Make SIGTERM exit through ``finally`` blocks, so a stopped benchmark kills its stack."""
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))


def reference(mechanism: Path, sigma: float, processes: int = 2) -> dict:
    """The CLI's ``classify`` result.json of a mechanism at ``sigma``, cached under
    bench/.references by the file's content, sigma and the CLI command."""
    key = hashlib.sha256(mechanism.read_bytes() + f"{sigma!r} {SINGMAP!r}".encode()).hexdigest()
    cached = REFERENCES / f"{mechanism.stem}-{sigma}-{key[:12]}.json"
    if not cached.exists():
        REFERENCES.mkdir(exist_ok=True)
        (REFERENCES / ".gitignore").write_text("*\n")
        partial = cached.with_suffix(".partial")
        command = [*SINGMAP, "classify", str(mechanism.resolve()), "--sigma", str(sigma),
                   "--processes", str(processes), "-o", str(partial)]
        done = subprocess.run(command, env=environment(), cwd=ROOT, capture_output=True,
                              text=True)
        if done.returncode != 0:
            sys.exit(f"reference: {shlex.join(command)} exited {done.returncode}:\n"
                     f"{done.stderr[-2000:]}")
        partial.rename(cached)
    return json.loads(cached.read_text())


def comparable(record: dict) -> str:
    """A box record without its timing-dependent classification stats, as canonical JSON (what
    the service-against-CLI tests compare)."""
    return json.dumps({k: v for k, v in record.items() if k != "stats"}, sort_keys=True)


def same_boxes(served: dict, expected: dict) -> str | None:
    """None when two result documents hold the same boxes, box for box (as a multiset, so
    duplicates show) and the same summary; otherwise what differs."""
    mine = sorted(comparable(r) for r in served["boxes"])
    theirs = sorted(comparable(r) for r in expected["boxes"])
    if mine != theirs:
        missing = len(set(theirs) - set(mine))
        extra = len(set(mine) - set(theirs))
        return (f"{len(mine)} boxes against the CLI's {len(theirs)} ({missing} missing, "
                f"{extra} not in the CLI's)")
    if served["summary"] != expected["summary"]:
        return "same boxes, different summary"
    return None


def submit(client: httpx.Client, mechanism: dict, **options: object) -> str:
    """POST a job; its id (RuntimeError with the answer unless 202)."""
    answer = client.post("/v1/jobs", json={"mechanism": mechanism, "options": options})
    if answer.status_code != 202:
        raise RuntimeError(f"POST /v1/jobs: {answer.status_code} {answer.text[:500]}")
    return answer.json()["id"]


def wait_job(client: httpx.Client, job_id: str, seconds: float, poll: float = 0.2) -> dict:
    """Poll a job until it ends or ``seconds`` pass (an API that does not answer, being
    restarted, is retried); its last info (``status`` is ``stuck`` past the deadline)."""
    deadline = time.monotonic() + seconds
    info: dict = {"status": "unknown", "progress": {}}
    while time.monotonic() < deadline:
        with contextlib.suppress(httpx.HTTPError):
            answer = client.get(f"/v1/jobs/{job_id}")
            if answer.status_code == 200:
                info = answer.json()
                if info["status"] in ENDED:
                    return info
        time.sleep(poll)
    return {**info, "stuck_in": info["status"], "status": "stuck"}


def result_of(client: httpx.Client, job_id: str) -> dict:
    """The job's result.json document."""
    answer = client.get(f"/v1/jobs/{job_id}/result", timeout=300.0)
    answer.raise_for_status()
    return answer.json()


def commit() -> str:
    """The checkout's commit (with ``+dirty`` for uncommitted changes)."""
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                          capture_output=True, text=True).stdout.strip()
    dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "--", "singmap",
                            "jobs", "solver", "service", "worker"], capture_output=True,
                           text=True).stdout.strip()
    return head + ("+dirty" if dirty else "")
