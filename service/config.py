"""Service and worker settings, read from the environment."""

from __future__ import annotations

import os
from dataclasses import dataclass, fields

NAMES = {"redis_url": "REDIS_URL", "api_token": "SINGMAP_API_TOKEN"}


def env_name(field: str) -> str:
    """The environment variable of a setting: REDIS_URL, SINGMAP_API_TOKEN, else SINGMAP_<FIELD>."""
    return NAMES.get(field, f"SINGMAP_{field.upper()}")


@dataclass(frozen=True)
class Settings:
    """Everything the API and the workers read from the environment (listed in docs/service.md)."""

    redis_url: str = "redis://127.0.0.1:6379/0"
    api_token: str | None = None
    queue: str = "singmap"
    job_ttl: int = 7 * 24 * 3600
    task_seconds: float = 5.0
    lease_seconds: float = 30.0
    job_timeout: int = 3600
    task_retries: int = 2
    max_body_bytes: int = 1 << 20
    prepave_boxes: int = 16
    prepave_seconds: float = 1.0
    initial_tasks: int = 16
    fanout: int = 4
    classify_boxes: int = 256

    @classmethod
    def from_env(cls) -> Settings:
        """Settings from the environment; unset or empty variables keep their defaults."""
        values = {}
        for f in fields(cls):
            raw = os.environ.get(env_name(f.name))
            if raw:
                values[f.name] = raw if f.default is None else type(f.default)(raw)
        return cls(**values)

    def to_env(self) -> dict[str, str]:
        """The environment variables that give these settings to another process."""
        return {env_name(f.name): str(getattr(self, f.name))
                for f in fields(self) if getattr(self, f.name) is not None}
