"""The four-bar at a fixed crank angle: boxes around both assembly modes only."""

import json
from pathlib import Path

import numpy as np
import pytest

from jobs.pipeline import solve
from solver.io import boxes_containing, q_bounds
from solver.model import Model, compile_mechanism, load_mechanism

EXAMPLE = Path(__file__).parent.parent / "examples" / "fourbar.json"
CRANK = 1.0
SIGMA = 0.05
GROUND, CRANK_LENGTH, COUPLER, ROCKER = 4.0, 2.0, 4.0, 3.0


def assembly_modes(t1: float) -> list[tuple[float, float, float]]:
    """(t1, t2, t3) of both closures at crank angle t1: C on the circles about B and D."""
    b = CRANK_LENGTH * np.array([np.cos(t1), np.sin(t1)])
    d = np.array([GROUND, 0.0])
    gap = np.linalg.norm(d - b)
    along = (COUPLER**2 - ROCKER**2 + gap**2) / (2 * gap)
    across = np.sqrt(COUPLER**2 - along**2)
    unit = (d - b) / gap
    modes = []
    for sign in (1, -1):
        c = b + along * unit + sign * across * np.array([-unit[1], unit[0]])
        t2 = np.arctan2(*(c - b)[::-1])
        t3 = np.arctan2(*(c - d)[::-1])
        modes.append((t1, t2, t3))
    return modes


def fixed_crank(crank: dict) -> Model:
    """The four-bar with its crank variable replaced by ``crank`` (a value or a narrow range)."""
    mechanism = json.loads(EXAMPLE.read_text())
    for k, variable in enumerate(mechanism["variables"]):
        if variable["name"] == "t1":
            mechanism["variables"][k] = {"name": "t1", "kind": "angle", "role": "input", **crank}
    return compile_mechanism(load_mechanism(mechanism))


@pytest.mark.parametrize(
    "crank", [{"value": CRANK}, {"range": [CRANK - 1e-3, CRANK + 1e-3]}], ids=["value", "range"]
)
def test_boxes_around_both_assembly_modes_and_nowhere_else(crank):
    model = fixed_crank(crank)
    records, stats = solve(model, "config", SIGMA, processes=1)
    assert stats["complete"] and records
    assert [v.name for v in model.mechanism.variables] == ["t1", "t2", "t3"]
    modes = model.q_of(np.array(assembly_modes(CRANK)))
    assert np.linalg.norm(modes[0] - modes[1]) > 10 * SIGMA
    found = boxes_containing(model, records, modes, tol=1e-9)
    assert (found >= 0).all(), "an assembly mode is in no box"
    for record in records:
        lo, hi = q_bounds(model, record)
        gap = np.maximum(0, np.maximum(lo - modes, modes - hi))
        assert np.min(np.linalg.norm(gap, axis=1)) < SIGMA, f"stray box {record['intervals']}"
