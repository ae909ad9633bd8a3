"""Bisection by smear: the coordinate chosen, and the solutions kept when wide boxes use it."""

from __future__ import annotations

import numpy as np
import pytest
from test_model_compile import example
from test_paver_singular import TOL, singular_points

from solver.model import FORWARD, INVERSE, build_system
from solver.paver import SPLIT_WIDTH, solve_paver
from solver.smear import SHARE, largest_smear, widest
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
    """``y`` moves the equation 100 times as fast as ``x`` does at most: the smear picks it
    while it is at least SHARE as wide as ``x``, the widest coordinate otherwise."""
    system = parabola(0.8)
    box = np.stack([system.lo, system.hi])
    assert widest(box, 2) == 0 and largest_smear(system, box, 2) == 1
    narrow = parabola(0.99 * SHARE)
    assert largest_smear(narrow, np.stack([narrow.lo, narrow.hi]), 2) == 0


def smear_by_differences(system: ExpandedSystem, box: np.ndarray) -> np.ndarray:
    """Each coordinate's width times ``sum_r |d(A x - b)_r / dq_j|`` at the box's centre, the
    derivative by central differences with every definition re-evaluated."""
    n_q = system.n_q
    centre = 0.5 * (box[0] + box[1])
    smear = np.zeros(n_q)
    for j in range(n_q):
        h = 1e-6 * max(1.0, abs(centre[j]))
        ends = []
        for sign in (1.0, -1.0):
            x = centre.copy()
            x[j] += sign * h
            lift_definitions(x, system.definition_order)
            ends.append(system.A @ x)
        smear[j] = (box[1, j] - box[0, j]) * np.abs((ends[0] - ends[1]) / (2 * h)).sum()
    return smear


@pytest.mark.parametrize(("name", "spec"), [("planar_2dof", FORWARD), ("planar_2dof", INVERSE),
                                            ("3rpr", FORWARD)])
def test_the_smear_matches_finite_differences(name: str, spec) -> None:
    """On random sub-boxes of a kernel system, the coordinate chosen has the largest smear by
    finite differences among those at least SHARE as wide as the widest; on most boxes it is
    not the widest one."""
    model = example(name)
    system = build_system(model, spec)
    rng = np.random.default_rng(5)
    lo0, hi0 = system.initial_box
    n_q = system.n_q
    checked = differs = 0
    for _ in range(60):
        centre = rng.uniform(lo0[:n_q], hi0[:n_q])
        half = 0.5 * rng.uniform(0.4, 1.2, n_q)
        box = system.box_from_q(centre - half, centre + half)
        widths = box[1, :n_q] - box[0, :n_q]
        smear = np.where(widths >= SHARE * widths.max(), smear_by_differences(system, box), -1)
        first, second = np.sort(smear)[::-1][:2]
        if first - second < 1e-6 * first:
            continue  # a near tie that the differences' error may decide either way
        checked += 1
        assert largest_smear(system, box, n_q) == int(np.argmax(smear))
        differs += int(np.argmax(smear)) != widest(box, n_q)
    assert checked >= 50 and differs >= 10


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
