"""The Weyl contractor: drop boxes of a kernel system on which a kernel matrix keeps full rank.

A box of ``Phi = 0`` plus ``M(q)^T xi = 0`` (or ``M(q) xi = 0``), ``|xi| = 1``, holds no solution
when ``M`` has a trivial kernel at every ``q`` of the box; the Weyl bound of
``solver.certificates`` proves that from an interval enclosure of ``M`` over the box's model
coordinates, for a whole batch of boxes at once.  Cheap next to an LP, and complete: it only
ever drops a box that provably holds no solution.
"""

from __future__ import annotations

import numpy as np

from solver.certificates import weyl_margin


class WeylContractor:
    """Which boxes of a batch are proven empty by a full-rank certificate of a kernel matrix."""

    def __init__(self, model, kernels):
        """``kernels``: the :class:`solver.model.Kernel` conditions of the system."""
        self.model = model
        self.kernels = tuple((k.matrix, k.side) for k in kernels)

    def __call__(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """A mask of the boxes ``lo, hi`` of shape ``(k, n_x)`` that hold no solution."""
        empty = np.zeros(len(lo), dtype=bool)
        if not self.kernels or not len(lo):
            return empty
        n_q = self.model.n_q
        q_lo, q_hi = lo[:, :n_q], hi[:, :n_q]
        L0 = self.model.L_at(0.5 * (q_lo + q_hi))
        L_lo, L_hi = self.model.L_interval(q_lo, q_hi)
        sub = self.model.submatrix
        for matrix, side in self.kernels:
            empty |= weyl_margin(sub(matrix, L0), sub(matrix, L_lo), sub(matrix, L_hi), side) > 0
        return empty
