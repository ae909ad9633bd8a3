"""Hand-made results of the four-bar: large boxes of chosen classes, for plots and pages."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from service_support import ROOT

from solver import io
from solver.model import compile_mechanism, load_mechanism

RI_IO, RO_II, RI_RO_IIM = ("RI", "IO"), ("RO", "II"), ("RI", "RO", "IIM")


def record(t1: tuple[float, float], t3: tuple[float, float], candidates, confirmed,
           t2: tuple[float, float] = (-0.1, 0.1)) -> dict:
    """A classified box of the four-bar over the given t1, t3 ranges (t2 in ``t2``)."""
    intervals = {"t1": list(t1), "t2": list(t2), "t3": list(t3)}
    cs = {}
    for name, (lo, hi) in intervals.items():
        cs[f"cos({name})"] = sorted([float(np.cos(lo)), float(np.cos(hi))])
        cs[f"sin({name})"] = sorted([float(np.sin(lo)), float(np.sin(hi))])
    return {"source": "inverse", "intervals": intervals, "cs": cs, "xi": {}, "tests": {},
            "candidates": [list(c) for c in candidates], "confirmed": [list(c) for c in confirmed],
            "witnesses": []}


def fourbar_result_file(path: Path, boxes: list[dict]) -> Path:
    """Write a complete result of the four-bar holding ``boxes`` to ``path``."""
    model = compile_mechanism(load_mechanism(ROOT / "examples" / "fourbar.json"))
    document = io.result_document(model, boxes, {"seconds": 0.0}, {"sigma": 0.1}, True)
    io.write_document(path, document)
    return path
