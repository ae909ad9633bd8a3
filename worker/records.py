"""Box records as stored: a deterministic key, the JSON text and the index values."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable

from service.store import BoxRecord


def class_key(cls: Iterable[str]) -> str:
    """A class as an index value: its types in TYPES order, comma-separated (``RI,IO``)."""
    return ",".join(cls)


def box_key(record: dict) -> str:
    """A key that depends only on the box and its system, so a re-run overwrites, never adds."""
    box = [record["source"], record["intervals"], record["cs"], record["xi"]]
    return hashlib.blake2b(json.dumps(box).encode(), digest_size=12).hexdigest()


def indexes(record: dict) -> tuple[tuple[str, str], ...]:
    """The (kind, value) pairs a record is found by: source, candidate and confirmed classes."""
    return (
        ("source", record["source"]),
        *(("candidate", class_key(c)) for c in record.get("candidates", ())),
        *(("confirmed", class_key(c)) for c in record.get("confirmed", ())),
    )


def stored(record: dict) -> BoxRecord:
    """The stored form of a record."""
    return BoxRecord(box_key(record), json.dumps(record), indexes(record))
