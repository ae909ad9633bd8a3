"""First-order linearization contractor: a preconditioned Jacobi sweep, vectorised over boxes.

Around the box midpoint ``m`` (radius ``r``) every definition is affine up to a bounded error:
``x_i**2 = 2 m_i x_i - m_i**2 + e`` with ``e = (x_i - m_i)**2`` in ``[0, r_i**2]``, and
``x_i x_j = m_j x_i + m_i x_j - m_i m_j + e`` with ``e`` in ``[-r_i r_j, r_i r_j]``.
Substituting the definitions (in dependency order) expresses every square/product variable as
an affine form of the *free* variables (those no definition defines: y variables and slacks)
plus an interval, and turns ``A x = b`` into an interval linear system
``M (x_F - m_F) in g + [-e, e]``.  Multiplying it by a preconditioner ``P`` (Gauss–Jordan with
pivots weighted by the variables' radii) and solving each preconditioned row for each of its
variables, every row against the box as it was before the sweep (a Jacobi sweep), narrows the
box.  Every step is an interval enclosure with a proven rounding-error bound
(``solver.interval``), so no solution is lost.  On small boxes this is nearly as tight as the LP
shrink at a small fraction of its cost; it lets most boxes be decided without an LP.
"""

from __future__ import annotations

import numpy as np

from solver.interval import TINY, down, intersect, pad, radius, up, widen
from solver.system import ExpandedSystem

PIVOT_TOL = 1e-9
OPS_PER_LEVEL = 4  # rounded operations per definition step of an affine form (at most)


