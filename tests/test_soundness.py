"""Adversarial soundness harness: no known solution is ever lost, and truly empty gaps
are removed.

Every system here has solutions that are floats *exactly* (dyadic roots, Pythagorean points
scaled by powers of two), so "the solution lies in a solution box" is checked without any
tolerance: double roots, tangent and near-tangent circles and parabolas (root gaps 2**-20 ~ 1e-6
down to 2**-40 ~ 1e-12), solutions on the faces and corners of the starting box, point-width
boxes (McCormick and tangent rows of degenerate intervals), coefficients scaled from 2**-27
(~1e-8) to 2**27 (~1e8), and small mechanisms through ``load_mechanism`` and the solve's paver
(kernel systems included).  A case that is truly empty, or a root gap that is, must be removed
at some sigma.

In all: 49 cases with known solutions paved at their sigmas by two pavers (182 runs), 10
empty systems (20 runs), 8 root gaps, 5 mechanisms (10 runs), a kernel mechanism (3 runs),
40 + 30 hypothesis examples (random dyadic root pairs; Pythagorean points at a corner, on a face
or inside the start box) and 40 partly point-width boxes through the three contractors; and
non-finite input is refused where it enters, a NaN candidate bound narrows nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from solver.contractors import Linearization, LPShrink, Propagation
from solver.model import (
    FORWARD,
    INVERSE,
    MechanismError,
    build_system,
    compile_mechanism,
    load_mechanism,
)
from solver.model.systems import CONFIG
from solver.paver import Paver, solve_paver
from solver.system import ExpandedSystem, NonFiniteError

SCALES = [2.0**-27, 2.0**-13, 1.0, 2.0**13, 2.0**27]  # ~7e-9 .. ~1.3e8
GAPS = [2.0**-20, 2.0**-27, 2.0**-33, 2.0**-40]  # ~1e-6 .. ~1e-12
PAVERS = {"default": {}, "lp everywhere": {"lp_factor": 0.0}}


def system(names: list[str], n_y: int, lo: list[float], hi: list[float], rows: list[list[float]],
           b: list[float], squares: list[tuple[int, int]] = (),
           products: list[tuple[int, int, int]] = ()) -> ExpandedSystem:
    """A hand-made expanded system (every y variable measured)."""
    return ExpandedSystem(
        names=tuple(names), n_y=n_y, lo=np.array(lo, float), hi=np.array(hi, float),
        A=np.array(rows, float).reshape(len(rows), len(names)), b=np.array(b, float),
        squares=np.array(squares, dtype=int).reshape(-1, 2),
        products=np.array(products, dtype=int).reshape(-1, 3), n_q=n_y,
    )


def quadratic(c2: float, c1: float, c0: float, bound: float) -> ExpandedSystem:
    """``c2 x^2 + c1 x + c0 = 0`` with x in [-bound, bound], expanded: x, x^2."""
    return system(["x", "x^2"], 1, [-bound, 0.0], [bound, bound * bound], [[c1, c2]], [-c0],
                  squares=[(1, 0)])


def circles(r: float, centre: float, r2: float, bound: float) -> ExpandedSystem:
    """``x^2 + y^2 = r^2`` and ``(x - centre)^2 + y^2 = r2^2`` over ``[-bound, bound]^2``."""
    sq = bound * bound
    return system(["x", "y", "x^2", "y^2"], 2, [-bound, -bound, 0, 0], [bound, bound, sq, sq],
                  [[0, 0, 1, 1], [-2 * centre, 0, 1, 1]], [r * r, r2 * r2 - centre * centre],
                  squares=[(2, 0), (3, 1)])


def parabola_line(level: float, bound: float) -> ExpandedSystem:
    """``y = x^2`` and ``y = level`` over x in [-bound, bound]: roots ``+-sqrt(level)``."""
    sq = bound * bound
    return system(["x", "y", "x^2"], 2, [-bound, -sq, 0], [bound, sq, sq],
                  [[0, 1, -1], [0, 1, 0]], [0.0, level], squares=[(2, 0)])


def circle_hyperbola(r2: float, c: float, bound: float) -> ExpandedSystem:
    """``x^2 + y^2 = r2`` and ``x y = c`` over ``[-bound, bound]^2``."""
    sq = bound * bound
    return system(["x", "y", "x^2", "y^2", "xy"], 2, [-bound, -bound, 0, 0, -sq],
                  [bound, bound, sq, sq, sq], [[0, 0, 1, 1, 0], [0, 0, 0, 0, 1]], [r2, c],
                  squares=[(2, 0), (3, 1)], products=[(4, 0, 1)])


@dataclass(frozen=True)
class Case:
    """A system, its exact solutions (y coordinates), the sigmas to pave at, and where to start."""

    name: str
    system: ExpandedSystem
    solutions: np.ndarray
    sigmas: tuple[float, ...]
    box: np.ndarray | None = None

    def start(self) -> np.ndarray:
        """The starting boxes of the paver."""
        return (self.system.initial_box if self.box is None else self.box)[None]


def covered(points: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Which points (y coordinates) lie in a box, exactly (no tolerance)."""
    if not len(boxes):
        return np.zeros(len(points), dtype=bool)
    n = points.shape[1]
    lo, hi = boxes[None, :, 0, :n], boxes[None, :, 1, :n]
    return ((lo <= points[:, None]) & (points[:, None] <= hi)).all(axis=2).any(axis=1)


