"""Bisection by smear: the coordinate chosen, and the solutions kept when wide boxes use it."""

from __future__ import annotations

import numpy as np
import pytest
from test_model_compile import example
from test_paver_singular import TOL, singular_points

from solver.model import FORWARD, INVERSE, build_system
from solver.paver import SPLIT_WIDTH, solve_paver
from solver.smear import SHARE, largest_smear, smears, widest
from solver.system import ExpandedSystem, lift_definitions


def parabola(y_width: float) -> ExpandedSystem:
    """``x^2 + 100 y = 1`` over ``x in [0, 1]``, ``y`` of the given width around 0."""
    return ExpandedSystem(
        names=("x", "y", "x^2"), n_y=2,
        lo=np.array([0.0, -0.5 * y_width, 0.0]), hi=np.array([1.0, 0.5 * y_width, 1.0]),
        A=np.array([[0.0, 100.0, 1.0]]), b=np.array([1.0]),
        squares=np.array([[2, 0]]), products=np.zeros((0, 3), int), n_q=2,
    )


def test_the_narrower_but_more_sensitive_coordinate_is_halved() -> None:
    """``y`` moves the equation 100 times as fast as ``x`` (at most 2 on the box) does: the
    smears are ``1 * 2`` and ``0.8 * 100``, and ``y`` is halved while it is at least SHARE as
    wide as ``x``, ``x`` (the widest) otherwise."""
    system = parabola(0.8)
    box = np.stack([system.lo, system.hi])
    np.testing.assert_allclose(smears(system, box, 2), [2.0, 80.0])
    assert widest(box, 2) == 0 and largest_smear(system, box, 2) == 1
    narrow = parabola(0.99 * SHARE)
    assert largest_smear(narrow, np.stack([narrow.lo, narrow.hi]), 2) == 0


def sensitivity_at(system: ExpandedSystem, x: np.ndarray, j: int) -> float:
    """``sum_r sum_k |A_rk| |dx_k / dq_j|`` at the point ``x``, the derivatives by central
    differences with every definition re-evaluated (the other free variables held)."""
    h = 1e-6 * max(1.0, abs(x[j]))
    ends = []
    for sign in (1.0, -1.0):
        moved = x.copy()
        moved[j] += sign * h
        lift_definitions(moved, system.definition_order)
        ends.append(moved)
    derivative = np.abs((ends[0] - ends[1]) / (2 * h))
    return float(np.abs(system.A).sum(axis=0) @ derivative)


@pytest.mark.parametrize(("name", "spec"), [("planar_2dof", FORWARD), ("planar_2dof", INVERSE),
                                            ("3rpr", FORWARD)])
def test_the_smear_bounds_the_sensitivity_everywhere_in_the_box(name: str, spec) -> None:
    """On random sub-boxes of a kernel system, each coordinate's smear is at least its width
    times the sensitivity of the equations at points of the box (finite differences), and
    the coordinate it picks is often not the widest one."""
    model = example(name)
    system = build_system(model, spec)
    rng = np.random.default_rng(5)
    lo0, hi0 = system.initial_box
    n_q, n_y = system.n_q, system.n_y
    differs = 0
    for _ in range(40):
        centre = rng.uniform(lo0[:n_q], hi0[:n_q])
        half = 0.5 * rng.uniform(0.4, 1.2, n_q)
        box = system.box_from_q(centre - half, centre + half)
        smear = smears(system, box, n_q)
        widths = box[1, :n_q] - box[0, :n_q]
        for _ in range(5):
            x = np.zeros(system.n_x)
            x[:n_y] = rng.uniform(box[0, :n_y], box[1, :n_y])
            lift_definitions(x, system.definition_order)
            for j in range(n_q):
                assert widths[j] * sensitivity_at(system, x, j) <= smear[j] * (1 + 1e-6) + 1e-9
        differs += largest_smear(system, box, n_q) != widest(box, n_q)
    assert differs >= 10


@pytest.mark.parametrize("block", ["L_I", "L_O"])
def test_smear_bisection_keeps_known_singular_points(block: str) -> None:
    """A solve from a box 2.5 wide around each of four singular configurations (off-centre), in
    which the wide boxes are halved by smear, ends with every configuration in a solution box."""
    model = example("planar_2dof")
    system = build_system(model, FORWARD if block == "L_I" else INVERSE)
    paver = solve_paver(system, model)
    rng = np.random.default_rng(17)
    n_q, sigma, width = system.n_q, 0.3, 2.5
    by_smear = 0
    for x in singular_points(model, block, 4):
        offset = rng.uniform(0.0, width, n_q)
        box = system.box_from_q(x[:n_q] - offset, x[:n_q] - offset + width)
        assert float(paver.sizes(box[0], box[1])) >= SPLIT_WIDTH
        by_smear += paver.split_variable(box) != widest(box, n_q)
        result = paver.run(sigma, boxes=box[None])
        assert result.complete
        sols, y = result.solutions[:, :, : system.n_y], x[: system.n_y]
        inside = np.all((sols[:, 0] - TOL <= y) & (y <= sols[:, 1] + TOL), axis=1)
        assert inside.any(), "a singular configuration was lost"
    assert by_smear, "no box was halved other than in its widest coordinate"
