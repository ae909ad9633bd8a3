"""First-order linearization contractor, preconditioned Gauss–Seidel, vectorised over boxes.

Around the box midpoint ``m`` (radius ``r``) every definition is linear up to a bounded error:
``x_k - 2 m_i x_i + m_i**2 = (x_i - m_i)**2`` lies in ``[0, r_i**2]`` and
``x_k - m_j x_i - m_i x_j + m_i m_j = (x_i - m_i)(x_j - m_j)`` in ``[-r_i r_j, r_i r_j]``.  With the
linear rows this gives an interval linear system ``M (x - m) in g + E``.  Multiplying it by a
preconditioner ``P`` (Gauss–Jordan on ``M`` with pivots weighted by the variables' radii) and
solving each preconditioned row for its variables narrows the box; every step is an interval
enclosure with outward rounding, so no solution is lost.  On small boxes this is as tight as the
LP shrink at a small fraction of its cost: it is what lets most boxes be decided without an LP.
"""

from __future__ import annotations

import numpy as np

from solver.system import ExpandedSystem

EPS = 1e-11
PIVOT_TOL = 1e-9


class Linearization:
    """Contract many boxes at once with the preconditioned first-order linearization."""

    def __init__(self, system: ExpandedSystem):
        self.A = system.A
        self.b = system.b
        self.squares = system.squares
        self.products = system.products
        self.n = system.n_x
        m, ns, npr = len(system.A), len(system.squares), len(system.products)
        self.rows = m + ns + npr
        self.sq_rows = m + np.arange(ns)
        self.pr_rows = m + ns + np.arange(npr)

    def _system(self, mid: np.ndarray, rad: np.ndarray):
        """The linearized system ``M d in g_c + [-e_r, e_r]`` per box (``d = x - mid``)."""
        k = len(mid)
        M = np.zeros((k, self.rows, self.n))
        c = np.zeros((k, self.rows))
        e_c = np.zeros((k, self.rows))
        e_r = np.zeros((k, self.rows))
        m_lin = len(self.A)
        M[:, :m_lin] = self.A
        c[:, :m_lin] = self.b
        if len(self.squares):
            kk, i = self.squares[:, 0], self.squares[:, 1]
            rr = self.sq_rows
            M[:, rr, kk] = 1.0
            M[:, rr, i] -= 2.0 * mid[:, i]
            c[:, rr] = -mid[:, i] ** 2
            e_c[:, rr] = 0.5 * rad[:, i] ** 2
            e_r[:, rr] = 0.5 * rad[:, i] ** 2
        if len(self.products):
            kk, i, j = self.products[:, 0], self.products[:, 1], self.products[:, 2]
            rr = self.pr_rows
            M[:, rr, kk] = 1.0
            M[:, rr, i] -= mid[:, j]
            M[:, rr, j] -= mid[:, i]
            c[:, rr] = -mid[:, i] * mid[:, j]
            e_r[:, rr] = rad[:, i] * rad[:, j]
        g = c - np.einsum("krn,kn->kr", M, mid)
        scale = np.abs(c) + np.einsum("krn,kn->kr", np.abs(M), np.abs(mid))
        return M, g + e_c, e_r + EPS * (1.0 + scale)

    def _preconditioner(self, M: np.ndarray, rad: np.ndarray) -> np.ndarray:
        """Gauss–Jordan row operations ``P`` that make ``P M`` unit on a set of pivot columns."""
        k, R, n = M.shape
        W = M * rad[:, None, :]
        P = np.broadcast_to(np.eye(R), (k, R, R)).copy()
        free_r = np.ones((k, R), dtype=bool)
        free_c = np.ones((k, n), dtype=bool)
        ar = np.arange(k)
        tol = PIVOT_TOL * (1.0 + np.abs(W).max(axis=(1, 2)))
        for _ in range(min(R, n)):
            score = np.abs(W) * free_r[:, :, None] * free_c[:, None, :]
            flat = score.reshape(k, -1).argmax(axis=1)
            pr, pc = np.divmod(flat, n)
            piv = W[ar, pr, pc]
            live = np.abs(piv) > tol
            if not live.any():
                break
            piv = np.where(live, piv, 1.0)
            W[ar, pr] /= piv[:, None]
            P[ar, pr] /= piv[:, None]
            f = np.where(live[:, None], W[ar, :, pc], 0.0)
            f[ar, pr] = 0.0
            W -= f[:, :, None] * W[ar, pr][:, None, :]
            P -= f[:, :, None] * P[ar, pr][:, None, :]
            free_r[ar, pr] &= ~live
            free_c[ar, pc] &= ~live
        return P

    def __call__(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Contract boxes ``lo, hi`` of shape ``(k, n_x)``; return them and a mask of empty ones."""
        mid = 0.5 * (lo + hi)
        rad = 0.5 * (hi - lo)
        M, g, e = self._system(mid, rad)
        P = self._preconditioner(M, rad)
        G = np.einsum("kij,kjn->kin", P, M)
        absP = np.abs(P)
        q_c = np.einsum("kij,kj->ki", P, g)
        q_r = np.einsum("kij,kj->ki", absP, e)
        mag = np.abs(g) + np.einsum("krn,kn->kr", np.abs(M), rad)
        q_r += EPS * (1.0 + np.einsum("kij,kj->ki", absP, mag))
        # Row i: sum_j G_ij d_j in [q_c - q_r, q_c + q_r], d_j in [-rad_j, rad_j].
        t = np.abs(G) * rad[:, None, :]
        total = t.sum(axis=2)
        rest = total[:, :, None] - t
        slack = (q_r[:, :, None] + rest) * (1.0 + EPS) + EPS
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / G
            c = q_c[:, :, None] * inv
            w = slack * np.abs(inv)
            usable = np.abs(G) > PIVOT_TOL
            d_lo = np.where(usable, c - w, -np.inf).max(axis=1)
            d_hi = np.where(usable, c + w, np.inf).min(axis=1)
        pad = EPS * (1.0 + np.abs(mid))
        new_lo = np.maximum(lo, mid + d_lo - pad)
        new_hi = np.minimum(hi, mid + d_hi + pad)
        empty = np.any(new_lo > new_hi, axis=1) | np.any(
            np.abs(q_c) > q_r + total + EPS * (1.0 + np.abs(q_c)), axis=1
        )
        return new_lo, new_hi, empty
