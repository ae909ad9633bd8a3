"""Fleet, simulated: replay a real job's task tree through a discrete-event model of K runners.

    python bench/fleet_sim.py simulate TRACE.json [--runners 1 2 4 8 16 32 64]
        [--overhead S] [--redis-seconds S] [--prepave S]
    python bench/fleet_sim.py fetch URL JOB_ID -o TRACE.json [--token T]
    python bench/fleet_sim.py record examples/planar_2dof.json --sigma 0.3 --workers 1 -o T.json

A trace is what ``GET /v1/jobs/{id}/trace`` answers: ``{"job", "tasks": [{"task", "parent",
"kind", "system", "seconds", "started", "children"}, ...]}`` (``record`` adds ``measured``:
the job's wall time, its worker count, the POST's seconds, Redis's command time per task).

The model is the worker code's dependency structure (worker/tasks.py, solve.py, split.py):
a task is ready when its parent has committed (the commit enqueues the children in the same
step); the tasks a parent leaves (its open frontier dealt into ``SINGMAP_FANOUT`` paving
tasks, the solution boxes beyond ``SINGMAP_CLASSIFY_BOXES`` as classify-only tasks) are
independent of each other, and no task waits for the rest of the job: classification is not
a phase after solving, each task classifies its own solution boxes. Ready tasks wait in one
FIFO queue (RQ's), in the order their parents listed them. A runner (one worker process on
its own core) holds a task for its ``seconds``, plus ``overhead`` seconds of the worker's own
per-task cost (dequeue, claim, reads, decode, the commit's round trips), then its commit
spends ``redis_seconds`` inside Redis, which serves one command at a time (commits queue
there). The POST (which held the API's pre-pave before the job layer) is a serial prefix; a trace
task of kind ``prepave`` is a root. A worker's first task of a job also compiles the job
(its context, cached per process): the trace counts that in the task's seconds, so the model
takes it out of the first task of each recorded worker and charges it to each runner's first
task (``warmup``). The tree is taken as recorded: paving
slices are time-bounded, so K changes neither the boxes nor the tasks, only who runs them.
"""

from __future__ import annotations

import argparse
import heapq
import json
import sys
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

RUNNERS = [1, 2, 4, 8, 16, 32, 64]


@dataclass
class Task:
    """One task of a trace."""

    id: str
    seconds: float
    kind: str = "solve"
    parent: str | None = None
    children: list[str] = field(default_factory=list)
    started: float = 0.0


@dataclass
class Model:
    """The per-task costs added to the trace's own seconds, and the API's serial pre-pave."""

    overhead: float = 0.0
    redis_seconds: float = 0.0
    prepave: float = 0.0
    warmup: float = 0.0  # a runner's first task of the job also builds its context (compile)


@dataclass
class Run:
    """What one simulated run gives: its wall time and when each task started and ended."""

    makespan: float
    start: dict[str, float]
    end: dict[str, float]
    redis_busy: float = 0.0


def load_trace(document: dict) -> dict[str, Task]:
    """The trace's tasks by id (children as listed by each task; a child missing from the
    trace, e.g. dropped by truncation, is left out)."""
    tasks = {t["task"]: Task(t["task"], float(t["seconds"]), t.get("kind") or "solve",
                             t.get("parent"), list(t.get("children") or []),
                             float(t.get("started") or 0.0))
             for t in document["tasks"]}
    for task in tasks.values():
        task.children = [c for c in task.children if c in tasks]
        if task.parent is not None and task.parent not in tasks:
            raise ValueError(f"task {task.id}: parent {task.parent} is not in the trace")
    return tasks


def roots(tasks: dict[str, Task]) -> list[str]:
    """Tasks without a parent, in the order they started (the order they were queued)."""
    return sorted((t.id for t in tasks.values() if t.parent is None),
                  key=lambda i: (tasks[i].started, i))


