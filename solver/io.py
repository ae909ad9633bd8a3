"""Box records and the result document: the JSON shapes of ``solve`` and ``classify`` output."""

from __future__ import annotations

import json
import math
import sys
from collections import Counter
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

from solver import __version__
from solver.legend import legend
from solver.model import Model, arc_interval
from solver.report import exit_status, warnings_of
from solver.system import ExpandedSystem

FORMAT_VERSION = 2


def box_record(model: Model, system: ExpandedSystem, box: np.ndarray) -> dict:
    """The JSON-ready record of one solution box (``(2, n_x)``) of ``system``."""
    n_q = len(model.qnames)
    return {
        "source": system.source,
        **coordinate_ranges(model, box[0, :n_q], box[1, :n_q]),
        "xi": {name: box[:, index].T.tolist() for name, index in system.xi_index.items()},
    }


def coordinate_ranges(model: Model, q_lo: np.ndarray, q_hi: np.ndarray) -> dict:
    """``intervals`` of the user's variables (angles in radians) and ``cs`` of a q box."""
    ranges = dict(zip(model.qnames, np.stack([q_lo, q_hi], axis=1).tolist(), strict=True))
    intervals: dict[str, list[float]] = {}
    cs: dict[str, list[float]] = {}
    for var in model.mechanism.variables:
        if var.kind == "angle":
            c, s = f"cos({var.name})", f"sin({var.name})"
            cs[c], cs[s] = ranges[c], ranges[s]
            intervals[var.name] = [float(v) for v in arc_interval(*cs[c], *cs[s])]
        else:
            intervals[var.name] = ranges[var.name]
    return {"intervals": intervals, "cs": cs}


def records_from_boxes(model: Model, system: ExpandedSystem, boxes: np.ndarray) -> list[dict]:
    """Records of a stack of solution boxes (``(k, 2, n_x)``) of ``system``."""
    return [box_record(model, system, box) for box in boxes]


def q_bounds(model: Model, record: dict) -> tuple[np.ndarray, np.ndarray]:
    """The coordinate ranges ``q_lo, q_hi`` of a record, in ``Model.qnames`` order."""
    known = {**record["intervals"], **record["cs"]}
    ranges = np.array([known[name] for name in model.qnames], dtype=float)
    return ranges[:, 0].copy(), ranges[:, 1].copy()


def boxes_containing(
    model: Model, records: list[dict], points: np.ndarray, tol: float = 0.0
) -> np.ndarray:
    """Per point q (a row of ``points``): the first record whose box holds it (+- tol), or -1."""
    if not records:
        return np.full(len(points), -1)
    bounds = np.array([q_bounds(model, record) for record in records])
    lo, hi = bounds[:, 0] - tol, bounds[:, 1] + tol
    found = np.full(len(points), -1)
    for k, q in enumerate(np.asarray(points, dtype=float)):
        inside = np.flatnonzero(np.all((lo <= q) & (q <= hi), axis=1))
        found[k] = inside[0] if len(inside) else -1
    return found


def record_key(model: Model, record: dict) -> tuple:
    """Stable sort key of a record: its source, then its lower bounds (q, then xi)."""
    xi_lo = [lo for block in record["xi"].values() for lo, _ in block]
    return (record["source"], *q_bounds(model, record)[0].tolist(), *xi_lo)


def sort_records(model: Model, records: Iterable[dict]) -> list[dict]:
    """Records in the deterministic output order of :func:`record_key`."""
    return sorted(records, key=lambda record: record_key(model, record))


def summary(records: list[dict]) -> dict:
    """Boxes per source and per candidate set, and the classes confirmed anywhere."""
    classified = [record for record in records if "candidates" in record]
    return summary_of_counts(
        Counter(record["source"] for record in records),
        Counter(tuple(map(tuple, record["candidates"])) for record in classified),
        Counter(tuple(c) for record in classified for c in record["confirmed"]),
    )


def summary_of_counts(by_source: Counter, sets: Counter, confirmed: Counter) -> dict:
    """The summary of boxes counted per source, per candidate set (a tuple of class tuples)
    and per confirmed class (a tuple of types)."""
    return {
        "boxes": sum(by_source.values()),
        "by_source": dict(sorted(by_source.items())),
        "candidate_sets": [
            {"candidates": [list(c) for c in key], "boxes": count}
            for key, count in sorted(sets.items(), key=lambda item: (-item[1], item[0]))
        ],
        "confirmed": [{"class": list(c), "boxes": n} for c, n in sorted(confirmed.items())],
    }


