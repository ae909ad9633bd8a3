"""Faults survived: worker SIGKILLs at random moments, a Redis SIGKILL with a restart from its
AOF, an API SIGKILL and restart, each mid-job; every job must end identical to ``classify``.

    python bench/bench_faults.py                                  # everything, the defaults
    python bench/bench_faults.py --kill examples/fourbar.json:0.1:20 --only kill
    python bench/bench_faults.py --outage examples/planar_2dof.json:0.3 --only redis api

Drives real processes only (redis-server, ``serve``, ``worker --processes K``; see
bench/stack.py for the command and ``SINGMAP_CMD``). The worker pool is the one an operator
deploys: ``worker`` restarts a process that died. Each job must end ``done`` with the boxes of
the CLI's ``classify`` (box for box, as a multiset, and the same summary) or ``failed`` with an
error, within a deadline per job (3x a clean run + 120 s): past it the job counts as stuck.
Trial ``i`` kills one of the pool's processes, chosen at random, ``delay`` seconds after the
POST's answer: uniform in [0, min(1 s, T)] for even ``i`` (the dequeue-to-claim window), in
[0, T] for odd ``i``, T the time from the POST's answer to the end of a clean run (on the same
stack, after a small warm-up job, as a running fleet is warm). Redis runs with ``appendonly
yes`` and ``--appendfsync`` (default ``everysec``, the compose file's). Prints Markdown: one
row per trial, then the summary.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import tempfile
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from stack import (
    ROOT,
    SINGMAP,
    Stack,
    commit,
    exit_on_sigterm,
    kill_group,
    reference,
    result_of,
    same_boxes,
    submit,
    wait_job,
)

WARM_UP = ROOT / "examples" / "fourbar.json"
OUTAGE_SECONDS = 5.0  # how long Redis or the API stays down
RECOVERY_LINES = {"lease": "re-queued abandoned tasks",
                  "rescue": "re-queued RQ jobs whose worker died before claiming"}


@dataclass
class Case:
    """A mechanism, a sigma and a number of trials."""

    path: Path
    sigma: float
    trials: int = 1

    @classmethod
    def parse(cls, text: str) -> Case:
        """``PATH:SIGMA[:TRIALS]``."""
        path, sigma, *trials = text.split(":")
        return cls(Path(path), float(sigma), int(trials[0]) if trials else 1)

    @property
    def label(self) -> str:
        """``name sigma S``."""
        return f"{self.path.stem} sigma {self.sigma}"


@dataclass
class Outcome:
    """How one job ended."""

    verdict: str  # identical, different, failed, stuck, other
    seconds: float
    detail: str
    recovered: str = ""


def judge(stack: Stack, job_id: str, expected: dict, deadline: float, started: float) -> Outcome:
    """Wait for a job (at most ``deadline`` s) and compare its result with the CLI's."""
    with stack.client() as client:
        info = wait_job(client, job_id, deadline)
        seconds = time.monotonic() - started
        status = info["status"]
        if status == "done":
            differs = same_boxes(result_of(client, job_id), expected)
            return Outcome("different" if differs else "identical", seconds, differs or "")
    if status == "failed":
        return Outcome("failed", seconds, info.get("error") or "no error given")
    if status == "stuck":
        progress = json.dumps(info["progress"])
        return Outcome("stuck", seconds, f"still {info['stuck_in']}: {progress}")
    return Outcome("other", seconds, f"{status}: {info.get('error')}")


def recoveries(log: Path, offset: int) -> str:
    """Which recoveries the workers logged after ``offset`` (lease expiry, pre-claim rescue)."""
    text = log.read_text(errors="replace")[offset:]
    found = [f"{name} x{text.count(line)}" for name, line in RECOVERY_LINES.items()
             if line in text]
    return ", ".join(found) or "none"