def double_root_cases() -> list[Case]:
    """x^2 = 0, (x - 1)^2 = 0, (x + 3)^2 = 0 (expanded), every coefficient and root scaled."""
    cases = []
    for s in SCALES:
        for root in (0.0, 1.0, -3.0):
            r = root * s  # roots scale with s, coefficients (1, -2r, r^2) stay exact
            cases.append(Case(f"double root {root:g}, scale {s:g}",
                              quadratic(1.0 / s, -2.0 * r / s, r * r / s, 4 * s),
                              np.array([[r]]), (0.5 * s, 1e-3 * s)))
    return cases


def near_pair_cases() -> list[Case]:
    """Root pairs ``g`` apart: at 0 and g (resolvable: gap checked below) and at 1 and 1 + g
    (covered only: the gap's values, ~g^2, drown in the rounding of O(1) terms)."""
    cases = []
    for g in GAPS:
        cases.append(Case(f"roots 0 and {g:.1e}", quadratic(1.0, -g, 0.0, 2.0),
                          np.array([[0.0], [g]]), (g / 8, 0.1)))
        cases.append(Case(f"roots 1 and 1+{g:.1e}", quadratic(1.0, -(2.0 + g), 1.0 + g, 2.0),
                          np.array([[1.0], [1.0 + g]]), (1e-3,)))
        eps = g / 2
        cases.append(Case(f"parabola and line, roots +-{eps:.1e}",
                          parabola_line(eps * eps, 1.0),
                          np.array([[-eps, eps * eps], [eps, eps * eps]]), (eps / 4, 0.1)))
    return cases


def circle_cases() -> list[Case]:
    """Tangent circles (one point), near-tangent ones with exact intersection points from the
    Pythagorean triple (k, (k^2 - 1) / 2, (k^2 + 1) / 2), k = 8191, scaled by 2**-25 (every
    square below 2**53, so exact), and circles x^2 + y^2 = 25,
    x y = 12 (points (3, 4) and the like)."""
    cases = []
    for s in SCALES:
        cases.append(Case(f"tangent circles, scale {s:g}", circles(s, 2 * s, s, 3 * s),
                          np.array([[s, 0.0]]), (0.1 * s, 1e-3 * s)))
    k = 8191.0
    b = (k * k - 1) / 2
    c = b + 1
    p = 2.0**-25
    cases.append(Case("near-tangent circles (overlap 6e-8 of the radius)",
                      circles(c * p, 2 * b * p, c * p, 2.5),
                      np.array([[b * p, k * p], [b * p, -k * p]]), (1e-3, 1e-5)))
    points = np.array([[3, 4], [4, 3], [-3, -4], [-4, -3]], float)
    cases.append(Case("circle and hyperbola", circle_hyperbola(25.0, 12.0, 6.0), points,
                      (0.1, 1e-3)))
    return cases


def face_and_corner_cases() -> list[Case]:
    """Solutions exactly on a face or at a corner of the starting box."""
    hyperbola = circle_hyperbola(25.0, 12.0, 6.0)
    cases = []
    for dx, dy in ((0.5, 0.5), (-0.5, 0.5), (0.5, -0.5), (-0.5, -0.5)):
        corner = hyperbola.initial_box.copy()
        corner[:, 0] = sorted([3.0, 3.0 + dx])
        corner[:, 1] = sorted([4.0, 4.0 + dy])
        cases.append(Case(f"(3, 4) at a corner ({dx:+}, {dy:+})", hyperbola,
                          np.array([[3.0, 4.0]]), (0.05, 1e-4), corner))
        face = hyperbola.initial_box.copy()
        face[:, 0] = sorted([3.0, 3.0 + dx])
        face[:, 1] = [3.5, 4.5]
        cases.append(Case(f"(3, 4) on an x face ({dx:+})", hyperbola, np.array([[3.0, 4.0]]),
                          (0.05, 1e-4), face))
    for side in ([0.0, 1.0], [-1.0, 0.0]):
        q = quadratic(1.0, 0.0, 0.0, 2.0)
        box = q.initial_box.copy()
        box[:, 0] = side
        cases.append(Case(f"double root 0 on the face of {side}", q, np.array([[0.0]]),
                          (0.1, 1e-6), box))
    tangent = circles(1.0, 2.0, 1.0, 3.0)
    box = tangent.initial_box.copy()
    box[:, :2] = [[1.0, 0.0], [1.1, 0.1]]
    cases.append(Case("tangent point at a corner", tangent, np.array([[1.0, 0.0]]),
                      (0.01, 1e-4), box))
    return cases


