"""The server's bounds on a job's limits: a default and a maximum for max_seconds, max_boxes."""

from __future__ import annotations

from fastapi.exceptions import RequestValidationError

from jobs.config import Settings, env_name
from service.models import JobOptions

BOUNDED = ("max_seconds", "max_boxes")


def bounded(options: JobOptions, settings: Settings) -> JobOptions:
    """``options`` with every limit left out set to the server's; 422 for one above it."""
    errors = [
        {"loc": ("body", "options", name), "type": "less_than_equal", "input": value,
         "msg": f"Input should be less than or equal to {getattr(settings, name)} "
                f"(the server's {env_name(name)})"}
        for name in BOUNDED
        if (value := getattr(options, name)) is not None and value > getattr(settings, name)
    ]
    if errors:
        raise RequestValidationError(errors)
    return options.model_copy(update={name: getattr(settings, name) for name in BOUNDED
                                      if getattr(options, name) is None})
