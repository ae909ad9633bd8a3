"""Which variable to bisect a box on: the widest, or the one of largest smear.

The smear of a model coordinate ``q_j`` over a box is its width times a bound on how fast the
system's equations move with it anywhere in the box: ``w_j sum_r sum_k |A_rk| D_k``, where
``D_k`` bounds ``|dx_k / dq_j|`` over the box through the definitions (1 for ``q_j`` itself and
0 for the other free variables; ``2 |x_a| D_a`` for ``x_k = x_a**2`` and ``|x_b| D_a +
|x_a| D_b`` for ``x_k = x_a x_b``, each ``|x|`` the largest magnitude of the variable in the
box).  Halving the coordinate of largest smear halves the most variation of the equations over
the box, which is what the contractors then cut away; halving the widest one may halve a
coordinate the equations barely depend on.  The choice never affects soundness (both halves are
kept); only coordinates at least ``share`` as wide as the widest compete, so that every
coordinate keeps being halved.
"""

from __future__ import annotations

import numba
import numpy as np

from solver.system import ExpandedSystem

SHARE = 0.5


def widest(box: np.ndarray, n_split: int) -> int:
    """Index of the widest of the first ``n_split`` variables of a box (lowest on ties)."""
    return int(np.argmax(box[1, :n_split] - box[0, :n_split]))


def smears(system: ExpandedSystem, box: np.ndarray, n_split: int) -> np.ndarray:
    """The smear of each of the first ``n_split`` variables of a box (y variables, free in the
    expanded system)."""
    return _smears(box[0], box[1], system.A, system.definition_order, n_split)


def largest_smear(system: ExpandedSystem, box: np.ndarray, n_split: int,
                  share: float = SHARE) -> int:
    """Index of the variable of largest smear among the first ``n_split`` of a box at least
    ``share`` times as wide as the widest (lowest on ties)."""
    widths = box[1, :n_split] - box[0, :n_split]
    smear = np.where(widths >= share * widths.max(), smears(system, box, n_split), -1.0)
    return int(np.argmax(smear))


@numba.njit(cache=True)
def _smears(lo, hi, A, order, n_split):
    """:func:`smears`, compiled: the bounds ``D`` in definition order, then
    ``w_j sum_k (sum_r |A_rk|) D_kj``."""
    n = len(lo)
    size = np.maximum(np.abs(lo), np.abs(hi))
    D = np.zeros((n, n_split))
    for j in range(n_split):
        D[j, j] = 1.0
    for d in range(len(order)):
        t, i, k = order[d, 0], order[d, 1], order[d, 2]
        for j in range(n_split):
            D[t, j] = 2.0 * size[i] * D[i, j] if k < 0 else size[k] * D[i, j] + size[i] * D[k, j]
    weight = np.zeros(n)  # sum_r |A_rk|
    for r in range(A.shape[0]):
        for k in range(n):
            weight[k] += abs(A[r, k])
    smear = np.zeros(n_split)
    for j in range(n_split):
        for k in range(n):
            smear[j] += weight[k] * D[k, j]
        smear[j] *= hi[j] - lo[j]
    return smear