def simulate(tasks: dict[str, Task], runners: int, model: Model) -> Run:
    """Replay the tree on ``runners`` runners: list scheduling from one FIFO queue, the runner
    idle longest taking the next task (as RQ's blocking pop serves the longest waiter); a
    runner's first task costs ``warmup`` more; a task's commit then waits for Redis (one
    commit at a time, in the order they arrive)."""
    queue = deque(roots(tasks))
    idle = deque(range(runners))
    warm: set[int] = set()
    now, redis_free, redis_busy = model.prepave, 0.0, 0.0
    events: list[tuple[float, int, bool, str, int]] = []  # time, order, committed?, task, runner
    start: dict[str, float] = {}
    end: dict[str, float] = {}
    order = 0
    while queue or events:
        while idle and queue:
            task, runner = tasks[queue.popleft()], idle.popleft()
            start[task.id] = now
            cost = task.seconds + model.overhead + (0.0 if runner in warm else model.warmup)
            warm.add(runner)
            order += 1
            heapq.heappush(events, (now + cost, order, False, task.id, runner))
        if not events:
            break
        now, _, committed, task_id, runner = heapq.heappop(events)
        if not committed:
            redis_free = max(now, redis_free) + model.redis_seconds
            redis_busy += model.redis_seconds
            order += 1
            heapq.heappush(events, (redis_free, order, True, task_id, runner))
            continue
        end[task_id] = now
        idle.append(runner)
        queue.extend(tasks[task_id].children)
    if len(end) != len(tasks):
        raise ValueError("the trace's tasks do not form a tree from its roots")
    return Run(max(end.values(), default=model.prepave), start, end, redis_busy)


def per_task(task: Task, model: Model) -> float:
    """A task's time on a runner and in Redis, queueing aside."""
    return task.seconds + model.overhead + model.redis_seconds


def total_work(tasks: dict[str, Task], model: Model) -> float:
    """Runner seconds of the whole job (the pre-pave excluded)."""
    return sum(per_task(t, model) for t in tasks.values())


def critical_path(tasks: dict[str, Task], model: Model) -> tuple[float, list[str]]:
    """The longest root-to-leaf chain (with the pre-pave): its seconds and its tasks."""
    best: dict[str, tuple[float, list[str]]] = {}
    for task_id in reversed(topological(tasks)):
        task = tasks[task_id]
        tail = max((best[c] for c in task.children), key=lambda b: b[0], default=(0.0, []))
        best[task_id] = (per_task(task, model) + tail[0], [task_id, *tail[1]])
    longest = max((best[r] for r in roots(tasks)), key=lambda b: b[0], default=(0.0, []))
    return model.prepave + model.warmup + longest[0], longest[1]


def topological(tasks: dict[str, Task]) -> list[str]:
    """Task ids, every parent before its children."""
    ordered, stack = [], list(reversed(roots(tasks)))
    while stack:
        task_id = stack.pop()
        ordered.append(task_id)
        stack.extend(reversed(tasks[task_id].children))
    return ordered


def measured_overhead(tasks: dict[str, Task]) -> float | None:
    """From a 1-worker trace: the median gap between one task's end and the next task's start
    when the next was already queued (its parent had ended): the per-task cost outside
    ``seconds``. None when no such pair exists."""
    ordered = sorted(tasks.values(), key=lambda t: t.started)
    gaps = []
    for previous, task in zip(ordered, ordered[1:], strict=False):
        finished = previous.started + previous.seconds
        parent = tasks.get(task.parent) if task.parent else None
        if parent is None or parent.started + parent.seconds <= finished:
            gaps.append(max(0.0, task.started - finished))
    if not gaps:
        return None
    gaps.sort()
    mid = len(gaps) // 2
    return gaps[mid] if len(gaps) % 2 else (gaps[mid - 1] + gaps[mid]) / 2


def estimated_warmup(tasks: dict[str, Task]) -> float:
    """A worker's compile of a job (model, pavers, classifier), which the trace counts in the
    first task each worker ran: the first pre-pave's seconds less the other pre-pave's (both
    pave at most ``SINGMAP_PREPAVE_BOXES`` boxes); 0 without two pre-pave tasks."""
    prepaves = sorted((t for t in tasks.values() if t.kind == "prepave"), key=lambda t: t.started)
    if len(prepaves) < 2:
        return 0.0
    return max(0.0, prepaves[0].seconds - max(t.seconds for t in prepaves[1:]))


def strip_warmup(tasks: dict[str, Task], workers: int, warmup: float) -> None:
    """Take the warm-up out of the first ``workers`` tasks to start (the recorded run's first
    task on each worker), so that the model adds it back per runner."""
    for task in sorted(tasks.values(), key=lambda t: t.started)[:workers]:
        task.seconds = max(0.0, task.seconds - warmup)


def classification_tail(tasks: dict[str, Task], run: Run) -> float:
    """Seconds from the end of the last task that paves (kinds other than ``classify``) to the
    job's end: the time only classification runs."""
    paving = [run.end[t.id] for t in tasks.values() if t.kind != "classify"]
    return run.makespan - max(paving, default=run.makespan)