def point_width_cases() -> list[Case]:
    """Point-width starting boxes at exact solutions (every variable, auxiliaries too), and
    boxes with one point-width coordinate."""
    hyperbola = circle_hyperbola(25.0, 12.0, 6.0)
    point = np.array([3.0, 4.0, 9.0, 16.0, 12.0])
    half = hyperbola.initial_box.copy()
    half[:, 0] = 3.0
    tangent = circles(1.0, 2.0, 1.0, 3.0)
    at_root = quadratic(1.0, -2.0, 1.0, 2.0)
    return [
        Case("point box at (3, 4)", hyperbola, point[None, :2], (0.1,), np.stack([point, point])),
        Case("x point-width at 3", hyperbola, point[None, :2], (0.1, 1e-4), half),
        Case("point box at the tangent point", tangent, np.array([[1.0, 0.0]]), (0.1,),
             np.array([[1.0, 0.0, 1.0, 0.0]] * 2)),
        Case("point box at a double root", at_root, np.array([[1.0]]), (0.1,),
             np.array([[1.0, 1.0]] * 2)),
    ]


CASES = (double_root_cases() + near_pair_cases() + circle_cases() + face_and_corner_cases()
         + point_width_cases())


@pytest.mark.parametrize("options", PAVERS.values(), ids=PAVERS.keys())
@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_every_exact_solution_lies_in_a_solution_box(case: Case, options: dict) -> None:
    """Each case at each of its sigmas, with the default paver and with LPs on every box."""
    paver = Paver(case.system, **options)
    for sigma in case.sigmas:
        result = paver.run(sigma, boxes=case.start())
        assert result.complete
        lost = ~covered(case.solutions, result.solutions)
        assert not lost.any(), f"sigma {sigma}: lost {case.solutions[lost].tolist()}"


EMPTY = [
    *[(f"circles {g:.1e} apart", circles(1.0, 2.0 + g, 1.0, 3.0)) for g in GAPS],
    *[(f"parabola under y = -{g:.1e}^2", parabola_line(-g * g, 1.0)) for g in GAPS],
    ("(x - 1)^2 + 2**-20 = 0", quadratic(1.0, -2.0, 1.0 + 2.0**-20, 2.0)),
    ("x y = 12.5 + 2**-12 off the circle of radius 5",
     circle_hyperbola(25.0, 12.5 + 2.0**-12, 6.0)),
]


@pytest.mark.parametrize("options", PAVERS.values(), ids=PAVERS.keys())
@pytest.mark.parametrize(("name", "empty_system"), EMPTY, ids=[e[0] for e in EMPTY])
def test_truly_empty_systems_are_removed(name: str, empty_system: ExpandedSystem,
                                         options: dict) -> None:
    """Systems with no real solution (gaps down to ~1e-12) leave no solution box at 1e-4."""
    result = Paver(empty_system, **options).run(1e-4)
    assert result.complete
    assert len(result.solutions) == 0, f"{len(result.solutions)} boxes left"


RESOLVABLE = [c for c in CASES if c.name.startswith(("roots 0 and", "parabola and line"))]


@pytest.mark.parametrize("case", RESOLVABLE, ids=[c.name for c in RESOLVABLE])
def test_empty_gap_between_near_roots_is_removed(case: Case) -> None:
    """At sigma a quarter of the gap or less, no solution box reaches the middle half of the
    gap between the two roots (values there are ~gap^2, far above their rounding errors)."""
    paver = Paver(case.system)
    low, high = case.solutions[0, 0], case.solutions[1, 0]
    gap = high - low
    result = paver.run(min(case.sigmas), boxes=case.start())
    x = result.solutions[:, :, 0]
    reach = (x[:, 1] > low + gap / 4) & (x[:, 0] < high - gap / 4)
    assert not reach.any(), f"{reach.sum()} boxes inside the gap"


