"""Service and worker settings, read from the environment and validated (pydantic-settings)."""

from __future__ import annotations

from pydantic import AliasChoices, Field, ValidationError
from pydantic_settings import BaseSettings, SettingsConfigDict

from jobs.frontier import DEFAULT, Policy

NAMES = {"redis_url": "REDIS_URL", "api_token": "SINGMAP_API_TOKEN"}


def env_name(field: str) -> str:
    """The environment variable of a setting: REDIS_URL, SINGMAP_API_TOKEN, else SINGMAP_<FIELD>."""
    return NAMES.get(field, f"SINGMAP_{field.upper()}")


class SettingsError(ValueError):
    """Environment variables that do not give valid settings, each named with its rule."""


def seconds(default: float, description: str) -> float:
    """A positive, finite number of seconds."""
    return Field(default, gt=0, allow_inf_nan=False, description=description)


def count(default: int, minimum: int, description: str) -> int:
    """A whole number of at least ``minimum``."""
    return Field(default, ge=minimum, description=description)


class Settings(BaseSettings):
    """Everything the API and the workers read from the environment (listed in docs/service.md).

    Constructing it reads the environment (unset or empty variables keep their defaults);
    keyword arguments override it.
    """

    model_config = SettingsConfigDict(env_prefix="SINGMAP_", env_ignore_empty=True,
                                      frozen=True, extra="ignore", populate_by_name=True)

    redis_url: str = Field("redis://127.0.0.1:6379/0", pattern=r"^(redis|rediss|unix)://",
                           validation_alias=AliasChoices("redis_url", "REDIS_URL"))
    api_token: str | None = Field(None, min_length=1,
                                  validation_alias=AliasChoices("api_token", "SINGMAP_API_TOKEN"))
    queue: str = Field("singmap", pattern=r"^[A-Za-z0-9_.-]+$")
    job_ttl: int = count(7 * 24 * 3600, 60, "Seconds a job's keys live after submission.")
    task_seconds: float = seconds(DEFAULT.slice_seconds, "Time slice of a task's paving.")
    lease_seconds: float = seconds(30.0, "A task whose worker stops beating this long is re-run.")
    job_timeout: int = count(3600, 1, "RQ job_timeout of a task.")
    task_retries: int = count(2, 0, "RQ retries of a task that raised.")
    max_body_bytes: int = count(1 << 20, 1024, "Larger request bodies get 413.")
    api_workers: int = count(1, 1, "API processes of singmap serve (uvicorn workers).")
    prepave_boxes: int = count(DEFAULT.prepave_boxes, 1,
                               "Boxes a job's first task pre-paves per system.")
    prepave_seconds: float = seconds(DEFAULT.prepave_seconds,
                                     "Seconds a job's first task pre-paves per system at most.")
    initial_tasks: int = count(DEFAULT.initial_tasks, 1,
                               "Tasks the pre-paved frontier of a system is dealt into.")
    fanout: int = count(DEFAULT.fanout, 1, "Tasks a re-queued frontier is dealt into.")
    classify_boxes: int = count(256, 1, "Solution boxes a task classifies itself.")
    max_seconds: float = seconds(3600.0, "Default and largest max_seconds of a job.")
    max_boxes: int = count(10_000_000, 1, "Default and largest max_boxes of a job.")

    @classmethod
    def from_env(cls) -> Settings:
        """Settings from the environment; SettingsError naming each bad variable and its rule."""
        try:
            return cls()
        except ValidationError as err:
            problems = [f"{env_name(str(e['loc'][0]))}={e.get('input')!r}: {e['msg']}"
                        for e in err.errors()]
            raise SettingsError("invalid settings: " + "; ".join(problems)) from None

    def policy(self) -> Policy:
        """The frontier policy of these settings (jobs.frontier)."""
        return Policy(self.prepave_boxes, self.prepave_seconds, self.initial_tasks, self.fanout,
                      self.task_seconds)

    def to_env(self) -> dict[str, str]:
        """The environment variables that give these settings to another process."""
        return {env_name(name): str(value)
                for name, value in self.model_dump().items() if value is not None}