def _matvec(M: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Batched ``M v`` summed in an order fixed by the shapes of one box (not of the batch)."""
    return (M * v[:, None, :]).sum(axis=-1)


def _matmat(P: np.ndarray, M: np.ndarray) -> np.ndarray:
    """Batched ``P M`` with the same batch-independent summation order."""
    return (P[:, :, :, None] * M[:, None, :, :]).sum(axis=2)


def _definition_order(system: ExpandedSystem) -> list[tuple[int, int, int]]:
    """Definitions ``(k, i, j)`` (``j = -1`` for a square) in dependency order, factors first
    (the system's definition waves, flattened)."""
    squares = set(system.squares[:, 0].tolist())
    return [(int(k), int(i), -1 if int(k) in squares else int(j))
            for wave in system.definition_levels for k, i, j in zip(*wave, strict=True)]


class Linearization:
    """Contract many boxes at once with the preconditioned first-order linearization."""

    def __init__(self, system: ExpandedSystem):
        self.A = system.A
        self.b = system.b
        self.order = _definition_order(system)
        self.levels = system.definition_levels
        defined = np.zeros(system.n_x, dtype=bool)
        defined[[d[0] for d in self.order]] = True
        self.free = np.nonzero(~defined)[0]
        self.defined = np.nonzero(defined)[0]

    def _forms(self, mid: np.ndarray, rad: np.ndarray, big: np.ndarray):
        """Affine forms ``x = t0 + T x_F + [ec - er, ec + er]`` of every variable, per box, for
        every ``x`` with ``|x - mid| <= rad`` and ``|x| <= big``; ``er`` includes the proven
        bound of the forms' own rounding errors.

        That bound follows the recurrence with absolute values (``mag`` bounds
        ``|T| big_F + |t0| + |ec| + er`` in exact arithmetic, plus ``TINY`` per step for
        underflow): each definition step costs at most ``OPS_PER_LEVEL`` rounded operations on
        top of the errors of its factors' forms, scaled by ``|m|``.
        """
        kb, n = mid.shape
        nf = len(self.free)
        T = np.zeros((kb, n, nf))
        T[:, self.free, np.arange(nf)] = 1.0
        t0 = np.zeros((kb, n))
        ec = np.zeros((kb, n))
        er = np.zeros((kb, n))
        mag = big.copy()
        floor = TINY * (big[:, self.free].sum(axis=1) + OPS_PER_LEVEL)
        for k, i, j in self.order:
            if j < 0:
                mi, ri = mid[:, i : i + 1], rad[:, i]
                T[:, k] = 2.0 * mi * T[:, i]
                t0[:, k] = 2.0 * mi[:, 0] * t0[:, i] - mi[:, 0] ** 2
                ec[:, k] = 2.0 * mi[:, 0] * ec[:, i] + 0.5 * ri**2
                er[:, k] = 2.0 * np.abs(mi[:, 0]) * er[:, i] + 0.5 * ri**2
                mag[:, k] = 2.0 * np.abs(mi[:, 0]) * mag[:, i] + mi[:, 0] ** 2 + ri**2 + floor
            else:
                mi, mj = mid[:, i], mid[:, j]
                T[:, k] = mj[:, None] * T[:, i] + mi[:, None] * T[:, j]
                t0[:, k] = mj * t0[:, i] + mi * t0[:, j] - mi * mj
                ec[:, k] = mj * ec[:, i] + mi * ec[:, j]
                er[:, k] = (np.abs(mj) * er[:, i] + np.abs(mi) * er[:, j]
                            + rad[:, i] * rad[:, j])
                mag[:, k] = (np.abs(mj) * mag[:, i] + np.abs(mi) * mag[:, j]
                             + np.abs(mi * mj) + rad[:, i] * rad[:, j] + floor)
        D = self.defined
        er[:, D] += pad(mag[:, D], OPS_PER_LEVEL * (len(self.levels) + 1))
        return T, t0, ec, er

    def _lift(self, x: np.ndarray) -> None:
        """Set every defined variable of points ``x`` from its definition, in place."""
        for k, i, j in self.levels:
            x[:, k] = x[:, i] * x[:, j]

    def holds_solution(self, lo: np.ndarray, hi: np.ndarray, iterations: int = 2,
                       tol: float = 1e-6) -> np.ndarray:
        """Which boxes hold a point solving every equation to ``tol`` (Newton from the middle).

        Only used to skip an LP that could not empty such a box anyway; a box is never dropped
        or kept on its account.
        """
        F = self.free
        x = 0.5 * (lo + hi)
        self._lift(x)
        scale = (hi - lo)[:, F]
        A = np.broadcast_to(self.A, (len(x), *self.A.shape))
        zero = np.zeros_like(x)
        for _ in range(iterations):
            T = self._forms(x, zero, np.abs(x))[0]
            MD = _matmat(A, T) * scale[:, None, :]
            r = self.b[None] - _matvec(A, x)
            x[:, F] += scale * _matvec(np.linalg.pinv(MD), r)
            self._lift(x)
        r = self.b[None] - _matvec(A, x)
        inside = np.all((x >= lo - tol) & (x <= hi + tol), axis=1)
        return inside & (np.abs(r).max(axis=1, initial=0.0) < tol)

    @staticmethod
    def _preconditioner(M: np.ndarray, rad: np.ndarray) -> np.ndarray:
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
            pr, pc = np.divmod(score.reshape(k, -1).argmax(axis=1), n)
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
        rad = radius(lo, hi, mid)
        T, t0, ec, er = self._forms(mid, rad, np.maximum(np.abs(lo), np.abs(hi)))
        if len(self.A):
            lo, hi, empty = self._jacobi(lo, hi, mid, rad, T, t0, ec, er)
        else:
            lo, hi, empty = lo.copy(), hi.copy(), np.zeros(len(lo), dtype=bool)
        # The affine forms also enclose the defined variables over the narrowed free box.
        F, D = self.free, self.defined
        f_mid = 0.5 * (lo[:, F] + hi[:, F])
        f_rad = radius(lo[:, F], hi[:, F], f_mid)
        TD, absTD = T[:, D], np.abs(T[:, D])
        c = t0[:, D] + ec[:, D] + _matvec(TD, f_mid)
        w = er[:, D] + _matvec(absTD, f_rad)
        error = pad(np.abs(t0[:, D]) + np.abs(ec[:, D]) + _matvec(absTD, np.abs(f_mid)) + w,
                    len(F) + 3)
        lo[:, D], hi[:, D] = intersect(lo[:, D], hi[:, D], *widen(c - w, c + w, error))
        return lo, hi, empty | np.any(lo > hi, axis=1)

    def _jacobi(self, lo, hi, mid, rad, T, t0, ec, er):
        """Narrow the free variables with the preconditioned linear rows, each row solved for
        each variable against the box before the sweep (a Jacobi sweep)."""
        F = self.free
        A, absA = self.A, np.abs(self.A)
        n, nf, R = A.shape[1], len(F), A.shape[0]
        M = _matmat(np.broadcast_to(A, (len(T), *A.shape)), T)
        absM = np.abs(M)
        c = self.b[None] - _matvec(A[None], t0 + ec)
        g = c - _matvec(M, mid[:, F])
        # M (x_F - mid_F) = g - A delta (|delta| <= er) holds for the computed M, c, g up to
        # their rounding errors, bounded through |A| (|T| (|mid_F| + rad_F)) and |M| |mid_F|.
        spread = _matvec(np.abs(T), np.abs(mid[:, F]) + rad[:, F])
        rows = (np.abs(self.b)[None] + _matvec(absA[None], np.abs(t0) + np.abs(ec) + er + spread)
                + _matvec(absM, np.abs(mid[:, F])))
        e = _matvec(absA[None], er) + pad(rows, n + nf + 4)
        P = self._preconditioner(M, rad[:, F])
        G = _matmat(P, M)
        absP = np.abs(P)
        q_c = _matvec(P, g)
        q_r = _matvec(absP, e) + pad(_matvec(absP, e + np.abs(g) + _matvec(absM, rad[:, F])),
                                     R + 2)
        # Row i: sum_j G_ij d_j in [q_c - q_r, q_c + q_r] with d_j = x_j - mid_j in [-rad_j, rad_j].
        t = np.abs(G) * rad[:, None, F]
        total = t.sum(axis=2)
        bound = q_r + total
        slack = up(bound[:, :, None] - t + pad(bound, nf + 3)[:, :, None])
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            usable = np.abs(G) > PIVOT_TOL
            centre = q_c[:, :, None] / G
            width = slack / np.abs(G)
            c_lo, c_hi = widen(centre - width, centre + width, pad(np.abs(centre) + width, 3))
            d_lo = np.fmax.reduce(np.where(usable, c_lo, -np.inf), axis=1)
            d_hi = np.fmin.reduce(np.where(usable, c_hi, np.inf), axis=1)
        lo, hi = lo.copy(), hi.copy()
        lo[:, F], hi[:, F] = intersect(lo[:, F], hi[:, F], down(mid[:, F] + d_lo),
                                       up(mid[:, F] + d_hi))
        empty = np.any(np.abs(q_c) > up(bound + pad(bound, nf + 2)), axis=1)
        return lo, hi, empty