def test_contractors_keep_solutions_of_degenerate_boxes() -> None:
    """Propagation, linearization and the LP shrink (McCormick and tangent rows of point-width
    intervals) on boxes where some variables are point-width at a solution and others wide."""
    hyperbola = circle_hyperbola(25.0, 12.0, 6.0)
    point = np.array([3.0, 4.0, 9.0, 16.0, 12.0])
    rng = np.random.default_rng(14)
    boxes = []
    for _ in range(40):
        fixed = rng.random(5) < 0.5
        lo = np.where(fixed, point, point - rng.uniform(0, 2, 5))
        hi = np.where(fixed, point, point + rng.uniform(0, 2, 5))
        boxes.append(np.clip([lo, hi], hyperbola.lo, hyperbola.hi))
    lo, hi = np.array(boxes)[:, 0], np.array(boxes)[:, 1]
    for contractor in (Propagation(hyperbola), Linearization(hyperbola)):
        c_lo, c_hi, empty = contractor(lo, hi)
        assert not empty.any()
        assert (c_lo <= point).all() and (point <= c_hi).all()
    lp = LPShrink(hyperbola)
    for a, b in zip(lo, hi, strict=True):
        shrunk = lp.shrink(a, b)
        assert shrunk is not None
        assert (shrunk[0] <= point).all() and (point <= shrunk[1]).all()


DYADIC = st.integers(-64, 64).map(lambda k: k / 16.0)


@settings(max_examples=40, deadline=None)
@given(DYADIC, DYADIC, st.sampled_from(SCALES), st.sampled_from([0.1, 1e-3]))
def test_random_exact_root_pairs_are_covered(a: float, b: float, scale: float,
                                             sigma: float) -> None:
    """``(x - a)(x - b) = 0`` for dyadic roots (double when a = b), coefficients times a power
    of two from 2**-27 to 2**27: both roots lie in solution boxes."""
    q = quadratic(scale, -(a + b) * scale, a * b * scale, 5.0)
    result = Paver(q).run(sigma)
    assert result.complete
    assert covered(np.array([[a], [b]]), result.solutions).all()


@st.composite
def pythagorean(draw) -> tuple[float, float, float]:
    """An exact point (x, y) on the circle of radius r: a Pythagorean triple of Euclid's
    formula, scaled by a power of two, its legs in random order and with random signs."""
    m = draw(st.integers(2, 60))
    n = draw(st.integers(1, m - 1))
    scale = 2.0 ** -draw(st.integers(0, 12))
    x, y, r = (m * m - n * n) * scale, 2 * m * n * scale, (m * m + n * n) * scale
    if draw(st.booleans()):
        x, y = y, x
    return x * draw(st.sampled_from([1, -1])), y * draw(st.sampled_from([1, -1])), r


@settings(max_examples=30, deadline=None)
@given(pythagorean(), st.sampled_from(["corner", "face", "inside"]))
def test_random_circle_points_on_box_corners_and_faces(triple, where: str) -> None:
    """The circle and hyperbola through an exact point (x, y), paved from a box that has the
    point at a corner, on a face, or inside: the point lies in a solution box."""
    x, y, r = triple
    s = circle_hyperbola(r * r, x * y, 1.5 * r)
    box = s.initial_box.copy()
    w = 0.25 * r
    box[:, 0] = sorted([x, x + w]) if where != "inside" else [x - w, x + w]
    box[:, 1] = sorted([y, y - w]) if where == "corner" else [y - w, y + w]
    result = Paver(s).run(0.02 * r, boxes=box[None])
    assert result.complete
    assert covered(np.array([[x, y]]), result.solutions).all()


MECHANISMS = {
    "double root x^2 = 0": ({"name": "double", "variables": [
        {"name": "x", "kind": "real", "range": [-1, 1]}], "equations": ["x**2 = 0"]},
        [[0.0]]),
    "roots on the range's ends": ({"name": "ends", "variables": [
        {"name": "x", "kind": "real", "range": [0, 2]}], "equations": ["x**2 - 2*x = 0"]},
        [[0.0], [2.0]]),
    "tiny and huge coefficients": ({"name": "scaled", "variables": [
        {"name": "x", "kind": "real", "range": [-1, 1]},
        {"name": "y", "kind": "real", "range": [-1, 1]}],
        "equations": ["1e-8*x**2 + 1e8*x*y = 0", "1e8*y - 1e-8*x = 0"]}, [[0.0, 0.0]]),
    "cos(t) = 1 (tangent to the circle's edge)": ({"name": "edge", "variables": [
        {"name": "t", "kind": "angle"}], "equations": ["cos(t) = 1"]}, [[1.0, 0.0]]),
    "tangent circles": ({"name": "tangent", "variables": [
        {"name": "x", "kind": "real", "range": [-3, 3]},
        {"name": "y", "kind": "real", "range": [-3, 3]}],
        "equations": ["x**2 + y**2 = 1", "(x - 2)**2 + y**2 = 1"]}, [[1.0, 0.0]]),
}


