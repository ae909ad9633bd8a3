"""Box records as stored: a deterministic key, the JSON text, the index values, the record's
place in the CLI's order and the summary counters it adds to."""

from __future__ import annotations

import hashlib
import json
import struct
from collections import Counter
from collections.abc import Iterable

import numpy as np

from jobs.schema import BoxRecord
from solver.io import record_key, summary_of_counts
from solver.model import Model

SIGN = np.uint64(1 << 63)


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


def rank(model: Model, record: dict) -> str:
    """Text whose byte order is the order of :func:`solver.io.record_key`: the source, a space,
    then each bound's float64 bits as 16 hex digits, flipped so that unsigned order is float order
    (``-0.0`` is taken as ``0.0``, as Python's comparison does)."""
    source, *bounds = record_key(model, record)
    bits = (np.array(bounds, dtype=float) + 0.0).view(np.uint64)
    flipped = np.where(bits & SIGN, ~bits, bits | SIGN)
    return f"{source} {flipped.astype('>u8').tobytes().hex()}"


def tally(record: dict) -> tuple[str, ...]:
    """The summary counters a record adds one to (read back by :func:`summary_of_tally`)."""
    if "candidates" not in record:
        return (f"source {record['source']}",)
    return (f"source {record['source']}", f"set {json.dumps(record['candidates'])}",
            *(f"confirmed {json.dumps(c)}" for c in record["confirmed"]))


def summary_of_tally(counts: dict[str, str]) -> dict:
    """solver.io.summary of the records whose :func:`tally` counters are ``counts``."""
    by_source: Counter = Counter()
    sets: Counter = Counter()
    confirmed: Counter = Counter()
    for counter, boxes in counts.items():
        kind, value = counter.split(" ", 1)
        if kind == "source":
            by_source[value] += int(boxes)
        elif kind == "set":
            sets[tuple(map(tuple, json.loads(value)))] += int(boxes)
        else:
            confirmed[tuple(json.loads(value))] += int(boxes)
    return summary_of_counts(by_source, sets, confirmed)


def stored(model: Model, record: dict) -> BoxRecord:
    """The stored form of a record of ``model``."""
    return BoxRecord(box_key(record), json.dumps(record), indexes(record), rank(model, record),
                     tally(record))
