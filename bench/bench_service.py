"""Benchmark the service: wall time with K worker processes, against the in-process CLI.

    python bench/bench_service.py examples/planar_2dof.json --sigma 0.05 --processes 1 2

Starts a private redis-server, ``singmap serve`` (uvicorn) and a pool of K workers per run,
submits the mechanism with ``submit --wait`` and times it up to the written result.json; and
times ``jobs.pipeline.classify`` with K processes on the same input, up to its written
result.json (what ``singmap classify -o`` does). With ``--repeat R`` the whole round (every K,
service and CLI) runs R times; odd rounds run the service first, even rounds the CLI first
(``--cli-first`` swaps them), so a steady drift of the host's speed favours neither. Before
each timed run a fixed pure-Python loop is timed (the probe), which shows how fast the host
was. Prints a Markdown table for docs/benchmarks.md: every run (with the CPU seconds of the
worker pool, Redis and the API, tasks run and re-queued, and boxes processed by service and
CLI, which tell extra work from a slower host), then the medians (speed-up against the first
K, overhead against the CLI).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
from stack import group_cpu_seconds

from jobs import pipeline
from jobs.config import Settings
from singmap.commands import submit
from solver.io import write_document
from solver.model import compile_mechanism, load_mechanism

START_SECONDS = 60.0
PROBE_LOOPS = 2_000_000


def free_port() -> int:
    """A TCP port that was free a moment ago."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def spawn(args: list[str], env: dict[str, str]) -> subprocess.Popen:
    """A subprocess leading its own process group (killed whole at the end)."""
    return subprocess.Popen(args, env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def wait_for(url: str) -> None:
    """Wait until ``url`` answers 200."""
    deadline = time.monotonic() + START_SECONDS
    while True:
        with contextlib.suppress(httpx.HTTPError):
            if httpx.get(url).status_code == 200:
                return
        if time.monotonic() > deadline:
            raise TimeoutError(url)
        time.sleep(0.1)


@contextlib.contextmanager
def service(processes: int, workdir: Path) -> Iterator[tuple[str, list[int]]]:
    """A private Redis, API and K-process worker pool; yields the API's URL and the process
    groups of Redis, the API and the pool."""
    redis_port, api_port = free_port(), free_port()
    env = {**os.environ, **Settings(redis_url=f"redis://127.0.0.1:{redis_port}/0").to_env()}
    procs = [spawn(["redis-server", "--port", str(redis_port), "--bind", "127.0.0.1",
                    "--save", "", "--appendonly", "no", "--dir", str(workdir)], env)]
    try:
        code = f"from singmap.commands import serve; serve('127.0.0.1', {api_port})"
        procs.append(spawn([sys.executable, "-c", code], env))
        url = f"http://127.0.0.1:{api_port}"
        wait_for(f"{url}/healthz")
        code = f"from singmap.commands import run_workers; run_workers({processes})"
        procs.append(spawn([sys.executable, "-c", code], env))
        yield url, [proc.pid for proc in procs]
    finally:
        for proc in reversed(procs):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def time_service(path: Path, sigma: float,
                 processes: int) -> tuple[float, int, dict, list[float]]:
    """Seconds from submit to a written result.json, its number of boxes, the job's progress
    counters and the CPU seconds Redis, the API and the worker pool spent on the job."""
    with tempfile.TemporaryDirectory() as tmp, service(processes, Path(tmp)) as (url, groups):
        time.sleep(2.0)  # let the workers import and connect, as a running fleet would be
        idle_cpu = [group_cpu_seconds(group) for group in groups]
        output = Path(tmp) / "result.json"
        started = time.perf_counter()
        submit(path, url, wait=True, output=output, options={"sigma": sigma})
        seconds = time.perf_counter() - started
        cpu = [group_cpu_seconds(group) - idle for group, idle in zip(groups, idle_cpu,
                                                                      strict=True)]
        document = json.loads(output.read_text())
        return seconds, len(document["boxes"]), document["stats"]["service"], cpu


def time_cli(path: Path, sigma: float, processes: int) -> tuple[float, int, dict]:
    """Seconds of ``singmap classify -o result.json`` done in-process (the pipeline, then the
    document written), its number of boxes, and its stats (the solve's and the classification's
    own seconds)."""
    started = time.perf_counter()
    model = compile_mechanism(load_mechanism(path))
    document = pipeline.classify(model, sigma=sigma, processes=processes)
    with tempfile.TemporaryDirectory() as tmp:
        write_document(Path(tmp) / "result.json", document)
    return time.perf_counter() - started, len(document["boxes"]), document["stats"]


def main() -> None:
    """Run the benchmark and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mechanism", type=Path)
    parser.add_argument("--sigma", type=float, default=0.05)
    parser.add_argument("--processes", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--cli-first", action="store_true",
                        help="start the alternation with the CLI (odd rounds CLI first)")
    args = parser.parse_args()
    if shutil.which("redis-server") is None:
        sys.exit("bench_service: redis-server is not on the PATH")
    print(f"{args.mechanism.name}, sigma {args.sigma}, {os.cpu_count()} cores\n")
    print("| worker processes | run | order | probe s (service / CLI) | service s | "
          "worker CPU s | Redis + API CPU s | "
          "tasks (re-queued) | boxes processed (service / CLI) | boxes | "
          "CLI s (solve + classify) | overhead |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    runs: dict[int, list[tuple[float, float]]] = {k: [] for k in args.processes}
    timers = {"service": time_service, "CLI": time_cli}
    for run in range(1, args.repeat + 1):
        for k in args.processes:
            cli_first = (run % 2 == 0) != args.cli_first
            order = ["CLI", "service"] if cli_first else ["service", "CLI"]
            timed = {side: (probe_seconds(), timers[side](args.mechanism, args.sigma, k))
                     for side in order}
            service_probe, (seconds, boxes, progress, (redis_cpu, api_cpu, cpu)) = timed["service"]
            cli_probe, (cli_seconds, cli_boxes, stats) = timed["CLI"]
            if boxes != cli_boxes:
                sys.exit(f"bench_service: service gave {boxes} boxes, the CLI {cli_boxes}")
            runs[k].append((seconds, cli_seconds))
            split = f"{stats['solve']['seconds']:.1f} + {stats['classify']['seconds']:.1f}"
            tasks = f"{progress['tasks_done']} ({progress['tasks_requeued']})"
            processed = f"{progress['boxes_processed']} / {stats['solve']['boxes_processed']}"
            print(f"| {k} | {run} | {', '.join(order)} | {service_probe:.2f} / {cli_probe:.2f} "
                  f"| {seconds:.1f} | {cpu:.1f} | {redis_cpu:.1f} + {api_cpu:.1f} "
                  f"| {tasks} | {processed} | {boxes} "
                  f"| {cli_seconds:.1f} ({split}) | {overhead(seconds, cli_seconds)} |",
                  flush=True)
    medians = {k: tuple(statistics.median(column) for column in zip(*pairs, strict=True))
               for k, pairs in runs.items()}
    first = medians[args.processes[0]][0]
    print(f"\nMedians of {args.repeat} run(s):\n")
    print("| worker processes | service s | speed-up | CLI s | CLI speed-up | overhead |")
    print("|---|---|---|---|---|---|")
    first_cli = medians[args.processes[0]][1]
    for k, (seconds, cli_seconds) in medians.items():
        print(f"| {k} | {seconds:.1f} | {first / seconds:.2f}x | {cli_seconds:.1f} | "
              f"{first_cli / cli_seconds:.2f}x | {overhead(seconds, cli_seconds)} |")


def probe_seconds() -> float:
    """Seconds of a fixed pure-Python loop: how fast the host runs just before a timed run."""
    started = time.perf_counter()
    total = 0
    for i in range(PROBE_LOOPS):
        total += i
    return time.perf_counter() - started


def overhead(seconds: float, cli_seconds: float) -> str:
    """The service's time over the CLI's, as a signed percentage."""
    return f"{100 * (seconds - cli_seconds) / cli_seconds:+.1f} %"


if __name__ == "__main__":
    main()
