"""The kernel contractor: what the Weyl bound says about a kernel system over a box.

For a box of ``Phi = 0`` plus ``A(q) xi = 0, |xi| = 1`` (``A = M^T`` for a left kernel of a
matrix ``M``, ``A = M`` for a right one), take the matrix ``A0 = A(q0)`` at the centre of the
box's model coordinates and the entrywise bound ``D`` of ``A(q) - A0`` over the box (from the
interval enclosure of L), so ``||A(q) - A0||_2 <= delta = ||D||_2``.  With the singular values
``s_1 >= ... >= s_k`` of ``A0`` (``k`` the length of xi) and ``v`` its last right singular vector:

* ``s_k > delta``: ``A(q)`` has full column rank on the whole box, no xi exists, the box is
  empty (Weyl; docs/theory.md §7);
* otherwise every solution xi satisfies ``||A0 xi|| <= delta``, hence
  ``||xi - c v|| <= rho = delta / s_(k-1)`` for some ``|c| <= 1``: xi lies in a tube of radius
  rho around the line of ``v``, and the half-space ``d . xi >= 0`` of the system picks the sign
  of ``c`` when ``rho`` is small.  The tube's bounding box narrows the xi variables.

The SVD's own rounding is covered by ``RELATIVE_MARGIN * s_1`` on every singular value and on
the angle of ``v`` (as in ``solver.certificates``); the narrowed bounds are widened by the
rounding of ``c v_i`` and one ulp (``solver.interval``).  Cheap next to an LP, and complete: it
removes only what holds no solution.
"""

from __future__ import annotations

import numpy as np

from solver.certificates import RELATIVE_MARGIN
from solver.interval import widen
from solver.system import ExpandedSystem

ROUNDING = 1e-12


class KernelContractor:
    """Empty or narrow, for a batch of boxes, the kernel vectors of a kernel system."""

    def __init__(self, model, system: ExpandedSystem):
        self.model = model
        self.kernels = []
        for kernel in system.kernels:
            index = system.xi_index[kernel.name]
            self.kernels.append((kernel.matrix, kernel.side, index,
                                 _half_space(system, kernel.name, index)))

    def __call__(self, lo: np.ndarray, hi: np.ndarray):
        """Contract boxes ``lo, hi`` of shape ``(k, n_x)``; return them and a mask of the boxes
        proven empty.

        One box at a time: the matrix products of the enclosures and the SVDs round a batch
        differently from a single box (BLAS picks its summation order by the batch's shape),
        and a box's result must not depend on its batch mates (a service job's boxes equal the
        CLI's).
        """
        parts = [self._contract(lo[k : k + 1], hi[k : k + 1]) for k in range(len(lo))]
        if not parts:
            return lo.copy(), hi.copy(), np.zeros(0, dtype=bool)
        return tuple(np.concatenate(p) for p in zip(*parts, strict=True))

    def _contract(self, lo: np.ndarray, hi: np.ndarray):
        """The contraction of a batch (here: of one box)."""
        lo, hi = lo.copy(), hi.copy()
        empty = np.zeros(len(lo), dtype=bool)
        if not self.kernels or not len(lo):
            return lo, hi, empty
        n_q = self.model.n_q
        q_lo, q_hi = lo[:, :n_q], hi[:, :n_q]
        L0 = self.model.L_at(0.5 * (q_lo + q_hi))
        L_lo, L_hi = self.model.L_interval(q_lo, q_hi)
        for matrix, side, index, d in self.kernels:
            A0, A_lo, A_hi = (self.model.submatrix(matrix, L) for L in (L0, L_lo, L_hi))
            if side == "left":
                A0, A_lo, A_hi = (np.swapaxes(A, -1, -2) for A in (A0, A_lo, A_hi))
            t_lo, t_hi, none = _tube(A0, np.maximum(A_hi - A0, A0 - A_lo), d)
            lo[:, index] = np.maximum(lo[:, index], t_lo)
            hi[:, index] = np.minimum(hi[:, index], t_hi)
            empty |= none
        return lo, hi, empty | np.any(lo > hi, axis=1)


def _half_space(system: ExpandedSystem, name: str, index: np.ndarray) -> np.ndarray | None:
    """The direction ``d`` of the system's half-space ``d . xi >= 0`` for kernel ``name``
    (``None`` when the system keeps both signs)."""
    slack = f"slack({name})"
    if slack not in system.names:
        return None
    k = system.names.index(slack)
    row = int(np.flatnonzero(system.A[:, k])[0])
    # sum_i a_i xi_i + a_s s = 0 with s >= 0, so -sign(a_s) (a . xi) >= 0
    return -np.sign(system.A[row, k]) * system.A[row, index]


def _tube(A0: np.ndarray, D: np.ndarray, d: np.ndarray | None):
    """Bounds of every unit xi with ``||A0 xi|| <= ||D||_2`` (batched), and which boxes have
    none (``A0`` keeps full column rank against the perturbation)."""
    batch, (m, k) = A0.shape[:-2], A0.shape[-2:]
    finite = np.all(np.isfinite(D), axis=(-2, -1)) & np.all(np.isfinite(A0), axis=(-2, -1))
    A0 = np.where(finite[..., None, None], A0, 0.0)
    D = np.where(finite[..., None, None], D, 0.0)
    _, s, Vh = np.linalg.svd(A0, full_matrices=True)
    # the SVD margin and perturbation bound of solver.certificates.weyl_margin, so that
    # ``last - delta > 0`` is exactly its certificate (computed here from the same SVD)
    margin = RELATIVE_MARGIN * np.maximum(1.0, s[..., 0])
    delta = np.linalg.norm(D, 2, axis=(-2, -1)) * (1.0 + RELATIVE_MARGIN) + margin
    last = s[..., k - 1] if m >= k else np.zeros(batch)
    none = finite & (last - delta > 0)
    second = s[..., k - 2] if k >= 2 and min(m, k) >= k - 1 else np.zeros(batch)
    v = Vh[..., k - 1, :]
    # the computed v is within RELATIVE_MARGIN s_1 / gap of the exact singular vector
    gap = second - last - 2 * margin
    with np.errstate(divide="ignore", invalid="ignore"):
        rho = np.where((second - margin > 0) & (gap > 0),
                       delta / (second - margin) + margin / gap, np.inf)
    rho = np.where(finite, rho, np.inf) + ROUNDING
    c_min = np.sqrt(np.maximum(0.0, 1.0 - rho**2))
    t_lo = -np.abs(v) - rho[..., None]
    t_hi = np.abs(v) + rho[..., None]
    if d is not None:
        along = v @ d
        signed = c_min * np.abs(along) > rho * np.linalg.norm(d)
        sv = np.sign(along)[..., None] * v
        lo_s = np.minimum(c_min[..., None] * sv, sv) - rho[..., None]
        hi_s = np.maximum(c_min[..., None] * sv, sv) + rho[..., None]
        t_lo = np.where(signed[..., None], lo_s, t_lo)
        t_hi = np.where(signed[..., None], hi_s, t_hi)
    t_lo, t_hi = widen(t_lo, t_hi, ROUNDING)
    return np.where(np.isfinite(t_lo), t_lo, -np.inf), np.where(np.isfinite(t_hi), t_hi,
                                                                np.inf), none
