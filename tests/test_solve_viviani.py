"""Viviani's curve: every point of its parametrisation lies in a solution box."""

from pathlib import Path

import numpy as np
import pytest

from jobs.pipeline import solve
from solver.io import boxes_containing, q_bounds
from solver.model import Model, compile_mechanism, load_mechanism

EXAMPLE = Path(__file__).parent.parent / "examples" / "viviani.json"
SIGMA = 0.05
A = 1.0


def viviani_points(model: Model, count: int) -> np.ndarray:
    """q of the points x = a(1 + cos t), y = a sin t, z = 2a sin(t/2), t in [-2 pi, 2 pi]."""
    t = np.linspace(-2 * np.pi, 2 * np.pi, count)
    xyz = {"x": A * (1 + np.cos(t)), "y": A * np.sin(t), "z": 2 * A * np.sin(t / 2)}
    return model.q_of(np.stack([xyz[v.name] for v in model.mechanism.variables], axis=-1))


@pytest.fixture(scope="module")
def viviani():
    """The curve's model and its solution boxes at SIGMA, on one process."""
    model = compile_mechanism(load_mechanism(EXAMPLE))
    records, stats = solve(model, "config", SIGMA, processes=1)
    return model, records, stats


def test_every_point_of_the_curve_lies_in_a_box(viviani):
    model, records, _ = viviani
    points = viviani_points(model, 500)
    found = boxes_containing(model, records, points, tol=1e-9)
    assert (found >= 0).all(), f"{np.sum(found < 0)} of 500 points outside every box"


def test_every_box_is_narrower_than_sigma(viviani):
    model, records, stats = viviani
    assert stats["complete"]
    widths = np.array([np.subtract(*q_bounds(model, r)[::-1]) for r in records])
    assert widths.max() < SIGMA


def test_no_box_is_far_from_the_curve(viviani):
    """Every box, grown by sigma / 2 on each side, holds a point of the curve."""
    model, records, _ = viviani
    points = viviani_points(model, 20000)
    for record in records:
        lo, hi = q_bounds(model, record)
        near = np.all((lo - SIGMA / 2 <= points) & (points <= hi + SIGMA / 2), axis=1)
        assert near.any(), f"box {record['intervals']} is far from the curve"


def test_two_processes_give_the_same_boxes(viviani):
    model, records, _ = viviani
    records_2, stats_2 = solve(model, "config", SIGMA, processes=2)
    assert stats_2["processes"] == 2
    assert records_2 == records
