"""The shared histogram of task run times in Redis (written by each commit, read by /metrics)."""

from __future__ import annotations

from redis.client import Pipeline

from jobs.keys import TASK_SECONDS

BUCKETS = (0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0, 60.0, 300.0)


def bucket(seconds: float) -> str:
    """The histogram bucket (its upper bound as text, ``+Inf`` past the last) of a duration."""
    return next((f"{le:g}" for le in BUCKETS if seconds <= le), "+Inf")


def observe_task(pipe: Pipeline, seconds: float) -> None:
    """Count a task's run time in the shared histogram, in ``pipe``'s transaction."""
    pipe.hincrby(TASK_SECONDS, bucket(seconds), 1)
    pipe.hincrbyfloat(TASK_SECONDS, "sum", seconds)
