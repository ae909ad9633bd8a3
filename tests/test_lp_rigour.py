"""The LP shrink's proofs: relaxation rows valid in exact arithmetic, dual-based bounds that no
feasible point beats, infeasibility only with a checked Farkas certificate."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from test_paver import circle_line, viviani

from solver.contractors import LPShrink
from solver.system import ExpandedSystem

MAGNITUDES = st.sampled_from([1e-8, 1e-3, 0.3, 1.0, 7.0, 1e3, 1e8])


@st.composite
def intervals(draw) -> tuple[float, float]:
    """An interval ``[v, u]``: ordinary, tiny, huge, of point width, straddling zero or not."""
    scale = draw(MAGNITUDES)
    v = draw(st.floats(-1.0, 1.0)) * scale
    width = draw(st.sampled_from([0.0, 1e-16, 1e-12, 1e-6, 0.1, 1.0, 3.0])) * scale
    return v, v + width


def square_and_product() -> ExpandedSystem:
    """Variables x, y, x^2, x*y with no linear rows: only the relaxation rows constrain them."""
    return ExpandedSystem(
        names=("x", "y", "x^2", "xy"), n_y=2,
        lo=np.array([-1e9, -1e9, 0.0, -1e18]), hi=np.array([1e9, 1e9, 1e18, 1e18]),
        A=np.zeros((0, 4)), b=np.zeros(0), squares=np.array([[2, 0]]),
        products=np.array([[3, 0, 1]]), n_q=2,
    )


def exact_rows_hold(lp: LPShrink, point: list[Fraction]) -> bool:
    """Whether every relaxation row passed to HiGHS holds at ``point`` in exact arithmetic."""
    for r in range(lp.n_lin, lp.n_row):
        end = lp.start[r + 1] if r + 1 < lp.n_row else len(lp.index)
        value = sum(Fraction(float(lp.value[t])) * point[lp.index[t]]
                    for t in range(lp.start[r], end))
        if lp.row_lo[r] > -np.inf and value < Fraction(float(lp.row_lo[r])):
            return False
        if lp.row_hi[r] < np.inf and value > Fraction(float(lp.row_hi[r])):
            return False
    return True


@settings(max_examples=300, deadline=None)
@given(intervals(), intervals(), st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_relaxation_rows_hold_exactly_at_every_point_of_the_box(ix, iy, sx, sy) -> None:
    """Tangents, secant and McCormick rows (with their outward-rounded constants) hold, in
    rational arithmetic, at the exact ``(x, y, x^2, x y)`` of points of the box, corners too."""
    system = square_and_product()
    lp = LPShrink(system)
    lo = np.array([ix[0], iy[0], 0.0, -1e18])
    hi = np.array([ix[1], iy[1], 1e18, 1e18])
    lp._relaxation_rows(lo, hi)
    for fx, fy in ((sx, sy), (0.0, 0.0), (1.0, 1.0), (0.0, 1.0), (1.0, 0.0)):
        x = Fraction(ix[0]) + (Fraction(ix[1]) - Fraction(ix[0])) * Fraction(fx)
        y = Fraction(iy[0]) + (Fraction(iy[1]) - Fraction(iy[0])) * Fraction(fy)
        assert exact_rows_hold(lp, [x, y, x * x, x * y])


@settings(max_examples=60, deadline=None)
@given(st.floats(-1.2, 1.2), st.floats(0.05, 1.0), st.integers(0, 2), st.sampled_from([1.0, -1.0]))
def test_safe_bound_is_below_every_feasible_point_and_near_the_optimum(centre, half, j, sense):
    """The Neumaier–Shcherbina bound of ``min sense * x_j`` over Viviani's relaxation, from
    HiGHS's duals, never exceeds ``sense * x_j`` at a true solution in the box, and is within
    1e-6 of HiGHS's optimum (it is a bound, not a loose guess)."""
    system = viviani()
    lp = LPShrink(system)
    lo, hi = system.lo.copy(), system.hi.copy()
    lo[0], hi[0] = centre - half, centre + half
    lp._pass_box(lo, hi)
    if lp._solve_highs(j, sense) != "optimal":
        return
    x, y = lp.x, lp.y
    c = np.zeros(system.n_x)
    c[j] = sense
    bound = lp.safe_lower_bound(c, y, lo, hi)
    assert bound <= sense * x[j] + 1e-9
    assert sense * x[j] - bound < 1e-6
    t = np.linspace(-2 * np.pi, 2 * np.pi, 4001)
    p = np.stack([1 + np.cos(t), np.sin(t), 2 * np.sin(t / 2)], axis=1)
    inside = p[(p[:, 0] >= lo[0]) & (p[:, 0] <= hi[0])]
    if len(inside):
        assert bound <= (sense * inside[:, j]).min()


def test_any_multipliers_give_a_valid_bound() -> None:
    """Random (not optimal) multipliers still give a lower bound: never above a feasible
    point's objective, and never a proof of infeasibility for a feasible LP."""
    system = circle_line(0.3)
    lp = LPShrink(system)
    lo, hi = system.lo.copy(), system.hi.copy()
    lp._pass_box(lo, hi)
    rng = np.random.default_rng(7)
    a = np.sqrt(0.5 + np.sqrt(0.25 - 0.09))  # x of a true solution (x y = 0.3 on the circle)
    point = np.array([a, 0.3 / a, a * a, 0.09 / (a * a), 0.3])
    zero = np.zeros(system.n_x)
    for _ in range(300):
        y = rng.standard_normal(lp.n_row) * rng.choice([1e-6, 1.0, 1e6])
        c = rng.standard_normal(system.n_x)
        assert lp.safe_lower_bound(c, y, lo, hi) <= c @ point
        assert lp.safe_lower_bound(zero, y, lo, hi) <= 0.0


def test_infeasible_relaxation_is_proved_by_a_farkas_ray() -> None:
    """On x, y in [0.75, 0.8] the tangents give x^2 + y^2 >= 1.125, so the relaxation of the
    unit circle is infeasible: the shrink answers None, with a certificate (nothing counted
    uncertified)."""
    system = circle_line(0.3)
    lp = LPShrink(system)
    lo, hi = system.lo.copy(), system.hi.copy()
    lo[:2], hi[:2] = [0.75, 0.75], [0.8, 0.8]
    assert lp.shrink(lo, hi) is None
    assert lp.uncertified == 0


def test_shrink_keeps_every_solution_of_a_feasible_box() -> None:
    """The four points of x^2 + y^2 = 1, x y = 0.3 stay inside the shrunk initial box."""
    system = circle_line(0.3)
    lp = LPShrink(system)
    lo, hi = lp.shrink(system.lo.copy(), system.hi.copy())
    a = np.sqrt(0.5 + np.sqrt(0.25 - 0.09))
    b = 0.3 / a
    for x, y in ((a, b), (b, a), (-a, -b), (-b, -a)):
        assert lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1]