def limit(tasks: dict[str, Task], runners: int, model: Model, run: Run) -> str:
    """What bounds the run at this K: the largest of the lower bounds (work / K, critical
    path, Redis's serial time), and how far above it the simulated wall time is."""
    bounds = {"work / K": model.prepave + model.warmup + total_work(tasks, model) / runners,
              "critical path": critical_path(tasks, model)[0],
              "Redis": model.prepave + run.redis_busy}
    name, bound = max(bounds.items(), key=lambda item: item[1])
    return f"{name} ({bound:.1f} s, wall {100 * run.makespan / bound - 100:+.0f} %)"


def table(tasks: dict[str, Task], runners: list[int], model: Model) -> list[str]:
    """The Markdown prediction table."""
    first = simulate(tasks, runners[0], model).makespan
    lines = ["| runners | predicted wall s | speed-up | efficiency | classify tail s | "
             "pre-pave share | bound (how far above it) |", "|---|---|---|---|---|---|---|"]
    work = total_work(tasks, model)
    prepave = model.prepave + sum(t.seconds for t in tasks.values() if t.kind == "prepave")
    for k in runners:
        run = simulate(tasks, k, model)
        efficiency = (work + model.prepave) / (k * run.makespan)
        lines.append(f"| {k} | {run.makespan:.1f} | {first / run.makespan:.2f}x | "
                     f"{100 * efficiency:.0f} % | {classification_tail(tasks, run):.1f} | "
                     f"{100 * prepave / run.makespan:.0f} % | "
                     f"{limit(tasks, k, model, run)} |")
    return lines


def describe(tasks: dict[str, Task], model: Model) -> list[str]:
    """Lines on the tree: tasks by kind, work, the critical path and what it is made of."""
    kinds: dict[str, list[float]] = {}
    for task in tasks.values():
        kinds.setdefault(task.kind, []).append(task.seconds)
    length, chain = critical_path(tasks, model)
    along: dict[str, float] = {}
    for task_id in chain:
        along[tasks[task_id].kind] = along.get(tasks[task_id].kind, 0.0) + tasks[task_id].seconds
    parts = ", ".join(f"{kind} {seconds:.1f} s" for kind, seconds in along.items())
    by_kind = ", ".join(f"{len(s)} {kind} ({sum(s):.1f} s)" for kind, s in kinds.items())
    return [f"tasks: {len(tasks)} ({by_kind}); work {total_work(tasks, model):.1f} runner s "
            f"with overheads {model.overhead * 1000:.1f} ms + Redis "
            f"{model.redis_seconds * 1000:.2f} ms per task; pre-pave in the API "
            f"{model.prepave:.2f} s; warm-up {model.warmup:.2f} s per runner",
            f"critical path: {length:.1f} s over {len(chain)} tasks (pre-pave in the API "
            f"{model.prepave:.1f} s, {parts}, overheads "
            f"{len(chain) * (model.overhead + model.redis_seconds):.1f} s)"]


def run_simulate(args: argparse.Namespace) -> None:
    """``simulate``: print the tree's description and the prediction table, then, for this and
    every ``--against`` recorded trace, its measured wall time against the model's at its
    worker count."""
    document = json.loads(args.trace.read_text())
    tasks = load_trace(document)
    measured = document.get("measured", {})
    overhead = args.overhead
    if overhead is None:
        overhead = measured.get("overhead") or (measured_overhead(tasks)
                                                if measured.get("workers") == 1 else None) or 0.0
    redis_seconds = args.redis_seconds
    if redis_seconds is None:
        redis_seconds = measured.get("redis_seconds_per_task", 0.0)
    prepave = args.prepave if args.prepave is not None else measured.get("prepave_seconds", 0.0)
    warmup = args.warmup if args.warmup is not None else estimated_warmup(tasks)
    strip_warmup(tasks, measured.get("workers", 1), warmup)
    model = Model(overhead, redis_seconds, prepave, warmup)
    print(f"trace {args.trace} (job {document.get('job')})\n")
    print("\n".join(describe(tasks, model)) + "\n")
    print("\n".join(table(tasks, args.runners, model)))
    print()
    for source, record in [(args.trace, measured)] + [
            (path, json.loads(path.read_text()).get("measured", {})) for path in args.against]:
        if record.get("wall_seconds"):
            k, wall = record["workers"], record["wall_seconds"]
            predicted = simulate(tasks, k, model).makespan
            print(f"measured with {k} worker(s) ({source.name}): {wall:.1f} s; this tree's "
                  f"model {predicted:.1f} s ({100 * predicted / wall - 100:+.1f} %)")


