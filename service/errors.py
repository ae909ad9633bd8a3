"""User errors in a mechanism, answered as 422 in pydantic's error shape."""

from __future__ import annotations

import re

from fastapi.exceptions import RequestValidationError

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
