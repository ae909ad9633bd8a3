"""The compiled minimal-norm least squares of Newton's steps against LAPACK's dgelsy."""

import numpy as np
import pytest
import scipy.linalg

from solver.leastsq import RCOND, min_norm_solve


@pytest.mark.parametrize("m, n, rank", [(20, 21, 20), (20, 26, 20), (26, 20, 20), (12, 12, 7),
                                        (30, 40, 25), (3, 5, 2), (1, 1, 1)])
def test_it_is_dgelsys_minimal_norm_solution(m, n, rank):
    """Full rank, more rows, more columns, rank deficient: scipy's gelsy solution to rounding.

    Two backward-stable solvers differ by up to about ``cond(J) * eps * |x|`` (the (26, 20) case
    has a condition number of 5,219); the tolerance is that with a factor of 64.
    """
    rng = np.random.default_rng(m * n + rank)
    J = rng.standard_normal((m, rank)) @ rng.standard_normal((rank, n))
    rhs = rng.standard_normal(m)
    expected = scipy.linalg.lstsq(J, rhs, cond=RCOND, lapack_driver="gelsy")[0]
    s = np.linalg.svd(J, compute_uv=False)
    tolerance = 64 * np.finfo(float).eps * s[0] / s[rank - 1] * np.linalg.norm(expected)
    np.testing.assert_allclose(min_norm_solve(J, rhs), expected, rtol=0, atol=tolerance)


def test_a_rank_deficient_solution_is_orthogonal_to_the_kernel():
    """Of all least-squares solutions the one returned has no component in the kernel of J."""
    rng = np.random.default_rng(4)
    J = rng.standard_normal((6, 3)) @ rng.standard_normal((3, 9))
    s = min_norm_solve(J, rng.standard_normal(6))
    kernel = scipy.linalg.null_space(J)
    assert kernel.shape[1] == 6
    np.testing.assert_allclose(kernel.T @ s, 0.0, atol=1e-12)


def test_a_zero_matrix_gives_the_zero_step():
    """Nothing to solve: the minimal-norm solution is zero."""
    assert not min_norm_solve(np.zeros((4, 5)), np.ones(4)).any()
