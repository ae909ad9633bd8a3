"""The compiled dual simplex against HiGHS: the same optima on random LPs of the shrink's shape,
rays that prove infeasible LPs infeasible, and the shrink's answers unchanged when it falls back
to HiGHS."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog
from test_model_compile import example
from test_paver import circle_line, viviani

from solver.contractors import LPShrink, simplex
from solver.model import FORWARD, INVERSE, build_system
from solver.paver import Limits, solve_paver


def random_lp(seed: int, n: int = 12, m: int = 30, feasible: bool = True):
    """A sparse LP ``row_lo <= R x <= row_hi`` over a box: equations, one-sided and two-sided
    rows around a point of the box (feasible), or with one row pushed past the box's reach."""
    rng = np.random.default_rng(seed)
    dense = np.where(rng.random((m, n)) < 0.25, rng.standard_normal((m, n)), 0.0)
    dense[np.arange(m), rng.integers(0, n, m)] = rng.standard_normal(m) + 2.0
    lo, hi = -rng.random(n) * 2.0, rng.random(n) * 2.0
    activity = dense @ rng.uniform(lo, hi)
    kind = rng.integers(0, 4, m)
    row_lo = np.where(kind == 1, -np.inf, activity - rng.random(m) * (kind != 0))
    row_hi = np.where(kind == 2, np.inf, activity + rng.random(m) * (kind != 0))
    if not feasible:
        reach = np.abs(dense[0]) @ np.maximum(-lo, hi)
        row_lo[0], row_hi[0] = reach + 1.0, np.inf
    start = np.r_[0, np.cumsum((dense != 0).sum(axis=1))[:-1]].astype(np.int32)
    end = np.cumsum((dense != 0).sum(axis=1)).astype(np.int32)
    index = np.nonzero(dense)[1].astype(np.int32)
    value = dense[np.nonzero(dense)]
    return dense, (start, end, index, value), row_lo, row_hi, lo, hi


@pytest.mark.parametrize("seed", range(5))
def test_the_column_index_holds_every_entry_once(seed: int) -> None:
    """The matrix rebuilt from its column index (row, position in ``value``) is the matrix."""
    dense, csr, *_ = random_lp(seed, feasible=True)
    col_start, col_row, col_pos = simplex.column_index(*csr[:3], dense.shape[1])
    rebuilt = np.zeros_like(dense)
    for c in range(dense.shape[1]):
        for t in range(col_start[c], col_start[c + 1]):
            rebuilt[col_row[t], c] += csr[3][col_pos[t]]
    np.testing.assert_array_equal(rebuilt, dense)
    assert len(col_row) == np.count_nonzero(dense)


def solve(csr, row_lo, row_hi, lo, hi, j: int, sense: float, start):
    """Run the compiled simplex; its status, point and row multipliers."""
    n, m = len(lo), len(row_lo)
    x, y = np.zeros(n), np.zeros(m)
    norms = simplex.row_norms(csr[0], csr[1], csr[3])
    columns = simplex.column_index(*csr[:3], n)
    status, _ = simplex.dual_simplex(*csr, columns, norms, row_lo, row_hi, lo, hi, j, sense,
                                     lo.copy(), start, simplex.new_state(n, m), x, y)
    return status, x, y


def starts(dense, row_lo, row_hi):
    """Both start bases: the column bounds alone, and with the LP's equations."""
    equations = np.flatnonzero(row_lo == row_hi)
    n = dense.shape[1]
    return (simplex.equation_basis(np.zeros((0, n)), equations[:0]),
            simplex.equation_basis(dense[equations], equations))


def lagrangian_bound(dense, row_lo, row_hi, lo, hi, c, y) -> float:
    """``min c.x`` over the LP is at least this for any row multipliers ``y`` (weak duality);
    a multiplier whose row is unbounded on its side must be a rounding-level one, and is
    dropped."""
    beta = np.where(y > 0, row_lo, row_hi)
    assert np.all(np.abs(y[~np.isfinite(beta)]) < 1e-9)
    y = np.where(np.isfinite(beta), y, 0.0)
    y_beta = y * np.where(np.isfinite(beta), beta, 0.0)
    d = c - dense.T @ y
    return float(y_beta.sum() + np.minimum(d * lo, d * hi).sum())


