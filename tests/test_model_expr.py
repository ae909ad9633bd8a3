"""Expression parser and sparse polynomials: trig expansion and interval enclosures."""

import numpy as np
import pytest

from solver.model.expr import ExprError, Symbols, parse_equation, parse_expression
from solver.model.poly import Poly, PolyArray

SYMBOLS = Symbols(reals={"x": 0, "y": 1}, angles={"t": (2, 3), "t1": (4, 5), "t2": (6, 7)})

CASES = [
    ("cos(2*t - 0.3)", lambda x, y, t, t1, t2: np.cos(2 * t - 0.3)),
    ("sin(t1 + t2)", lambda x, y, t, t1, t2: np.sin(t1 + t2)),
    ("cos(t1 - 3*t2 + 1)", lambda x, y, t, t1, t2: np.cos(t1 - 3 * t2 + 1)),
    ("sin(-t + pi/2)", lambda x, y, t, t1, t2: np.cos(t)),
    ("sin((t1 + t2)/1 - 2*(t - 0.5))", lambda x, y, t, t1, t2: np.sin(t1 + t2 - 2 * t + 1)),
    ("cos(-6*t)", lambda x, y, t, t1, t2: np.cos(6 * t)),
    ("x**3 - 2*x*y/4 + (y - 1)**2", lambda x, y, t, t1, t2: x**3 - x * y / 2 + (y - 1) ** 2),
    ("-(x + 1)*cos(t) + 2**0.5", lambda x, y, t, t1, t2: -(x + 1) * np.cos(t) + 2**0.5),
    ("cos(1) * x", lambda x, y, t, t1, t2: np.cos(1) * x),
    ("-x^2 + 2*y^3*cos(t)^2", lambda x, y, t, t1, t2: -(x**2) + 2 * y**3 * np.cos(t) ** 2),
]


def q_of(x, y, t, t1, t2):
    """The coordinates of (x, y, t, t1, t2)."""
    return np.stack([x, y, np.cos(t), np.sin(t), np.cos(t1), np.sin(t1), np.cos(t2),
                     np.sin(t2)], axis=-1)


@pytest.mark.parametrize("text, f", CASES)
def test_expansion_matches_numpy(text, f):
    rng = np.random.default_rng(1)
    args = [rng.uniform(-2, 2, 200) for _ in range(2)]
    args += [rng.uniform(-np.pi, np.pi, 200) for _ in range(3)]
    poly = parse_expression(text, SYMBOLS)
    np.testing.assert_allclose(poly(q_of(*args)), f(*args), atol=1e-12)
    np.testing.assert_allclose(PolyArray([poly], (1,))(q_of(*args))[:, 0], f(*args), atol=1e-12)


def test_sin_of_shifted_angle_is_exact():
    assert parse_expression("sin(t + pi/2)", SYMBOLS).terms == {((2, 1),): 1.0}


def test_equation_is_lhs_minus_rhs():
    a = parse_equation("x**2 = y + 1", SYMBOLS)
    assert a.terms == (Poly.var(0) ** 2 - Poly.var(1) - 1.0).terms


@pytest.mark.parametrize("text", ["t", "cos(x)", "cos(t, t1)", "cos()", "abs(x)", "x**7",
                                  "cos(7*t)", "x @ y", "x // 2", "x % 2", "1e999 * x",
                                  "(-1)**0.5 * x", "1e200 * 1e200 * x",
                                  "((x + 1)**6)**3", "cos(6*t)**3", "True * x", "[x]", "x; y"])
def test_rejected(text):
    with pytest.raises(ExprError):
        parse_expression(text, SYMBOLS)


def test_long_sum_is_not_deep():
    text = " + ".join(["x*y"] * 150)
    assert parse_expression(text, SYMBOLS).terms == {((0, 1), (1, 1)): 150.0}


def test_poly_algebra_and_derivative():
    x, y = Poly.var(0), Poly.var(1)
    p = (x + 2 * y) ** 3 - x * y + 5
    assert p.degree == 3
    assert (p - p).terms == {}
    dp = p.diff(0)
    pt = np.array([0.3, -1.1])
    h = 1e-6
    fd = (p(pt + [h, 0]) - p(pt - [h, 0])) / (2 * h)
    assert dp(pt) == pytest.approx(fd, rel=1e-8)
    assert p(pt) == pytest.approx((0.3 - 2.2) ** 3 + 0.33 + 5)


def test_interval_encloses_random_points():
    rng = np.random.default_rng(7)
    x, y, z = Poly.var(0), Poly.var(1), Poly.var(2)
    polys = [x**2 * y - 3 * z**3 + 1, (x - y) ** 4, x * y * z - 0.1, Poly.const(2.5),
             -(z**2) + x**5]
    arr = PolyArray(polys, (5,))
    for _ in range(200):
        lo = rng.uniform(-2, 1.5, 3)
        hi = lo + rng.uniform(0, 1.5, 3) * rng.integers(0, 2, 3)
        elo, ehi = arr.interval(lo, hi)
        pts = rng.uniform(lo, hi, (50, 3))
        vals = arr(pts)
        assert np.all(vals >= elo) and np.all(vals <= ehi)
        vals = arr(np.stack([lo, hi]))
        assert np.all(vals >= elo) and np.all(vals <= ehi)


def test_interval_batch_matches_single():
    x, y = Poly.var(0), Poly.var(1)
    arr = PolyArray([x * y, x**2 - y, y**3, x], (2, 2))
    lo = np.array([[-1.0, 0.5], [0.2, -3.0]])
    hi = np.array([[0.5, 1.0], [0.3, -2.0]])
    blo, bhi = arr.interval(lo, hi)
    for k in range(2):
        slo, shi = arr.interval(lo[k], hi[k])
        assert blo[k].shape == (2, 2)
        np.testing.assert_array_equal(blo[k], slo)
        np.testing.assert_array_equal(bhi[k], shi)
