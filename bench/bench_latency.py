"""POST latency of a burst of concurrent submissions, and status GET latency during it.

    python bench/bench_latency.py [examples/planar_2dof.json] [--jobs 50] [--repeat 3]
                                  [--api-workers A] [--client httpx|raw]

Starts a private stack (bench/stack.py: redis-server, ``serve --workers A`` (default A = 1), and
``worker --processes K``, default K = 0: workers run on other runners, so they take no CPU from
the API here), submits ``--jobs`` copies of the mechanism at once (one connection each) while
``--pollers`` clients (default 4) poll ``GET /v1/jobs/{id}`` of a job submitted before the
burst, back to back, until the last POST has answered. Every job is then cancelled and removed
(DELETE twice). Goals: POST p99 < 100 ms, GET p99 < 50 ms. Prints a Markdown row per
burst (with the CPU milliseconds the burst cost this client, the API's processes and Redis,
which share the machine's cores, and how many of its POSTs each API process answered, from the
request log) and the medians.

The clients are httpx's by default. Their CPU is inside every time measured, since they share
the cores with the server; ``--client raw`` sends the same requests, encoded once, over asyncio
streams (each POST on a new connection, each poller on one kept-alive connection), at a fraction
of httpx's CPU per request, which leaves more of each time to the server.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import math
import os
import re
import statistics
import tempfile
import time
from collections import Counter
from collections.abc import Awaitable, Callable
from pathlib import Path

import httpx
from stack import ROOT, SINGMAP, Stack, commit, exit_on_sigterm, group_cpu_seconds, submit

TIMEOUT = 900.0  # a POST that pre-paves in the request may take long under a burst
POSTED = re.compile(r"singmap\.api\[(\d+)\] INFO POST /v1/jobs 202 .* job=(\S+)$", re.M)


def percentile(values: list[float], q: float) -> float:
    """The nearest-rank ``q`` percentile (0 < q <= 100)."""
    ordered = sorted(values)
    return ordered[max(0, math.ceil(q / 100 * len(ordered)) - 1)]


async def post(client: httpx.AsyncClient, body: dict) -> tuple[float, int, str | None]:
    """One timed POST: seconds, status, the job id when accepted."""
    started = time.perf_counter()
    answer = await client.post("/v1/jobs", json=body)
    seconds = time.perf_counter() - started
    return seconds, answer.status_code, answer.json().get("id") if answer.is_success else None


async def poll(client: httpx.AsyncClient, job_id: str, done: asyncio.Event) -> list[float]:
    """Timed status GETs of one job, back to back, until ``done`` is set."""
    seconds = []
    while not done.is_set():
        started = time.perf_counter()
        answer = await client.get(f"/v1/jobs/{job_id}")
        seconds.append(time.perf_counter() - started)
        answer.raise_for_status()
        await asyncio.sleep(0.01)
    return seconds


Post = Callable[[], Awaitable[tuple[float, int, str | None]]]
Poll = Callable[[asyncio.Event], Awaitable[list[float]]]


async def httpx_requests(opened: contextlib.AsyncExitStack, url: str, body: dict,
                         probe_id: str, jobs: int) -> tuple[Post, Poll]:
    """The POST and the poll of httpx clients (one connection per POST), open in ``opened``."""
    limits = httpx.Limits(max_connections=jobs, max_keepalive_connections=jobs)
    posts = await opened.enter_async_context(httpx.AsyncClient(base_url=url, timeout=TIMEOUT,
                                                               limits=limits))
    gets = await opened.enter_async_context(httpx.AsyncClient(base_url=url, timeout=TIMEOUT))
    return (lambda: post(posts, body)), (lambda done: poll(gets, probe_id, done))


def encoded(method: str, path: str, host: str, body: bytes = b"") -> bytes:
    """An HTTP/1.1 request as bytes."""
    head = f"{method} {path} HTTP/1.1\r\nHost: {host}\r\n"
    if body:
        head += f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n"
    return head.encode() + b"\r\n" + body


async def answer_of(reader: asyncio.StreamReader) -> tuple[int, bytes]:
    """One HTTP/1.1 answer read off a connection: its status and its (Content-Length) body."""
    head = (await reader.readuntil(b"\r\n\r\n")).decode("latin-1").lower().split("\r\n")
    length = next(int(h.split(":", 1)[1]) for h in head if h.startswith("content-length:"))
    return int(head[0].split()[1]), await reader.readexactly(length)


def raw_requests(url: str, body: dict, probe_id: str) -> tuple[Post, Poll]:
    """The POST (a new connection each) and the poll (one kept-alive connection each) of a
    client that sends requests encoded once over asyncio streams: a client of a fraction of
    httpx's CPU per request, for the share of a burst's time that is the server's."""
    host = httpx.URL(url).netloc.decode()
    address = (httpx.URL(url).host, httpx.URL(url).port)
    submission = encoded("POST", "/v1/jobs", host, json.dumps(body).encode())
    status_read = encoded("GET", f"/v1/jobs/{probe_id}", host)

    async def send() -> tuple[float, int, str | None]:
        """One timed POST, connection included: seconds, status, the job id when accepted."""
        started = time.perf_counter()
        reader, writer = await asyncio.open_connection(*address)
        writer.write(submission)
        status, answer = await answer_of(reader)
        seconds = time.perf_counter() - started
        writer.close()
        return seconds, status, json.loads(answer)["id"] if status == 202 else None

    async def watch(done: asyncio.Event) -> list[float]:
        """Timed status GETs on one connection, back to back, until ``done`` is set."""
        reader, writer = await asyncio.open_connection(*address)
        seconds = []
        while not done.is_set():
            started = time.perf_counter()
            writer.write(status_read)
            status, _ = await answer_of(reader)
            seconds.append(time.perf_counter() - started)
            if status != 200:
                raise RuntimeError(f"GET /v1/jobs/{probe_id}: {status}")
            await asyncio.sleep(0.01)
        writer.close()
        return seconds

    return send, watch


