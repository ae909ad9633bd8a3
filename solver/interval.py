"""Outward rounding: the one policy every rigorous bound of the solver is computed with.

Floating-point arithmetic rounds to nearest, so a computed sum or product can sit on either side
of the exact value.  One correctly rounded IEEE operation (``+ - * /`` and ``sqrt``) is within
half an ulp of the exact result, so the neighbouring floats (``down``, ``up``, ``widen``) enclose
it.  A longer computation is made safe by a *proven error bound* (Higham, *Accuracy and
Stability of Numerical Algorithms*, §3.1): a sum of ``n`` floats, each the rounded value of an
exact real with relative error at most ``u = 2**-53``, is within ``gamma(n + 1) * sum |terms|``
of the exact sum, whatever the order of summation; products that underflow add at most
``TINY`` each.  The bound is then moved one more ulp outward (``nextafter``) so that the final
subtraction's own rounding cannot pull it back in.
"""

from __future__ import annotations

import numba
import numpy as np

U = 2.0**-53
TINY = np.finfo(float).tiny
PHI = U * (1.0 + 2.0 * U)
ETA = 2.0**-1074


@numba.njit(cache=True)
def gamma(n: int) -> float:
    """Higham's ``gamma_n = n u / (1 - n u)``, doubled to cover the rounding of the bound itself."""
    return 2.0 * n * U / (1.0 - n * U)


def widen(lo: np.ndarray, hi: np.ndarray, slack: np.ndarray | float = 0.0):
    """Move ``[lo, hi]`` outward by ``slack`` and then one more ulp on each side."""
    return np.nextafter(lo - slack, -np.inf), np.nextafter(hi + slack, np.inf)


def down(x: np.ndarray | float) -> np.ndarray | float:
    """The float just below ``x``: a lower bound of the exact value ``x`` was rounded from."""
    return np.nextafter(x, -np.inf)


def up(x: np.ndarray | float) -> np.ndarray | float:
    """The float just above ``x``: an upper bound of the exact value ``x`` was rounded from."""
    return np.nextafter(x, np.inf)


@numba.njit(cache=True)
def succ(x: float) -> float:
    """Compiled ``up`` of one float, without libm's ``nextafter`` call: ``x + max(ETA, PHI |x|)``
    rounds to the float just above ``x`` (Rump, Zimmermann, Boldo, Melquiond, *Computing
    predecessor and successor in rounding to nearest*, BIT 2009); near the subnormals, at
    infinities and NaN, where that fails, ``nextafter`` itself."""
    if not 1e-290 < abs(x) < np.inf:
        return np.nextafter(x, np.inf)
    return x + max(ETA, PHI * abs(x))


@numba.njit(cache=True)
def pred(x: float) -> float:
    """Compiled ``down`` of one float (see :func:`succ`)."""
    if not 1e-290 < abs(x) < np.inf:
        return np.nextafter(x, -np.inf)
    return x - max(ETA, PHI * abs(x))


@numba.njit(cache=True)
def maxnum(a: float, b: float) -> float:
    """IEEE 754 ``maxNum``: the larger of two floats, a NaN operand ignored (so a NaN candidate
    bound narrows nothing)."""
    if b != b:
        return a
    if a != a:
        return b
    return max(a, b)


@numba.njit(cache=True)
def minnum(a: float, b: float) -> float:
    """IEEE 754 ``minNum`` (see :func:`maxnum`)."""
    if b != b:
        return a
    if a != a:
        return b
    return min(a, b)


@numba.njit(cache=True)
def pad(magnitude: float, n_ops: int) -> float:
    """The rounding-error bound of a result computed with ``n_ops`` rounded operations (sums,
    products) from terms whose absolute values sum to ``magnitude``: ``gamma(n_ops) *
    magnitude``, plus ``n_ops * TINY`` for operations that underflow."""
    return gamma(n_ops) * magnitude + n_ops * TINY
