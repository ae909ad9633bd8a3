"""What a run computes, wherever it runs (in-process pool or RQ worker): the systems of a run by
name, and solution-box records with their classification."""

from __future__ import annotations

from solver.classify import BoxClass, Classifier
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


def classify_records(classifier: Classifier, model: Model, records: list[dict]) -> list[dict]:
    """The records with the classifications of their boxes: tests, candidates, confirmed,
    witnesses (classified together, each exactly as it would be alone)."""
    results = classifier.classify_many([q_bounds(model, r) for r in records])
    return [_classified(r, c) for r, c in zip(records, results, strict=True)]


def refine_record(classifier: Classifier, model: Model, record: dict, floor: float) -> list[dict]:
    """Classified records of the box, ambiguous parts bisected down to width ``floor``."""
    leaves = classifier.refine(*q_bounds(model, record), floor)
    return [
        _classified({**record, **coordinate_ranges(model, q_lo, q_hi)}, result)
        for q_lo, q_hi, result in leaves
    ]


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