def clean_run(stack: Stack, case: Case, expected: dict) -> tuple[Outcome, float]:
    """One job with no fault, which must be identical; its outcome and the seconds from the
    POST's answer to the job's end (the window the trials' kills fall in)."""
    mechanism = json.loads(case.path.read_text())
    with stack.client() as client:
        started = time.monotonic()
        job_id = submit(client, mechanism, sigma=case.sigma)
        answered = time.monotonic()
    outcome = judge(stack, job_id, expected, 3600.0, started)
    if outcome.verdict != "identical":
        raise SystemExit(f"bench_faults: the clean run of {case.label} is {outcome.verdict}: "
                         f"{outcome.detail}")
    return outcome, outcome.seconds - (answered - started)


def warm_up(stack: Stack) -> None:
    """A small four-bar job first, so the workers and the API have imported and connected (as
    in a running fleet) before anything is timed."""
    with stack.client() as client:
        job_id = submit(client, json.loads(WARM_UP.read_text()), sigma=0.5)
        wait_job(client, job_id, 120.0)


def kill_worker(stack: Stack, case: Case, expected: dict, delay: float, deadline: float,
                rng: random.Random) -> Outcome:
    """One trial: submit, SIGKILL a random worker process ``delay`` s after the POST's answer,
    let the pool restart it, judge the job."""
    log = stack.workdir / "workers.log"
    offset = len(log.read_text(errors="replace"))
    mechanism = json.loads(case.path.read_text())
    with stack.client() as client:
        started = time.monotonic()
        job_id = submit(client, mechanism, sigma=case.sigma)
        time.sleep(delay)
        at_kill = client.get(f"/v1/jobs/{job_id}").json()["status"]
        os.kill(rng.choice(stack.worker_pids()), signal.SIGKILL)
    outcome = judge(stack, job_id, expected, deadline, started)
    outcome.recovered = f"{at_kill} at the kill; {recoveries(log, offset)}"
    stack.wait_workers()
    return outcome


def kill_trials(case: Case, workers: int, aof: str, rng: random.Random) -> list[str]:
    """``case.trials`` worker kills on one stack; the Markdown rows."""
    expected = reference(case.path, case.sigma)
    rows = []
    with tempfile.TemporaryDirectory() as tmp, Stack(Path(tmp), workers, aof) as stack:
        warm_up(stack)
        clean, window = clean_run(stack, case, expected)
        deadline = 3 * clean.seconds + 120.0
        rows.append(row(case.label, 0, "none (clean run)", clean))
        print(rows[-1], flush=True)
        for trial in range(1, case.trials + 1):
            delay = rng.uniform(0.0, min(1.0, window) if trial % 2 == 0 else window)
            outcome = kill_worker(stack, case, expected, delay, deadline, rng)
            rows.append(row(case.label, trial, f"worker SIGKILL at {delay:.2f} s", outcome))
            print(rows[-1], flush=True)
    return rows


def outage(case: Case, part: str, workers: int, aof: str, at: float) -> str:
    """Kill Redis (restarted from its AOF) or the API (restarted) ``at`` seconds into a job,
    for OUTAGE_SECONDS, touching no worker; the Markdown row."""
    expected = reference(case.path, case.sigma)
    with tempfile.TemporaryDirectory() as tmp, Stack(Path(tmp), workers, aof) as stack:
        mechanism = json.loads(case.path.read_text())
        with stack.client() as client:
            started = time.monotonic()
            job_id = submit(client, mechanism, sigma=case.sigma)
            time.sleep(at)
            before = client.get(f"/v1/jobs/{job_id}").json()
        victim, restart = {"redis": (stack.redis, stack.start_redis),
                           "api": (stack.api, stack.start_api)}[part]
        kill_group(victim)
        time.sleep(OUTAGE_SECONDS)
        restart()
        outcome = judge(stack, job_id, expected, 3600.0, started)
        outcome.recovered = (f"{before['status']}, {before['progress']['tasks_done']} tasks done "
                             f"at the kill; {recoveries(stack.workdir / 'workers.log', 0)}")
        what = {"redis": f"Redis SIGKILL at {at:.0f} s, down {OUTAGE_SECONDS:.0f} s, AOF "
                         f"({aof}) reloaded",
                "api": f"API SIGKILL at {at:.0f} s, down {OUTAGE_SECONDS:.0f} s"}[part]
        return row(case.label, 1, what, outcome)


