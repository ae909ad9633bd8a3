"""Service and worker settings, read from the environment."""

from __future__ import annotations

import os
from dataclasses import dataclass


def _env(name: str, default: str) -> str:
    """An environment variable, or ``default`` when unset or empty."""
    return os.environ.get(name) or default


@dataclass(frozen=True)
class Settings:
    """Everything the API and the workers read from the environment (names in docs/service.md)."""

    redis_url: str = "redis://127.0.0.1:6379/0"
    api_token: str | None = None
    queue: str = "singmap"
    job_ttl: int = 7 * 24 * 3600
    task_seconds: float = 20.0
    lease_seconds: float = 30.0
    job_timeout: int = 3600
    task_retries: int = 2
    max_body_bytes: int = 1 << 20
    prepave_boxes: int = 64
    initial_tasks: int = 16
    fanout: int = 4

    @classmethod
    def from_env(cls) -> Settings:
        """Settings from ``REDIS_URL``, ``SINGMAP_API_TOKEN`` and the ``SINGMAP_*`` tuning knobs."""
        d = cls()
        return cls(
            redis_url=_env("REDIS_URL", d.redis_url),
            api_token=os.environ.get("SINGMAP_API_TOKEN") or None,
            queue=_env("SINGMAP_QUEUE", d.queue),
            job_ttl=int(_env("SINGMAP_JOB_TTL", str(d.job_ttl))),
            task_seconds=float(_env("SINGMAP_TASK_SECONDS", str(d.task_seconds))),
            lease_seconds=float(_env("SINGMAP_LEASE_SECONDS", str(d.lease_seconds))),
            job_timeout=int(_env("SINGMAP_JOB_TIMEOUT", str(d.job_timeout))),
            task_retries=int(_env("SINGMAP_TASK_RETRIES", str(d.task_retries))),
            max_body_bytes=int(_env("SINGMAP_MAX_BODY_BYTES", str(d.max_body_bytes))),
            prepave_boxes=int(_env("SINGMAP_PREPAVE_BOXES", str(d.prepave_boxes))),
            initial_tasks=int(_env("SINGMAP_INITIAL_TASKS", str(d.initial_tasks))),
            fanout=int(_env("SINGMAP_FANOUT", str(d.fanout))),
        )