def result_document(
    model: Model,
    records: list[dict],
    stats: dict,
    options: dict,
    complete: bool,
    configuration: bool | None = None,
    box_summary: dict | None = None,
) -> dict:
    """The ``result.json`` document (format ``FORMAT_VERSION``): what it was computed from and
    with, whether it is complete and its warnings, the summary, a legend, the boxes and stats.

    ``options`` holds ``sigma`` and the run's limits; ``configuration`` whether the mechanism has
    a configuration in its ranges (None: not checked); ``box_summary`` the summary when the
    records are streamed separately (the service).
    """
    box_summary = summary(records) if box_summary is None else box_summary
    warnings = warnings_of(box_summary, complete, configuration)
    classes = [c for s in box_summary["candidate_sets"] for c in s["candidates"]]
    return {
        "format_version": FORMAT_VERSION,
        "singmap_version": __version__,
        "complete": complete,
        "warnings": warnings,
        "exit_status": exit_status(complete, warnings),
        "mechanism": model.mechanism.model_dump(mode="json", exclude_none=True),
        "sigma": options["sigma"],
        "options": options,
        "summary": box_summary,
        "legend": legend(classes),
        "boxes": [presented(model, record) for record in records],
        "stats": stats,
    }


def user_values(model: Model, q: dict[str, float]) -> dict[str, float]:
    """A point's values in the mechanism's variables (angles in radians) from its coordinates."""
    values = {}
    for var in model.mechanism.variables:
        if var.kind == "angle":
            values[var.name] = math.atan2(q[f"sin({var.name})"], q[f"cos({var.name})"])
        else:
            values[var.name] = q[var.name]
    return values


def presented(model: Model, record: dict) -> dict:
    """A record as result.json shows it: each witness with its ``values`` in user variables."""
    if not record.get("witnesses"):
        return record
    witnesses = [{"class": w["class"], "values": user_values(model, w["q"]),
                  **{k: v for k, v in w.items() if k != "class"}} for w in record["witnesses"]]
    return {**record, "witnesses": witnesses}


def presented_text(model: Model, text: str) -> str:
    """A stored record's JSON text as result.json shows it (see :func:`presented`)."""
    if '"witnesses": []' in text or '"witnesses"' not in text:
        return text
    return json.dumps(presented(model, json.loads(text)))


def iter_document(document: dict, boxes: Iterable[str] | None = None) -> Iterator[str]:
    """The document as JSON text chunks, one box per line (for files and HTTP streaming).

    ``boxes``, if given, are the records already serialized (as the service stores them) and are
    streamed in place of ``document["boxes"]``, so no record has to be held in memory.
    """
    yield "{"
    for k, (key, value) in enumerate(document.items()):
        yield ("," if k else "") + "\n" + json.dumps(key) + ": "
        if key == "boxes" and boxes is not None:
            items: Iterable[str] = boxes
        elif isinstance(value, list):
            items = map(json.dumps, value)
        else:
            yield json.dumps(value)
            continue
        yield "["
        for j, text in enumerate(items):
            yield ("," if j else "") + "\n  " + text
        yield "\n]"
    yield "\n}\n"


def write_document(path: str | Path, document: dict) -> None:
    """Stream a document to a JSON file (``-``: to standard output)."""
    if str(path) == "-":
        sys.stdout.writelines(iter_document(document))
        sys.stdout.flush()
        return
    with open(path, "w", encoding="utf-8") as out:
        out.writelines(iter_document(document))


def read_document(path: str | Path) -> dict:
    """Read a document written by :func:`write_document`."""
    with open(path, encoding="utf-8") as source:
        return json.load(source)


class ResultError(ValueError):
    """A file that is not a result this singmap can read; ``str(err)`` is ``"<path>: <why>"``."""


def load_result(path: str | Path) -> dict:
    """A result document of the current format from a file (ResultError if it is not one)."""
    try:
        document = read_document(path)
    except json.JSONDecodeError as err:
        raise ResultError(f"{path}: not a JSON document ({err})") from None
    if not isinstance(document, dict) or not isinstance(document.get("boxes"), list):
        raise ResultError(f"{path}: not a singmap result (no 'boxes' list)")
    if document.get("format_version") != FORMAT_VERSION:
        raise ResultError(f"{path}: result format {document.get('format_version', 1)}, this "
                          f"singmap reads format {FORMAT_VERSION}: run classify or solve again")
    return document
