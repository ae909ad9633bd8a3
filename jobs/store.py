"""Access to the Redis job store: jobs, tasks, leases, box records (key names in jobs.keys)."""

from __future__ import annotations

import json
import time
from collections import Counter
from collections.abc import Iterator

from redis import ConnectionPool, Redis, WatchError
from rq import Queue
from rq.job import Job

from jobs import scripts
from jobs.config import Settings
from jobs.enqueue import enqueue_tasks
from jobs.frontier import stays_open
from jobs.histogram import observe_task
from jobs.keys import ACTIVE, JOBS, JobKeys
from jobs.schema import TERMINAL, Outcome, Task
from jobs.trace import trace_entry, trace_tasks
from jobs.versions import encoded

TRACED = ("state", "parent", "kind", "system")  # the task fields a commit reads


def kept_children(children: list[Task], status: str | None,
                  deadline: str | None) -> list[Task]:
    """The children a commit registers: none unless the job runs, none past its deadline,
    otherwise all but the paving ones the frontier policy leaves open (no budget left)."""
    if status != "running":
        return []
    left = None if deadline is None else float(deadline) - time.time()
    return [t for t in children if not stays_open(t.budget if t.kind == "solve" else None, left)]


def connect(url: str) -> Redis:
    """A Redis client that answers with str (the store's own keys hold only text)."""
    return Redis.from_url(url, decode_responses=True)


def bytes_client(redis: Redis) -> Redis:
    """A client of the same server answering with bytes, as RQ needs (its jobs are pickled)."""
    pool = redis.connection_pool
    kwargs = {**pool.connection_kwargs, "decode_responses": False}
    return Redis(connection_pool=ConnectionPool(connection_class=pool.connection_class, **kwargs))


