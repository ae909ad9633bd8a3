"""Paver and contractor tests on hand-built expanded systems (no model compiler involved)."""

from __future__ import annotations

import numpy as np
import pytest

from solver.contractors import Linearization, LPShrink, Propagation
from solver.paver import Limits, Paver
from solver.system import ExpandedSystem


def viviani() -> ExpandedSystem:
    """x^2+y^2+z^2 = 4, (x-1)^2+y^2 = 1 in expanded form: y = (x, y, z), aux = their squares."""
    A = np.array([[0, 0, 0, 1, 1, 1.0], [-2, 0, 0, 1, 1, 0]])
    return ExpandedSystem(
        names=("x", "y", "z", "x^2", "y^2", "z^2"), n_y=3,
        lo=np.array([-2.1] * 3 + [0.0] * 3), hi=np.array([2.1] * 3 + [4.41] * 3),
        A=A, b=np.array([4.0, 0.0]), squares=np.array([[3, 0], [4, 1], [5, 2]]),
        products=np.zeros((0, 3), dtype=int), n_q=3,
    )


def circle_line(c: float) -> ExpandedSystem:
    """x^2 + y^2 = 1 and x*y = c: four isolated points for |c| < 1/2, none for |c| > 1/2."""
    A = np.array([[0, 0, 1, 1, 0.0], [0, 0, 0, 0, 1.0]])
    return ExpandedSystem(
        names=("x", "y", "x^2", "y^2", "xy"), n_y=2,
        lo=np.array([-1.5, -1.5, 0, 0, -2.25]), hi=np.array([1.5, 1.5, 2.25, 2.25, 2.25]),
        A=A, b=np.array([1.0, c]), squares=np.array([[2, 0], [3, 1]]),
        products=np.array([[4, 0, 1]]), n_q=2,
    )


def viviani_points(n: int) -> np.ndarray:
    """Points of Viviani's curve with their squares (full x vectors)."""
    t = np.linspace(-2 * np.pi, 2 * np.pi, n)
    p = np.stack([1 + np.cos(t), np.sin(t), 2 * np.sin(t / 2)], axis=1)
    return np.concatenate([p, p**2], axis=1)


def covered(points: np.ndarray, boxes: np.ndarray, n: int) -> np.ndarray:
    """Which points lie in at least one box (first n coordinates)."""
    lo, hi = boxes[None, :, 0, :n], boxes[None, :, 1, :n]
    p = points[:, None, :n]
    return ((p >= lo) & (p <= hi)).all(axis=2).any(axis=1)


@pytest.mark.parametrize("sigma", [0.05, 0.01])
def test_viviani_every_point_covered_by_boxes_under_sigma(sigma: float) -> None:
    result = Paver(viviani()).run(sigma)
    assert result.complete
    assert covered(viviani_points(500), result.solutions, 3).all()
    widths = result.solutions[:, 1, :3] - result.solutions[:, 0, :3]
    assert widths.max() < sigma


@pytest.mark.parametrize("lp_factor", [0.0, 4.0])
def test_viviani_with_lp_on_every_box_loses_nothing(lp_factor: float) -> None:
    result = Paver(viviani(), lp_factor=lp_factor).run(0.05)
    assert result.stats.lps > 0
    assert covered(viviani_points(500), result.solutions, 3).all()


def random_boxes_around(points: np.ndarray, system: ExpandedSystem, rng, scale: float):
    """Random boxes of the system that contain the given points."""
    lo = points - rng.uniform(0, scale, points.shape)
    hi = points + rng.uniform(0, scale, points.shape)
    return np.maximum(lo, system.lo), np.minimum(hi, system.hi)


@pytest.mark.parametrize("scale", [1.0, 0.1, 0.01, 1e-4])
def test_contractors_keep_known_solution_points(scale: float) -> None:
    system = viviani()
    rng = np.random.default_rng(7)
    points = viviani_points(200)
    lo, hi = random_boxes_around(points, system, rng, scale)
    for contractor in (Propagation(system), Linearization(system)):
        c_lo, c_hi, empty = contractor(lo, hi)
        assert not empty.any()
        assert (c_lo <= points).all() and (points <= c_hi).all()
    lp = LPShrink(system)
    for k in range(len(points)):
        shrunk = lp.shrink(lo[k], hi[k])
        assert shrunk is not None
        assert (shrunk[0] <= points[k]).all() and (points[k] <= shrunk[1]).all()