@pytest.mark.parametrize("seed", range(40))
@pytest.mark.parametrize("with_equations", [False, True])
def test_optimum_and_multipliers_match_highs_on_random_lps(seed: int,
                                                           with_equations: bool) -> None:
    """Every ``min +-x_j`` of a feasible random LP: the same optimum as HiGHS (scipy), a point
    that satisfies the rows and the box, and multipliers whose weak-duality bound is the
    optimum (signs as their rows' active sides require)."""
    dense, csr, row_lo, row_hi, lo, hi = random_lp(seed)
    start = starts(dense, row_lo, row_hi)[with_equations]
    bounds = list(zip(lo, hi, strict=True))
    a_ub = np.r_[dense[np.isfinite(row_hi)], -dense[np.isfinite(row_lo)]]
    b_ub = np.r_[row_hi[np.isfinite(row_hi)], -row_lo[np.isfinite(row_lo)]]
    for j in range(len(lo)):
        for sense in (1.0, -1.0):
            c = np.zeros(len(lo))
            c[j] = sense
            reference = linprog(c, A_ub=a_ub, b_ub=b_ub, bounds=bounds, method="highs")
            assert reference.status == 0
            status, x, y = solve(csr, row_lo, row_hi, lo, hi, j, sense, start)
            assert status == simplex.OPTIMAL
            assert abs(sense * x[j] - reference.fun) < 1e-8
            assert np.all(x >= lo - 1e-9) and np.all(x <= hi + 1e-9)
            assert np.all(dense @ x >= row_lo - 1e-8) and np.all(dense @ x <= row_hi + 1e-8)
            bound = lagrangian_bound(dense, row_lo, row_hi, lo, hi, c, y)
            assert abs(bound - reference.fun) < 1e-8


@pytest.mark.parametrize("seed", range(20))
def test_an_infeasible_lp_gets_a_ray_that_proves_it(seed: int) -> None:
    """A row no point of the box reaches: "infeasible" from either start, and the ray's
    weak-duality bound of ``min 0`` is positive (a Farkas certificate)."""
    dense, csr, row_lo, row_hi, lo, hi = random_lp(seed, feasible=False)
    for start in starts(dense, row_lo, row_hi):
        status, _, y = solve(csr, row_lo, row_hi, lo, hi, 0, 1.0, start)
        assert status == simplex.INFEASIBLE
        assert lagrangian_bound(dense, row_lo, row_hi, lo, hi, np.zeros(len(lo)), y) > 0.0


def shrunk_boxes(lp: LPShrink, boxes: list[tuple[np.ndarray, np.ndarray]]) -> list:
    """The shrink of every box (``None`` for an emptied one)."""
    return [lp.shrink(lo.copy(), hi.copy()) for lo, hi in boxes]


@pytest.mark.parametrize("make", [viviani, lambda: circle_line(0.3)])
def test_the_shrink_agrees_with_its_highs_fallback(make) -> None:
    """Random sub-boxes shrunk with the compiled simplex and with HiGHS alone (the fallback
    forced: a simplex allowed no iteration fails on every LP) end within 1e-6 of each other and
    empty the same boxes."""
    system = make()
    rng = np.random.default_rng(3)
    boxes = []
    for _ in range(60):
        a, b = rng.uniform(system.lo, system.hi), rng.uniform(system.lo, system.hi)
        lo, hi = system.lo.copy(), system.hi.copy()
        lo[: system.n_y] = np.minimum(a, b)[: system.n_y]
        hi[: system.n_y] = np.maximum(a, b)[: system.n_y]
        boxes.append((lo, hi))
    ours = shrunk_boxes(LPShrink(system), boxes)
    fallback_lp = LPShrink(system, max_iterations=0)
    theirs = shrunk_boxes(fallback_lp, boxes)
    assert fallback_lp.fallbacks > 0
    assert [s is None for s in ours] == [s is None for s in theirs]
    for a, b in zip(ours, theirs, strict=True):
        if a is not None:
            assert np.allclose(a[0], b[0], atol=1e-6) and np.allclose(a[1], b[1], atol=1e-6)


@pytest.mark.parametrize("spec", [FORWARD, INVERSE])
def test_the_multipliers_prove_the_optimum_on_a_kernel_system(spec) -> None:
    """On the paper's kernel systems (20 equations among 53-57 columns), every ``min +-x_j``
    over the LPs of boxes from the top of a solve: the proven Neumaier–Shcherbina bound from
    the simplex's multipliers is at most its optimum and within 1e-7 of it, so the shrink's
    bounds lose nothing to the proof."""
    model = example("planar_2dof")
    system = build_system(model, spec)
    result = solve_paver(system, model).run(0.3, limits=Limits(max_boxes=40))
    lp = LPShrink(system)
    checked = 0
    for lo, hi in result.frontier[:12]:
        lp._pass_box(lo, hi)
        for j in range(system.n_y):
            for sense in (1.0, -1.0):
                status, x, y = solve(lp._rows()[:4], lp.row_lo, lp.row_hi, lo, hi, j, sense,
                                     lp.start_basis)
                if status != simplex.OPTIMAL:
                    continue
                c = np.zeros(system.n_x)
                c[j] = sense
                bound = lp.safe_lower_bound(c, y, lo, hi)
                optimum = sense * x[j]
                assert bound <= optimum + 1e-9
                assert bound >= optimum - 1e-7 * (1.0 + abs(optimum))
                checked += 1
    assert checked > 200
