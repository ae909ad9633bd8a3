"""Which variable to bisect a box on: the widest, or the one of largest smear.

The smear of a model coordinate ``q_j`` over a box is its width times the sensitivity of the
system's equations to it, ``w_j sum_r |dLambda_r / dq_j|``, the derivative taken at the box's
centre with every square and product substituted (``Lambda = A x - b`` as a function of the
free variables, as Newton sees it).  Halving the coordinate of largest smear halves the most
variation of the equations over the box, which is what the contractors then cut away; halving
the widest one may halve a coordinate the equations barely depend on.  The choice never affects
soundness (both halves are kept); only coordinates at least ``share`` as wide as the widest
compete, so that every coordinate keeps being halved.
"""

from __future__ import annotations

import numba
import numpy as np

from solver.contractors.linearization import tangent
from solver.system import ExpandedSystem, lift_definitions

SHARE = 0.75


def widest(box: np.ndarray, n_split: int) -> int:
    """Index of the widest of the first ``n_split`` variables of a box (lowest on ties)."""
    return int(np.argmax(box[1, :n_split] - box[0, :n_split]))


def largest_smear(system: ExpandedSystem, box: np.ndarray, n_split: int,
                  share: float = SHARE) -> int:
    """Index of the variable of largest smear among the first ``n_split`` of a box (all y
    variables, free in the expanded system) at least ``share`` times as wide as the widest
    (lowest on ties)."""
    return int(_largest_smear(box[0], box[1], system.A, system.definition_order, n_split,
                              share))


@numba.njit(cache=True)
def _largest_smear(lo, hi, A, order, n_split, share):
    """:func:`largest_smear`, compiled: ``T = dx / dq`` at the centre by the chain rule through
    the definitions (other free variables held), then ``A T`` column by column."""
    n = len(lo)
    x = 0.5 * (lo + hi)
    lift_definitions(x, order)
    T = np.zeros((n, n_split))
    for j in range(n_split):
        T[j, j] = 1.0
    tangent(x, order, T)
    w_max = 0.0
    for j in range(n_split):
        w_max = max(w_max, hi[j] - lo[j])
    best, pick = -1.0, 0
    for j in range(n_split):
        w = hi[j] - lo[j]
        if w < share * w_max:
            continue
        sensitivity = 0.0
        for r in range(A.shape[0]):
            derivative = 0.0
            for k in range(n):
                if A[r, k] != 0.0:
                    derivative += A[r, k] * T[k, j]
            sensitivity += abs(derivative)
        if w * sensitivity > best:
            best, pick = w * sensitivity, j
    return pick
