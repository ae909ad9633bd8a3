"""User errors answered as 422 in pydantic's error shape, always JSON-encodable."""

from __future__ import annotations

import math
import re
from typing import Any

from fastapi import Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel

from solver.model import MechanismError

_PART = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def field_loc(field: str) -> tuple[str | int, ...]:
    """A MechanismError field path (``variables[3].range``) as a pydantic loc tuple."""
    return tuple(int(index) if index else name for name, index in _PART.findall(field))


def mechanism_invalid(err: MechanismError) -> RequestValidationError:
    """The 422 error for a mechanism that does not load or compile, located in the body."""
    return RequestValidationError([{
        "loc": ("body", "mechanism", *field_loc(err.field)),
        "msg": err.message,
        "type": "mechanism_error",
    }])


def json_safe(value: object) -> object:
    """``value`` with every NaN or infinite float as its text (``"nan"``, ``"inf"``), which JSON
    has no number for, and every lone surrogate in a string (or key) as its escape
    (``"\\ud800"``), which UTF-8 cannot encode."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, str):
        return value.encode("utf-8", "backslashreplace").decode("utf-8")
    if isinstance(value, dict):
        return {json_safe(key): json_safe(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(item) for item in value]
    return value


async def validation_failed(_request: Request, err: RequestValidationError) -> JSONResponse:
    """The 422 answer of a request that fails validation (its echoed input may hold NaN or a
    lone surrogate)."""
    return JSONResponse({"detail": json_safe(jsonable_encoder(err.errors()))}, status_code=422)


class ErrorBody(BaseModel):
    """An error answer: a message, or (422) pydantic's list of located errors."""

    detail: str | list[dict[str, Any]]


ANSWERS = {
    401: "Missing or invalid bearer token (only when the server has SINGMAP_API_TOKEN).",
    404: "No job with this id: unknown, expired, removed, or not a job id at all.",
    409: "The job has not ended with boxes (done or truncated) yet.",
    413: "Request body larger than SINGMAP_MAX_BODY_BYTES.",
    503: "The job store (Redis) is unreachable.",
}


def answers(*codes: int) -> dict[int | str, dict[str, Any]]:
    """The OpenAPI ``responses`` of a route's error answers."""
    return {code: {"model": ErrorBody, "description": ANSWERS[code]} for code in codes}
