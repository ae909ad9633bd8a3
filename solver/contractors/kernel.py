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

import numba
import numpy as np

from solver.certificates import RELATIVE_MARGIN
from solver.interval import pred, succ
from solver.system import ExpandedSystem

ROUNDING = 1e-12


class KernelContractor:
    """Empty or narrow, for a batch of boxes, the kernel vectors of a kernel system."""

    def __init__(self, model, system: ExpandedSystem):
        self.model = model
        self.kernels = []
        for kernel in system.kernels:
            index = system.xi_index[kernel.name]
            d = _half_space(system, kernel.name, index)
            self.kernels.append((np.asarray(model.column_indices(kernel.matrix), np.int64),
                                 kernel.side == "left", np.asarray(index, np.int64),
                                 np.zeros(len(index)) if d is None else d, d is not None))

    def __call__(self, lo: np.ndarray, hi: np.ndarray):
        """Contract boxes ``lo, hi`` of shape ``(k, n_x)``; return them and a mask of the boxes
        proven empty (each box on its own: its result does not depend on its batch mates)."""
        lo, hi = np.array(lo, dtype=float), np.array(hi, dtype=float)
        empty = np.zeros(len(lo), dtype=bool)
        if not self.kernels or not len(lo):
            return lo, hi, empty
        n_q = self.model.n_q
        q_lo, q_hi = lo[:, :n_q], hi[:, :n_q]
        L0 = self.model.L_at(0.5 * (q_lo + q_hi))
        L_lo, L_hi = self.model.L_interval(q_lo, q_hi)
        for columns, left, index, d, signed in self.kernels:
            _contract(L0, L_lo, L_hi, columns, left, index, d, signed, lo, hi, empty)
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


@numba.njit(cache=True)
def _contract(L0, L_lo, L_hi, columns, left, index, d, signed, lo, hi, empty) -> None:
    """Narrow the kernel vector at ``index`` of every box to its tube (:func:`_tube`), in
    place; flag the boxes the Weyl bound empties."""
    for k in range(len(lo)):
        A0, A_lo, A_hi = L0[k][:, columns], L_lo[k][:, columns], L_hi[k][:, columns]
        if left:
            A0, A_lo, A_hi = A0.T, A_lo.T, A_hi.T
        t_lo, t_hi, none = _tube(np.ascontiguousarray(A0),
                                 np.maximum(A_hi - A0, A0 - A_lo), d, signed)
        empty[k] |= none
        for i in range(len(index)):
            lo[k, index[i]] = max(lo[k, index[i]], t_lo[i])
            hi[k, index[i]] = min(hi[k, index[i]], t_hi[i])


@numba.njit(cache=True)
def _tube(A0, D, d, signed):
    """Bounds of every unit xi with ``||A0 xi|| <= ||D||_2``, and whether there is none
    (``A0`` keeps full column rank against the perturbation); ``d`` the half-space's direction
    when ``signed``."""
    m, k = A0.shape
    t_lo, t_hi = np.full(k, -np.inf), np.full(k, np.inf)
    if not (np.all(np.isfinite(D)) and np.all(np.isfinite(A0))):
        return t_lo, t_hi, False
    _, s, Vh = np.linalg.svd(A0, True)
    # the SVD margin and perturbation bound of solver.certificates.weyl_margin, so that
    # ``last - delta > 0`` is exactly its certificate (computed here from the same SVD)
    margin = RELATIVE_MARGIN * max(1.0, s[0]) if len(s) else RELATIVE_MARGIN
    norm = np.linalg.svd(np.ascontiguousarray(D), False)[1][0] if D.size else 0.0
    delta = norm * (1.0 + RELATIVE_MARGIN) + margin
    last = s[k - 1] if m >= k else 0.0
    if last - delta > 0:
        return t_lo, t_hi, True
    second = s[k - 2] if k >= 2 and min(m, k) >= k - 1 else 0.0
    v = Vh[k - 1]
    # the computed v is within RELATIVE_MARGIN s_1 / gap of the exact singular vector
    gap = second - last - 2 * margin
    rho = delta / (second - margin) + margin / gap if second - margin > 0 and gap > 0 else np.inf
    rho += ROUNDING
    c_min = np.sqrt(max(0.0, 1.0 - rho**2))
    along, norm_d = 0.0, 0.0
    for i in range(k):
        along += v[i] * d[i]
        norm_d += d[i] * d[i]
    flip = signed and c_min * abs(along) > rho * np.sqrt(norm_d)
    for i in range(k):
        if flip:
            sv = np.sign(along) * v[i]
            low, high = min(c_min * sv, sv) - rho, max(c_min * sv, sv) + rho
        else:
            low, high = -abs(v[i]) - rho, abs(v[i]) + rho
        low, high = pred(low - ROUNDING), succ(high + ROUNDING)
        t_lo[i] = low if np.isfinite(low) else -np.inf
        t_hi[i] = high if np.isfinite(high) else np.inf
    return t_lo, t_hi, False