def exact_viviani_points() -> np.ndarray:
    """The points of Viviani's curve whose coordinates and squares are floats exactly."""
    p = np.array([[2.0, 0.0, 0.0], [0.0, 0.0, 2.0], [0.0, 0.0, -2.0]])
    return np.concatenate([p, p**2], axis=1)


def test_degenerate_box_at_a_solution_is_not_emptied() -> None:
    """Point boxes at exact solutions, and boxes 1e-12 wide around rounded ones (a rounded
    point itself solves nothing exactly, and a rigorous contractor may empty its point box)."""
    system = viviani()
    exact = exact_viviani_points()
    rounded = viviani_points(50)
    boxes = [(exact, exact), (rounded - 1e-12, rounded + 1e-12)]
    for contractor in (Propagation(system), Linearization(system)):
        for lo, hi in boxes:
            _, _, empty = contractor(lo.copy(), hi.copy())
            assert not empty.any()
    lp = LPShrink(system)
    for lo, hi in boxes:
        assert all(lp.shrink(a, b) is not None for a, b in zip(lo, hi, strict=True))


def test_isolated_solutions_found_and_nothing_else() -> None:
    result = Paver(circle_line(0.3)).run(1e-3)
    x = np.sqrt((1 + np.sqrt(1 - 4 * 0.09)) / 2)
    y = 0.3 / x
    exact = np.array([[x, y], [y, x], [-x, -y], [-y, -x]])
    assert covered(exact, result.solutions, 2).all()
    centres = result.solutions[:, :, :2].mean(axis=1)
    distance = np.linalg.norm(centres[:, None, :] - exact[None], axis=2).min(axis=1)
    assert distance.max() < 2e-3


def test_infeasible_system_gives_no_boxes() -> None:
    result = Paver(circle_line(0.6)).run(0.01)
    assert result.complete
    assert len(result.solutions) == 0


def test_resuming_the_frontier_gives_the_same_boxes() -> None:
    system = viviani()
    whole = Paver(system).run(0.02)
    first = Paver(system).run(0.02, limits=Limits(max_boxes=40))
    assert not first.complete
    rest = Paver(system).run(0.02, boxes=first.frontier)
    pieces = np.concatenate([first.solutions, rest.solutions])
    key = lambda boxes: sorted(map(tuple, boxes.reshape(len(boxes), -1).round(12)))  # noqa: E731
    assert key(pieces) == key(whole.solutions)


def test_first_solution_mode_stops_at_one_box() -> None:
    result = Paver(viviani()).run(0.01, limits=Limits(first_solution=True))
    assert len(result.solutions) == 1
    assert not result.complete


def test_lp_shrink_narrows_the_initial_box() -> None:
    system = viviani()
    lo, hi = LPShrink(system).shrink(system.lo, system.hi)
    assert hi[0] < 2.01 and lo[0] > -0.01  # x = 1 + cos t lies in [0, 2]
    assert (lo <= viviani_points(200)).all() and (viviani_points(200) <= hi).all()


def test_contractors_give_a_box_the_same_bounds_alone_or_in_a_batch() -> None:
    system = viviani()
    rng = np.random.default_rng(11)
    lo, hi = random_boxes_around(viviani_points(40), system, rng, 0.3)
    for contractor in (Propagation(system), Linearization(system)):
        b_lo, b_hi, _ = contractor(lo, hi)
        for k in range(len(lo)):
            a_lo, a_hi, _ = contractor(lo[k : k + 1], hi[k : k + 1])
            assert np.array_equal(a_lo[0], b_lo[k]) and np.array_equal(a_hi[0], b_hi[k])


def test_lp_result_does_not_depend_on_earlier_boxes() -> None:
    system = viviani()
    rng = np.random.default_rng(5)
    lo, hi = random_boxes_around(viviani_points(30), system, rng, 0.3)
    fresh = [LPShrink(system).shrink(lo[k], hi[k]) for k in range(len(lo))]
    reused = LPShrink(system)
    for k in reversed(range(len(lo))):
        a, b = reused.shrink(lo[k], hi[k]), fresh[k]
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
