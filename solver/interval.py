"""Outward rounding: the one policy every rigorous bound of the solver is computed with.

Floating-point arithmetic rounds to nearest, so a computed sum or product can sit on either side
of the exact value.  A bound is made safe by a *proven error bound* (Higham, *Accuracy and
Stability of Numerical Algorithms*, §3.1): a sum of ``n`` floats, each the rounded value of an
exact real with relative error at most ``u = 2**-53``, is within ``gamma(n + 1) * sum |terms|``
of the exact sum, whatever the order of summation; products that underflow add at most
``TINY`` each.  The bound is then moved one more ulp outward (``nextafter``) so that the final
subtraction's own rounding cannot pull it back in.
"""

from __future__ import annotations

import math

import numpy as np

U = 2.0**-53
TINY = np.finfo(float).tiny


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


def sum_lower(terms: np.ndarray) -> float:
    """A lower bound of the exact sum of the reals that ``terms`` approximate (each a product
    or difference of two floats, so within ``u`` relative of its exact value)."""
    n = terms.size
    total = float(terms.sum())
    error = gamma(n + 2) * float(np.abs(terms).sum()) + n * TINY
    return math.nextafter(total - error, -math.inf)