def row(label: str, trial: int, fault: str, outcome: Outcome) -> str:
    """One Markdown row of a trial."""
    return (f"| {label} | {trial} | {fault} | {outcome.verdict} | {outcome.seconds:.1f} | "
            f"{outcome.recovered} | {outcome.detail} |")


def summary(rows: list[str]) -> list[str]:
    """Per case and fault kind: finished-and-identical, stuck, failed, other, out of N, and
    how many kills the workers had to recover from (lease expiry, pre-claim rescue)."""
    counts: dict[tuple[str, str], Counter] = {}
    for line in rows:
        label, _, fault, verdict, _, recovered = (cell.strip() for cell in
                                                  line.strip("|").split("|")[:6])
        if fault.startswith("none"):
            continue
        tally = counts.setdefault((label, fault.split(" at ")[0]), Counter())
        tally[verdict] += 1
        tally["lease"] += "lease x" in recovered
        tally["rescue"] += "rescue x" in recovered
    lines = ["| case | fault | identical / N | stuck | failed | different or other | "
             "recovered by lease / rescue |", "|---|---|---|---|---|---|---|"]
    for (label, kind), tally in counts.items():
        n = sum(tally[v] for v in ("identical", "different", "failed", "stuck", "other"))
        lines.append(f"| {label} | {kind} | {tally['identical']}/{n} | {tally['stuck']} | "
                     f"{tally['failed']} | {tally['different'] + tally['other']} | "
                     f"{tally['lease']} / {tally['rescue']} |")
    return lines


def main() -> None:
    """Run the fault trials and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kill", type=Case.parse, action="append",
                        help="PATH:SIGMA:TRIALS of worker-kill trials (repeatable; default "
                             "the four-bar at 0.1 and the paper's example at 0.3, 20 each)")
    parser.add_argument("--outage", type=Case.parse,
                        default=Case(ROOT / "examples" / "planar_2dof.json", 0.3),
                        help="PATH:SIGMA of the Redis and API kills")
    parser.add_argument("--at", type=float, default=30.0,
                        help="seconds into the job of the Redis and API kills")
    parser.add_argument("--only", nargs="+", choices=("kill", "redis", "api"),
                        default=["kill", "redis", "api"])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--appendfsync", choices=("always", "everysec"), default="everysec")
    parser.add_argument("--seed", type=int, default=15)
    args = parser.parse_args()
    kills = args.kill or [Case(ROOT / "examples" / "fourbar.json", 0.1, 20),
                          Case(ROOT / "examples" / "planar_2dof.json", 0.3, 20)]
    exit_on_sigterm()
    rng = random.Random(args.seed)
    print(f"commit {commit()}, {os.cpu_count()} cores, {args.workers} worker processes, "
          f"`{' '.join(SINGMAP)}`, Redis appendonly yes, appendfsync {args.appendfsync}, "
          f"seed {args.seed}\n")
    print("| case | trial | fault | verdict | job s | state at the kill; recovery | detail |")
    print("|---|---|---|---|---|---|---|", flush=True)
    rows: list[str] = []
    if "kill" in args.only:
        for case in kills:
            rows += kill_trials(case, args.workers, args.appendfsync, rng)
    for part in ("redis", "api"):
        if part in args.only:
            rows.append(outage(args.outage, part, args.workers, args.appendfsync, args.at))
            print(rows[-1], flush=True)
    print("\n" + "\n".join(summary(rows)))


if __name__ == "__main__":
    main()