@pytest.mark.parametrize(("mechanism", "points"), MECHANISMS.values(), ids=MECHANISMS.keys())
def test_mechanisms_lose_no_configuration(mechanism: dict, points: list) -> None:
    """Small mechanisms through load_mechanism, compile and the solve's paver at two sigmas."""
    model = compile_mechanism(load_mechanism(mechanism))
    system = build_system(model, CONFIG)
    paver = solve_paver(system, model)
    for sigma in (0.1, 1e-3):
        result = paver.run(sigma)
        assert result.complete
        assert covered(np.array(points), result.solutions).all()


SLIDER = {"name": "crank", "variables": [
    {"name": "x", "kind": "real", "range": [-2, 2], "role": "output"},
    {"name": "t", "kind": "angle", "role": "input"}], "equations": ["x = cos(t)"]}


def test_kernel_systems_keep_their_exact_singular_points() -> None:
    """x = cos(t), x the output and t the input: L = [1, sin t], so L_O = [sin t] is singular
    (inverse singularities) at t = 0 and t = pi, q = (x, cos t, sin t) = (+-1, +-1, 0) at the
    corners of the (cos, sin) range, and L_I = [1] never is (no forward singularity); the
    solve's pavers (Weyl contractor included) find exactly that."""
    model = compile_mechanism(load_mechanism(SLIDER))
    inverse = build_system(model, INVERSE)
    for sigma in (0.1, 1e-3):
        result = solve_paver(inverse, model).run(sigma)
        assert result.complete
        assert covered(np.array([[1.0, 1.0, 0.0], [-1.0, -1.0, 0.0]]), result.solutions).all()
    forward = solve_paver(build_system(model, FORWARD), model).run(1e-3)
    assert forward.complete and len(forward.solutions) == 0


def test_non_finite_bounds_and_coefficients_are_refused_where_they_enter() -> None:
    """ExpandedSystem names the variable with a NaN or infinite bound or coefficient, and a
    mechanism with ranges wide enough to overflow the expanded bounds gets a MechanismError
    naming its range (the CLI's ``singmap: error: variables[0].range: ...``), not a
    traceback."""
    base = quadratic(1.0, 0.0, 0.0, 2.0)
    fields = {"names": base.names, "n_y": 1, "lo": base.lo, "hi": base.hi, "A": base.A,
              "b": base.b, "squares": base.squares, "products": base.products, "n_q": 1}
    bad = {"hi": np.array([2.0, np.inf]), "lo": np.array([np.nan, 0.0]),
           "A": np.array([[0.0, np.inf]]), "b": np.array([np.nan])}
    named = {"hi": "x^2", "lo": "x", "A": "x^2", "b": "row 0"}
    for name, value in bad.items():
        with pytest.raises(NonFiniteError) as err:
            ExpandedSystem(**{**fields, name: value})
        assert err.value.variable == named[name]
    wide = {"name": "wide", "variables": [{"name": "x", "kind": "real", "range": [-1e200, 1e200]}],
            "equations": ["x**2 = 1"]}
    with pytest.raises(MechanismError) as err:
        build_system(compile_mechanism(load_mechanism(wide)), CONFIG)
    assert err.value.field == "variables[0].range"


def test_a_quotient_that_comes_out_nan_narrows_nothing() -> None:
    """x y = z with y down to the smallest subnormal: z / y is 0 * inf = NaN on some corners;
    propagation ignores that candidate instead of writing NaN bounds, and keeps (0, 1, 0)."""
    s = system(["x", "y", "z"], 3, [0.0, 5e-324, 0.0], [1.0, 1.0, 1.0], [[0, 0, 1.0]], [0.0],
               products=[(2, 0, 1)])
    lo, hi, empty = Propagation(s)(s.lo[None].copy(), s.hi[None].copy())
    assert not empty[0] and np.isfinite(lo).all() and np.isfinite(hi).all()
    assert (lo[0] <= [0.0, 1.0, 0.0]).all() and ([0.0, 1.0, 0.0] <= hi[0]).all()