async def burst(url: str, body: dict, jobs: int, probe_id: str, pollers: int,
                raw: bool) -> tuple[list, list[float], float]:
    """Send ``jobs`` POSTs at once while ``pollers`` clients poll ``probe_id`` (httpx, or the
    ``raw`` client); the POSTs' (seconds, status, id), the GETs' seconds, and this process's
    CPU seconds from the first request to the last answer (the clients' construction left
    out)."""
    async with contextlib.AsyncExitStack() as opened:
        send, watch = (raw_requests(url, body, probe_id) if raw else
                       await httpx_requests(opened, url, body, probe_id, jobs))
        started = time.process_time()
        done = asyncio.Event()
        polling = [asyncio.create_task(watch(done)) for _ in range(pollers)]
        answers = await asyncio.gather(*(send() for _ in range(jobs)))
        done.set()
        polled = [seconds for task in polling for seconds in await task]
        return answers, polled, time.process_time() - started


def shares(log: Path, job_ids: list[str]) -> str:
    """How many of the jobs' POSTs each API process answered, most first (``26/24``), from the
    request lines of the API's log."""
    wanted = set(job_ids)
    counts = Counter(pid for pid, job_id in POSTED.findall(log.read_text()) if job_id in wanted)
    return "/".join(str(count) for _, count in counts.most_common())


def remove(client: httpx.Client, job_ids: list[str]) -> None:
    """Cancel each job, then remove its data (an ended job's DELETE)."""
    for job_id in job_ids:
        for _ in range(2):
            client.delete(f"/v1/jobs/{job_id}")


def main() -> None:
    """Run the bursts and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mechanism", type=Path, nargs="?",
                        default=ROOT / "examples" / "planar_2dof.json")
    parser.add_argument("--sigma", type=float, default=0.3)
    parser.add_argument("--jobs", type=int, default=50)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--workers", type=int, default=0, help="worker processes")
    parser.add_argument("--api-workers", type=int, default=1, help="API processes")
    parser.add_argument("--pollers", type=int, default=4, help="clients polling the status")
    parser.add_argument("--client", choices=("httpx", "raw"), default="httpx",
                        help="httpx clients, or requests encoded once on asyncio streams")
    args = parser.parse_args()
    exit_on_sigterm()
    mechanism = json.loads(args.mechanism.read_text())
    body = {"mechanism": mechanism, "options": {"sigma": args.sigma}}
    print(f"{args.mechanism.name}, sigma {args.sigma}, {args.jobs} concurrent POSTs, commit "
          f"{commit()}, {os.cpu_count()} cores, {args.api_workers} API processes, "
          f"{args.workers} worker processes, {args.client} client, `{' '.join(SINGMAP)}`\n")
    print("| burst | POST p50 ms | POST p99 ms | POST max ms | not 202 | burst s | "
          "GETs | GET p50 ms | GET p99 ms | CPU ms client / API / Redis | POSTs per API process |")
    print("|---|---|---|---|---|---|---|---|---|---|---|", flush=True)
    rows = []
    with tempfile.TemporaryDirectory() as tmp, \
            Stack(Path(tmp), args.workers, api_workers=args.api_workers) as stack, \
            stack.client(timeout=TIMEOUT) as client:
        for run in range(1, args.repeat + 1):
            probe = submit(client, mechanism, sigma=args.sigma)
            servers = (group_cpu_seconds(stack.api.pid), group_cpu_seconds(stack.redis.pid))
            started = time.perf_counter()
            answers, gets, client_cpu = asyncio.run(burst(stack.url, body, args.jobs, probe,
                                                          args.pollers, args.client == "raw"))
            elapsed = time.perf_counter() - started
            spent = [1000 * client_cpu] + [
                1000 * (after - before) for before, after in zip(servers, (
                    group_cpu_seconds(stack.api.pid), group_cpu_seconds(stack.redis.pid)),
                    strict=True)]
            accepted = [job_id for *_, job_id in answers if job_id]
            remove(client, [probe, *accepted])
            posts = [seconds for seconds, *_ in answers]
            refused = sum(status != 202 for _, status, _ in answers)
            row = [1000 * percentile(posts, 50), 1000 * percentile(posts, 99),
                   1000 * max(posts), 1000 * percentile(gets, 50), 1000 * percentile(gets, 99)]
            rows.append(row)
            print(f"| {run} | {row[0]:.0f} | {row[1]:.0f} | {row[2]:.0f} | {refused} | "
                  f"{elapsed:.1f} | {len(gets)} | {row[3]:.1f} | {row[4]:.1f} | "
                  f"{' / '.join(f'{ms:.0f}' for ms in spent)} | "
                  f"{shares(stack.workdir / 'api.log', accepted)} |", flush=True)
    p50, p99, top, get50, get99 = (statistics.median(column) for column in zip(*rows,
                                                                                strict=True))
    print(f"| median of {len(rows)} | {p50:.0f} | {p99:.0f} | {top:.0f} | | | | {get50:.1f} | "
          f"{get99:.1f} | | |")


if __name__ == "__main__":
    main()
