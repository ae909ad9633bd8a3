"""Choosing a result's boxes by class and by system (``--classes``, ``--source``)."""

from __future__ import annotations

from solver.classes import TYPES, Class, as_class
from solver.io import ResultError


def parse_class(text: str) -> Class:
    """A class written ``RI,IO`` or ``(RI, IO)``, as a tuple of types (ResultError if unknown)."""
    types = [t.strip() for t in text.strip("() ").split(",") if t.strip()]
    unknown = [t for t in types if t not in TYPES]
    if not types or unknown:
        raise ResultError(f"--classes: not a class: {text!r} (types are {', '.join(TYPES)})")
    return as_class(set(types))


def select_boxes(boxes: list[dict], classes: list[Class], source: str | None) -> list[dict]:
    """The boxes of ``source`` (any if None) that may hold one of ``classes`` (any if empty)."""
    wanted = {tuple(c) for c in classes}
    return [
        box for box in boxes
        if (source is None or box["source"] == source)
        and (not wanted or wanted & {tuple(c) for c in box.get("candidates", ())})
    ]
