"""What a run computes, wherever it runs (in-process pool or RQ worker): the systems of a run by
name, and solution-box records with their classification."""

from __future__ import annotations

from collections.abc import Callable

from solver.classify import BoxClass, Classifier
from solver.deadline import DeadlineError
from solver.io import coordinate_ranges, q_bounds
from solver.model import (
    CONFIG,
    FORWARD,
    INVERSE,
    Model,
    check_spec,
    compile_mechanism,
    load_mechanism,
)

CLASSIFY_BATCH = 16  # records classified between two stop checks (without a refine floor)
SPECS = {"config": CONFIG, "forward": FORWARD, "inverse": INVERSE}
SYSTEMS = {
    "config": ("config",),
    "forward": ("forward",),
    "inverse": ("inverse",),
    "singular": ("forward", "inverse"),
}


def checked_model(mechanism: dict, system: str) -> Model:
    """The compiled model of a mechanism, checked to have the systems of ``system`` without
    building them (cheap); MechanismError naming the field otherwise."""
    model = compile_mechanism(load_mechanism(mechanism))
    for source in SYSTEMS[system]:
        check_spec(model, SPECS[source])
    return model


def classify_records(classifier: Classifier, model: Model, records: list[dict],
                     deadline: float | None = None) -> list[dict]:
    """The records with the classifications of their boxes: tests, candidates, confirmed,
    witnesses (classified together, each exactly as it would be alone); ``DeadlineError``
    once ``deadline`` (``solver.deadline``) has passed."""
    results = classifier.classify_many([q_bounds(model, r) for r in records], deadline)
    return [_classified(r, c) for r, c in zip(records, results, strict=True)]


def refine_record(classifier: Classifier, model: Model, record: dict, floor: float,
                  deadline: float | None = None) -> list[dict]:
    """Classified records of the box, ambiguous parts bisected down to width ``floor``;
    ``DeadlineError`` once ``deadline`` has passed."""
    leaves = classifier.refine(*q_bounds(model, record), floor, deadline)
    return [
        _classified({**record, **coordinate_ranges(model, q_lo, q_hi)}, result)
        for q_lo, q_hi, result in leaves
    ]


def classify_until(classifier: Classifier, model: Model, records: list[dict],
                   floor: float | None = None, deadline: float | None = None,
                   stop: Callable[[], bool] | None = None) -> tuple[list[dict], int]:
    """Records classified as by ``singmap classify [--refine-floor F]``, ``CLASSIFY_BATCH`` at
    a time (one at a time with a floor), until ``stop()`` or ``deadline``: the classified
    records and how many of ``records`` they cover (the batch the deadline stopped is not)."""
    step = CLASSIFY_BATCH if floor is None else 1
    leaves: list[dict] = []
    for k in range(0, len(records), step):
        if stop is not None and stop():
            return leaves, k
        try:
            if floor is None:
                leaves += classify_records(classifier, model, records[k:k + step], deadline)
            else:
                leaves += refine_record(classifier, model, records[k], floor, deadline)
        except DeadlineError:
            return leaves, k
    return leaves, len(records)


def _classified(record: dict, result: BoxClass) -> dict:
    """A record with a box classification added."""
    return {
        **record,
        "tests": dict(result.tests),
        "candidates": [list(c) for c in result.candidates],
        "confirmed": [list(c) for c in result.confirmed],
        "witnesses": result.witnesses,
        "stats": result.stats,
    }
