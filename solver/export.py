"""Result boxes as a table, one row per box: CSV text or a NumPy ``.npz`` archive.

Columns: ``source``; ``<v>_lo`` and ``<v>_hi`` for every variable (the mechanism's variables,
angles in radians, then the cos/sin coordinates of each angle); ``candidates`` and ``confirmed``
(classes as ``RI,IO`` joined by ``;``); ``tests`` (``T1=E;T7=NE``).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import BinaryIO

import numpy as np


def variable_names(mechanism: dict) -> list[str]:
    """The bound columns' variables: the mechanism's own, then cos/sin of each angle."""
    own = [var["name"] for var in mechanism["variables"]]
    angles = [var["name"] for var in mechanism["variables"] if var["kind"] == "angle"]
    return own + [f"{f}({name})" for name in angles for f in ("cos", "sin")]


def header(mechanism: dict) -> list[str]:
    """The CSV header of a mechanism's boxes."""
    bounds = [f"{name}_{end}" for name in variable_names(mechanism) for end in ("lo", "hi")]
    return ["source", *bounds, "candidates", "confirmed", "tests"]


def classes_text(classes: Iterable[Iterable[str]]) -> str:
    """Classes as ``RI,IO;RO,II``."""
    return ";".join(",".join(c) for c in classes)


def tests_text(tests: dict[str, str]) -> str:
    """Test outcomes as ``T1=E;T7=NE``."""
    return ";".join(f"{name}={outcome}" for name, outcome in tests.items())


def row(mechanism: dict, record: dict) -> list:
    """One box as a table row (header order)."""
    ranges = {**record["intervals"], **record["cs"]}
    bounds = [bound for name in variable_names(mechanism) for bound in ranges[name]]
    return [record["source"], *bounds, classes_text(record.get("candidates", ())),
            classes_text(record.get("confirmed", ())), tests_text(record.get("tests", {}))]


def csv_lines(mechanism: dict, records: Iterable[dict]) -> Iterator[str]:
    """The CSV text of the boxes, the header first, one line per box (streamable)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    for values in (header(mechanism), *(row(mechanism, r) for r in records)):
        writer.writerow([repr(v) if isinstance(v, float) else v for v in values])
        yield buffer.getvalue()
        buffer.seek(0)
        buffer.truncate()


def write_npz(target: str | Path | BinaryIO, mechanism: dict, records: list[dict]) -> None:
    """The boxes as an ``.npz``: ``variables``, ``lo`` and ``hi`` (boxes x variables),
    ``source``, ``candidates``, ``confirmed`` and ``tests`` (text per box, as in the CSV)."""
    names = variable_names(mechanism)
    rows = [row(mechanism, r) for r in records]
    bounds = np.array([r[1:-3] for r in rows], dtype=float).reshape(len(rows), len(names), 2)
    np.savez_compressed(
        target,
        variables=np.array(names),
        lo=bounds[:, :, 0],
        hi=bounds[:, :, 1],
        **{key: np.array([r[k] for r in rows], dtype=str)
           for key, k in (("source", 0), ("candidates", -3), ("confirmed", -2), ("tests", -1))},
    )