class JobStore:
    """Jobs and their tasks and boxes in Redis; every state change is atomic (Lua or MULTI)."""

    def __init__(self, redis: Redis, settings: Settings):
        self.redis = redis
        self.settings = settings
        self.queue = Queue(settings.queue, connection=bytes_client(redis))
        self._claim = redis.register_script(scripts.CLAIM)
        self._heartbeat = redis.register_script(scripts.HEARTBEAT)
        self._release = redis.register_script(scripts.RELEASE)
        self._commit = redis.register_script(scripts.COMMIT)
        self._end = redis.register_script(scripts.END)

    # jobs

    def create(self, job_id: str, fields: dict[str, str | int | float], tasks: list[Task]) -> str:
        """Register a queued job and its first tasks (at least one) and enqueue them, in one
        transaction; returns the job's status.  The job records this process's library versions
        (jobs.versions): only matching workers run its tasks."""
        keys = JobKeys(job_id)
        now = time.time()
        expire_at = int(now + self.settings.job_ttl)
        record = {
            "tasks_done": 0,
            "tasks_requeued": 0,
            "boxes_found": 0,
            "boxes_classified": 0,
            "boxes_processed": 0,
            **fields,
            "status": "queued",
            "created_at": now,
            "expire_at": expire_at,
            "pending": len(tasks),
            "tasks_total": len(tasks),
            "versions": encoded(),
        }
        with self.redis.pipeline() as pipe:
            pipe.hset(keys.job, mapping=record)
            pipe.expireat(keys.job, expire_at)
            for task in tasks:
                pipe.hset(keys.task(task.task_id), mapping=task.fields())
                pipe.expireat(keys.task(task.task_id), expire_at)
            pipe.zadd(JOBS, {job_id: expire_at})
            pipe.zadd(ACTIVE, {job_id: expire_at})
            enqueue_tasks(self.queue, self.settings, job_id, [t.task_id for t in tasks], pipe)
            pipe.execute()
        return record["status"]

    def job(self, job_id: str) -> dict[str, str] | None:
        """The job's hash, or None for an unknown (or expired) id."""
        return self.redis.hgetall(JobKeys(job_id).job) or None

    def phases(self, job_id: str) -> list[str]:
        """The phases of the job's running tasks whose lease is alive (a task of a dead worker
        drops out when its lease expires, also in a cancelled job, which the reaper skips)."""
        keys = JobKeys(job_id)
        running = self.redis.hgetall(keys.running)
        with self.redis.pipeline(transaction=False) as pipe:
            for task_id in running:
                pipe.exists(keys.lease(task_id))
            alive = pipe.execute()
        return [phase for phase, held in zip(running.values(), alive, strict=True) if held]

    def status(self, job_id: str) -> str | None:
        """The job's stored status (None for an unknown or expired id)."""
        return self.redis.hget(JobKeys(job_id).job, "status")

    def job_ids(self, limit: int | None = None) -> list[str]:
        """The newest job ids (all of them without ``limit``), after dropping the expired ones
        from the index (scored by their expiry, like RQ's registries)."""
        self.redis.zremrangebyscore(JOBS, "-inf", time.time())
        return self.redis.zrevrange(JOBS, 0, -1 if limit is None else limit - 1)

    def remove(self, job_id: str) -> None:
        """Delete an ended job's keys and its index entries."""
        prefix = JobKeys(job_id).prefix
        keys = [prefix, *self.redis.scan_iter(match=f"{prefix}:*", count=1000)]
        with self.redis.pipeline() as pipe:
            pipe.zrem(JOBS, job_id)
            pipe.zrem(ACTIVE, job_id)
            for k in range(0, len(keys), 1000):
                pipe.unlink(*keys[k:k + 1000])
            pipe.execute()

    def end(self, job_id: str, status: str, error: str = "") -> str:
        """Move a queued or running job to ``status``; returns the status it has afterwards."""
        after = self._end(keys=[JobKeys(job_id).job], args=[status, error])
        if after == status:
            self.redis.zrem(ACTIVE, job_id)
        return after

    def active_jobs(self) -> list[str]:
        """Ids of the jobs that may still have pending tasks, after dropping from the active set
        the expired ones (by score, like RQ's registries) and the ones that have ended (whose
        removal a dead process may have missed)."""
        self.redis.zremrangebyscore(ACTIVE, "-inf", time.time())
        ids = self.redis.zrange(ACTIVE, 0, -1)
        with self.redis.pipeline(transaction=False) as pipe:
            for job_id in ids:
                pipe.hget(JobKeys(job_id).job, "status")
            statuses = pipe.execute()
        ended = [job_id for job_id, status in zip(ids, statuses, strict=True)
                 if status is None or status in TERMINAL]
        if ended:
            self.redis.zrem(ACTIVE, *ended)
        return [job_id for job_id in ids if job_id not in ended]

    # tasks

    def task(self, job_id: str, task_id: str) -> dict[str, str]:
        """A task's hash (empty if it does not exist)."""
        return self.redis.hgetall(JobKeys(job_id).task(task_id))

    def claim(self, job_id: str, task_id: str, token: str, rq_job: str = "") -> str:
        """Take the lease of a task for the RQ job ``rq_job``: the job status, or ``gone`` /
        ``busy`` when it is not ours."""
        keys = JobKeys(job_id)
        return self._claim(
            keys=[keys.job, keys.task(task_id), keys.running, keys.lease(task_id)],
            args=[task_id, token, self._lease_ms(), rq_job],
        )

    def heartbeat(self, job_id: str, task_id: str, token: str, phase: str) -> bool:
        """Extend a task's lease and record its phase; False when the lease was lost."""
        keys = JobKeys(job_id)
        return bool(self._heartbeat(
            keys=[keys.running, keys.lease(task_id)],
            args=[task_id, token, self._lease_ms(), phase],
        ))

    def release(self, job_id: str, task_id: str, token: str) -> None:
        """Give a task back after its run raised, so that RQ's retry can claim it."""
        keys = JobKeys(job_id)
        self._release(keys=[keys.task(task_id), keys.running, keys.lease(task_id)],
                      args=[task_id, token])

    def commit(self, job_id: str, task_id: str, token: str, outcome: Outcome) -> bool:
        """Record a task's outcome and enqueue the children it keeps, once, if ``token`` still
        holds the task's lease; False for a repeated or stale commit (a no-op).

        Under a WATCH of the task, its lease and the job, the children are chosen here, so that
        only the registered ones get an RQ job: none unless the job is running; past the job's
        deadline none, and otherwise none that paves with no budget left. Dropping one (or an
        outcome ``cut`` short) truncates the job.
        """
        keys = JobKeys(job_id)
        members: dict[str, list[str]] = {}
        tally: Counter = Counter()
        for r in outcome.records:
            for kind, value in r.indexes:
                members.setdefault(keys.index(kind, value), []).append(r.key)
            tally.update(r.tally)
        boxes = [x for r in outcome.records for x in (r.key, r.record)]
        with self.redis.pipeline() as pipe:
            while True:
                try:
                    pipe.watch(keys.task(task_id), keys.lease(task_id), keys.job)
                    task = dict(zip(TRACED, pipe.hmget(keys.task(task_id), TRACED), strict=True))
                    if task["state"] in (None, "done") or pipe.get(keys.lease(task_id)) != token:
                        return False
                    status, deadline = pipe.hmget(keys.job, "status", "deadline")
                    kept = kept_children(outcome.children, status, deadline)
                    head = json.dumps({
                        "index": list(members.values()),
                        "ranked": [f"{r.rank} {r.key}" for r in outcome.records],
                        "tally": tally,
                        "children": [[str(x) for kv in t.fields().items() for x in kv]
                                     for t in kept],
                        "truncate": int(outcome.cut or len(kept) < len(outcome.children)),
                        "found": outcome.found,
                        "classified": outcome.classified,
                        "processed": outcome.processed,
                        "trace": trace_entry(task, outcome, kept),
                    })
                    pipe.multi()
                    self._commit(
                        keys=[keys.job, keys.task(task_id), keys.running, keys.lease(task_id),
                              keys.boxes, keys.order, keys.result_order, keys.tally, keys.trace,
                              *members, *(keys.task(t.task_id) for t in kept)],
                        args=[task_id, token, head, *boxes],
                        client=pipe,
                    )
                    enqueue_tasks(self.queue, self.settings, job_id,
                                  [t.task_id for t in kept], pipe)
                    observe_task(pipe, outcome.seconds)
                    _, _, pending = pipe.execute()[0]
                    break
                except WatchError:
                    continue
        if pending <= 0:
            self.redis.zrem(ACTIVE, job_id)
        return True

    def reap(self, job_id: str) -> list[str]:
        """Re-queue the job's running tasks whose lease expired; returns their ids."""
        keys = JobKeys(job_id)
        requeued = []
        for task_id in self.redis.hkeys(keys.running):
            with self.redis.pipeline() as pipe:
                try:
                    pipe.watch(keys.task(task_id), keys.lease(task_id))
                    if pipe.exists(keys.lease(task_id)) or (
                            pipe.hget(keys.task(task_id), "state") != "running"):
                        continue
                    pipe.multi()
                    pipe.hset(keys.task(task_id), "state", "queued")
                    pipe.hdel(keys.running, task_id)
                    pipe.hincrby(keys.job, "tasks_requeued", 1)
                    enqueue_tasks(self.queue, self.settings, job_id, [task_id], pipe)
                    pipe.execute()
                    requeued.append(task_id)
                except WatchError:
                    continue
        return requeued

    def defer(self, job_id: str, task_id: str) -> None:
        """Put a queued task back at the end of the queue, unclaimed (a new RQ job), for
        another worker to take."""
        with self.redis.pipeline() as pipe:
            enqueue_tasks(self.queue, self.settings, job_id, [task_id], pipe)
            pipe.execute()

    def in_flight(self) -> set[str]:
        """Ids of the RQ jobs workers took off the queue and have not finished: in RQ's
        intermediate list (dequeued) or its started registry (executing)."""
        with self.redis.pipeline(transaction=False) as pipe:
            pipe.lrange(self.queue.intermediate_queue_key, 0, -1)
            pipe.zrange(self.queue.started_job_registry.key, 0, -1)
            dequeued, started = pipe.execute()
        return {*dequeued, *(member.split(":", 1)[0] for member in started)}

    def rescue(self, rq_job: Job) -> bool:
        """Put an RQ job of a task back on the queue if it is still in flight but its task was
        never claimed by it (its worker died between dequeue and claim); True if it was.

        It leaves RQ's intermediate list and started registry in the same transaction, so only
        one reaper re-queues it, once, and an RQ job waiting in the queue is never touched.
        """
        job_id, task_id = rq_job.args
        keys = JobKeys(job_id)
        dequeued, started = self.queue.intermediate_queue_key, self.queue.started_job_registry.key
        with self.redis.pipeline() as pipe:
            while True:
                try:
                    pipe.watch(keys.task(task_id), dequeued, started)
                    state, claimed_by = pipe.hmget(keys.task(task_id), "state", "rq_job")
                    executions = [m for m in pipe.zrange(started, 0, -1)
                                  if m.split(":", 1)[0] == rq_job.id]
                    held = executions or pipe.lpos(dequeued, rq_job.id) is not None
                    if state != "queued" or claimed_by == rq_job.id or not held:
                        return False
                    pipe.multi()
                    pipe.lrem(dequeued, 0, rq_job.id)
                    if executions:
                        pipe.zrem(started, *executions)
                    pipe.hincrby(keys.job, "tasks_requeued", 1)
                    self.queue.enqueue_job(rq_job, pipeline=pipe)
                    pipe.execute()
                    return True
                except WatchError:
                    continue

    def _lease_ms(self) -> int:
        """The lease length in milliseconds."""
        return int(self.settings.lease_seconds * 1000)

    # boxes

    def page(self, job_id: str, index: tuple[str, str] | None, cursor: str | None,
             limit: int) -> tuple[list[tuple[str, str]], str | None]:
        """Up to ``limit`` (key, record) pairs after ``cursor`` in key order, and the next page's
        cursor."""
        keys = JobKeys(job_id)
        zkey = keys.index(*index) if index else keys.order
        start = f"({cursor}" if cursor else "-"
        box_keys = self.redis.zrangebylex(zkey, start, "+", start=0, num=limit + 1)
        more = len(box_keys) > limit
        box_keys = box_keys[:limit]
        records = self.redis.hmget(keys.boxes, box_keys) if box_keys else []
        return list(zip(box_keys, records, strict=True)), (box_keys[-1] if more else None)

    def trace(self, job_id: str) -> list[dict]:
        """The job's task runs (jobs.trace), in the order they started."""
        return trace_tasks(self.redis.hgetall(JobKeys(job_id).trace))

    def tally(self, job_id: str) -> dict[str, str]:
        """The job's summary counters (jobs.records.tally)."""
        return self.redis.hgetall(JobKeys(job_id).tally)

    def save_summary(self, job_id: str, summary: str) -> None:
        """Keep an ended job's summary (JSON) with the job."""
        self.redis.hset(JobKeys(job_id).job, "summary", summary)

    def ordered_records(self, job_id: str, batch: int = 1000) -> Iterator[str]:
        """The records of an ended job in result order (the CLI's; see JobKeys.result_order)."""
        keys = JobKeys(job_id)
        for k in range(0, self.redis.zcard(keys.result_order), batch):
            ranked = self.redis.zrange(keys.result_order, k, k + batch - 1)
            yield from self.redis.hmget(keys.boxes, [m.rsplit(" ", 1)[1] for m in ranked])
