"""Box records as stored: a deterministic key, the JSON text and the index values."""

from __future__ import annotations

import hashlib
import json
import struct
from collections.abc import Iterable

from service.store import BoxRecord


def class_key(cls: Iterable[str]) -> str:
    """A class as an index value: its types in TYPES order, comma-separated (``RI,IO``)."""
    return ",".join(cls)


def box_key(record: dict) -> str:
    """A key that depends only on the box and its system, so a re-run overwrites, never adds.

    It hashes the system's name and the bounds' float64 bytes (every record of a system names
    the same variables in the same order), which is exact and cheaper than their JSON.
    """
    ranges = (*record["intervals"].values(), *record["cs"].values(),
              *(r for block in record["xi"].values() for r in block))
    bounds = [bound for pair in ranges for bound in pair]
    packed = record["source"].encode() + b"\0" + struct.pack(f"<{len(bounds)}d", *bounds)
    return hashlib.blake2b(packed, digest_size=12).hexdigest()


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
