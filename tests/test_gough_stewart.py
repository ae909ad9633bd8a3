"""The Gough-Stewart section (tests/data) against its geometry computed in the test: fixed
orientation values substituted into the equations, the forward cover holding the Pluecker
cubic, no box of the cover without a singularity, and the solve's emptiness proof dropping only
boxes where the Pluecker determinant keeps its sign."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hexapod_support import (
    SECTION,
    forward_singular_points,
    in_cover,
    legs,
    pluecker_det,
    position_axes,
)

from solver.classify import Classifier
from solver.io import q_bounds, records_from_boxes
from solver.model import build_system, compile_mechanism, load_mechanism
from solver.paver import solve_paver
from solver.run import SPECS

SIGMA = 0.3
GRID = [(x, y) for x in np.linspace(0.05, 0.95, 7) for y in np.linspace(-0.95, -0.05, 7)]


@pytest.fixture(scope="module")
def section():
    """The section's model, its forward system and paver, and its forward cover at SIGMA."""
    model = compile_mechanism(load_mechanism(SECTION))
    system = build_system(model, SPECS["forward"])
    paver = solve_paver(system, model)
    result = paver.run(SIGMA)
    assert result.complete
    return model, system, paver, result.solutions


def section_q(model, p: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """q of the section at position p with the given leg lengths (orientation as fixed)."""
    q = 0.5 * (model.q_lo + model.q_hi)
    q[position_axes(model)] = np.r_[p, lengths]
    return q


def test_fixed_orientation_enters_the_equations_as_numbers(section):
    model, *_ = section
    fixed = [i for i, name in enumerate(model.qnames) if name.startswith(("cos(", "sin("))]
    assert len(fixed) == 6
    polys = [*model.phi, *model.L_poly.flat]
    assert all(var not in fixed for poly in polys for m in poly.terms for var, _ in m)
    rng = np.random.default_rng(7)
    for _ in range(20):
        p, lengths = rng.uniform([0, -1, 0.1], [1, 0, 0.6]), rng.uniform(0.1, 2.6, 6)
        q = section_q(model, p, lengths)
        expected = (legs(p) ** 2).sum(axis=1) - lengths**2
        assert np.allclose([phi(q) for phi in model.phi], expected, atol=1e-5)


def test_the_forward_cover_holds_the_pluecker_cubic(section):
    model, _, _, boxes = section
    points = forward_singular_points(GRID)
    assert len(points) >= 30
    for p in points:
        assert in_cover(model, boxes, p), p


def test_every_box_of_the_cover_keeps_the_class_of_a_forward_singularity(section):
    model, system, _, boxes = section
    records = records_from_boxes(model, system, boxes)
    results = Classifier(model, SIGMA).classify_many([q_bounds(model, r) for r in records])
    # at a root of the Pluecker determinant L_I loses rank and L_O (the legs) does not
    assert all(r.candidates == [("RO", "II")] for r in results)
    assert sum(bool(r.confirmed) for r in results) >= len(results) // 3


def test_the_emptiness_proof_drops_only_boxes_where_the_determinant_keeps_its_sign(section):
    model, _, paver, _ = section
    axes = position_axes(model)[:3]
    edges = [np.linspace(0.0, 1.0, 9), np.linspace(-1.0, 0.0, 9), np.linspace(0.1, 0.6, 5)]
    proved = crossing = 0
    for i, j, k in itertools.product(range(8), range(8), range(4)):
        lo = np.array([edges[0][i], edges[1][j], edges[2][k]])
        hi = np.array([edges[0][i + 1], edges[1][j + 1], edges[2][k + 1]])
        q_lo, q_hi = model.q_lo.copy(), model.q_hi.copy()
        q_lo[axes], q_hi[axes] = lo, hi
        empty = paver.prover(q_lo, q_hi, SIGMA)
        signs = {np.sign(pluecker_det(lo + t * (hi - lo)))
                 for t in itertools.product(np.linspace(0, 1, 4), repeat=3)}
        if len(signs) > 1:
            crossing += 1
            assert not empty, (lo, hi)
        proved += empty
    assert crossing >= 20 and proved >= 100
