"""Singular values of the small matrices of L, compiled (witness ranks, Weyl certificates).

LAPACK through numba computes the factors as well and allocates its work space on every call:
about 10 us for a 6 x 8 matrix, against 2-4 us here.  The values agree with LAPACK's to a few
units of rounding of the largest (tests/test_classes.py).
"""

from __future__ import annotations

import numba
import numpy as np

SWEEPS = 60
TOL = 1e-15
FLOOR = 1e-34


@numba.njit(cache=True)
def singular_values(M: np.ndarray) -> np.ndarray:
    """Singular values of a small matrix, largest first (none for an empty one): one-sided
    Jacobi rotations of its shorter side's vectors until every pair is orthogonal to working
    precision, LAPACK if that takes more than ``SWEEPS`` sweeps.  A vector shorter than
    ``sqrt(FLOOR)`` times the matrix's Frobenius norm is left as it is: its value is rounding
    noise, far below any rank threshold."""
    if M.size == 0:
        return np.zeros(0)
    A = np.ascontiguousarray(M.T) if M.shape[1] > M.shape[0] else M.copy()
    m, k = A.shape
    negligible = FLOOR * np.sum(A * A)
    for _ in range(SWEEPS):
        rotated = False
        for i in range(k - 1):
            for j in range(i + 1, k):
                alpha = beta = gamma = 0.0
                for r in range(m):
                    alpha += A[r, i] * A[r, i]
                    beta += A[r, j] * A[r, j]
                    gamma += A[r, i] * A[r, j]
                if (min(alpha, beta) <= negligible
                        or gamma * gamma <= TOL * TOL * alpha * beta):
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                if abs(zeta) > 1e150:
                    t = 0.5 / zeta
                else:
                    t = np.sign(zeta) / (abs(zeta) + np.sqrt(1.0 + zeta * zeta))
                    if zeta == 0.0:
                        t = 1.0
                c = 1.0 / np.sqrt(1.0 + t * t)
                s = c * t
                for r in range(m):
                    a_i, a_j = A[r, i], A[r, j]
                    A[r, i] = c * a_i - s * a_j
                    A[r, j] = s * a_i + c * a_j
        if not rotated:
            break
    else:
        return np.linalg.svd(np.ascontiguousarray(M), False)[1]
    values = np.zeros(k)
    for c in range(k):
        values[c] = np.sqrt(np.sum(A[:, c] * A[:, c]))
    return np.sort(values)[::-1]
