"""Prometheus metrics of the service (``GET /metrics``), read from Redis at each scrape, so
they cover every worker: jobs by status, tasks queued and running, boxes processed, task
durations (recorded by each commit, jobs.store.JobStore.commit)."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator
from typing import TYPE_CHECKING

from fastapi import Depends, FastAPI, Response
from prometheus_client import CONTENT_TYPE_LATEST, CollectorRegistry, generate_latest
from prometheus_client.core import GaugeMetricFamily, HistogramMetricFamily, Metric
from prometheus_client.registry import Collector

from jobs.histogram import BUCKETS
from jobs.keys import TASK_SECONDS, JobKeys
from service.security import require_token

if TYPE_CHECKING:
    from jobs.store import JobStore

STATUSES = ("queued", "running", "done", "failed", "cancelled", "truncated")


class StoreCollector(Collector):
    """The metrics of the jobs still in Redis and of the shared task histogram."""

    def __init__(self, store: JobStore):
        self.store = store

    def collect(self) -> Iterator[Metric]:
        """Read Redis once per scrape."""
        redis = self.store.redis
        ids = self.store.job_ids()
        with redis.pipeline(transaction=False) as pipe:
            for job_id in ids:
                pipe.hmget(JobKeys(job_id).job, "status", "boxes_processed")
            rows = pipe.execute()
        running = sum(len(self.store.phases(job_id)) for job_id in self.store.active_jobs())
        by_status = Counter(status for status, _ in rows if status)
        jobs = GaugeMetricFamily("singmap_jobs", "Jobs kept in Redis, by status.",
                                 labels=["status"])
        for status in STATUSES:
            jobs.add_metric([status], by_status[status])
        yield jobs
        yield GaugeMetricFamily("singmap_tasks_queued", "Task RQ jobs waiting on the queue.",
                                value=self.store.queue.count)
        yield GaugeMetricFamily("singmap_tasks_running", "Tasks holding a lease.", value=running)
        yield GaugeMetricFamily("singmap_boxes_processed",
                                "Boxes processed by the jobs kept in Redis.",
                                value=sum(int(boxes or 0) for _, boxes in rows))
        yield self._task_seconds(redis.hgetall(TASK_SECONDS))

    @staticmethod
    def _task_seconds(counts: dict[str, str]) -> HistogramMetricFamily:
        """The task duration histogram from its stored bucket counts."""
        total, buckets = 0, []
        for le in (*(f"{b:g}" for b in BUCKETS), "+Inf"):
            total += int(counts.get(le, 0))
            buckets.append((le, total))
        return HistogramMetricFamily("singmap_task_seconds", "Run time of a committed task.",
                                     buckets=buckets, sum_value=float(counts.get("sum", 0)))


def add_metrics(app: FastAPI, store: JobStore) -> None:
    """Serve ``GET /metrics`` (Prometheus text format; the token applies as on /v1)."""
    registry = CollectorRegistry()
    registry.register(StoreCollector(store))

    @app.get("/metrics", dependencies=[Depends(require_token)], include_in_schema=False)
    def metrics() -> Response:
        """The metrics, in Prometheus' text format."""
        return Response(generate_latest(registry), media_type=CONTENT_TYPE_LATEST)