def fetch(url: str, job_id: str, token: str | None = None) -> dict:
    """A job's trace from a running API."""
    import httpx

    headers = {"Authorization": f"Bearer {token}"} if token else {}
    answer = httpx.get(f"{url.rstrip('/')}/v1/jobs/{job_id}/trace", headers=headers,
                       timeout=300.0)
    answer.raise_for_status()
    return answer.json()


def run_fetch(args: argparse.Namespace) -> None:
    """``fetch``: write a job's trace to a file."""
    trace = fetch(args.url, args.job, args.token)
    args.output.write_text(json.dumps(trace, indent=1))
    print(f"fleet_sim: wrote {args.output} ({len(trace['tasks'])} tasks)", file=sys.stderr)


def run_record(args: argparse.Namespace) -> None:
    """``record``: run one job on a private stack of K workers, write its trace with the
    measured wall time, the POST's seconds and Redis's command time per task."""
    import os
    import tempfile
    import time

    from stack import Stack, group_cpu_seconds, redis_command_seconds, submit, wait_job

    mechanism = json.loads(args.mechanism.read_text())
    with tempfile.TemporaryDirectory() as tmp, Stack(Path(tmp), args.workers) as stack, \
            stack.client(timeout=600.0) as client:
        time.sleep(2.0)  # let the workers import and connect, as a running fleet would be
        idle_redis = redis_command_seconds(stack)
        idle_cpu, load = group_cpu_seconds(stack.pool.pid), os.getloadavg()[0]
        started = time.perf_counter()
        job_id = submit(client, mechanism, sigma=args.sigma)
        posted = time.perf_counter() - started
        info = wait_job(client, job_id, 7200.0)
        wall = time.perf_counter() - started
        cpu = group_cpu_seconds(stack.pool.pid) - idle_cpu
        if info["status"] != "done":
            sys.exit(f"fleet_sim: job {job_id} ended {info['status']}: {info.get('error')}")
        trace = fetch(stack.url, job_id)
        redis = redis_command_seconds(stack) - idle_redis
    trace["measured"] = {"wall_seconds": wall, "workers": args.workers, "prepave_seconds": posted,
                         "redis_seconds_per_task": redis / max(1, len(trace["tasks"])),
                         "worker_cpu_seconds": cpu, "load_average": load,
                         "mechanism": args.mechanism.name, "sigma": args.sigma}
    args.output.write_text(json.dumps(trace, indent=1))
    print(f"fleet_sim: wrote {args.output} ({len(trace['tasks'])} tasks, wall {wall:.1f} s, "
          f"worker CPU {cpu:.1f} s, load average {load:.1f} before)", file=sys.stderr)


def main() -> None:
    """Parse the command line and run one mode."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    modes = parser.add_subparsers(dest="mode", required=True)
    sim = modes.add_parser("simulate", help="predict wall time and speed-up at K runners")
    sim.add_argument("trace", type=Path)
    sim.add_argument("--runners", type=int, nargs="+", default=RUNNERS)
    sim.add_argument("--against", type=Path, nargs="*", default=[],
                     help="recorded traces whose measured wall time (at their worker count) "
                          "this trace's model should predict")
    sim.add_argument("--overhead", type=float, help="worker seconds per task outside 'seconds' "
                     "(default: measured from a 1-worker trace, else 0)")
    sim.add_argument("--redis-seconds", type=float, help="Redis seconds per task (default: "
                     "the recorded one, else 0)")
    sim.add_argument("--prepave", type=float, help="seconds before the first task is ready: "
                     "the POST, which held the API's pre-pave before the job layer (default: "
                     "the recorded POST's, else 0)")
    sim.add_argument("--warmup", type=float, help="extra seconds of a runner's first task of "
                     "the job, taken out of the recorded first task of each worker (default: "
                     "the first pre-pave's seconds less the other's)")
    get = modes.add_parser("fetch", help="write a job's trace from a running API to a file")
    get.add_argument("url")
    get.add_argument("job")
    get.add_argument("-o", "--output", type=Path, required=True)
    get.add_argument("--token")
    record = modes.add_parser("record", help="run a job on a private stack, write its trace")
    record.add_argument("mechanism", type=Path)
    record.add_argument("--sigma", type=float, default=0.3)
    record.add_argument("--workers", type=int, default=1)
    record.add_argument("-o", "--output", type=Path, required=True)
    args = parser.parse_args()
    {"simulate": run_simulate, "fetch": run_fetch, "record": run_record}[args.mode](args)


if __name__ == "__main__":
    main()
