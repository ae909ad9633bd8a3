"""First-order linearization contractor: a preconditioned Jacobi sweep, compiled, box by box.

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
(``solver.interval``; each bound holds whatever the order of its sums), so no solution is lost.
On small boxes this is nearly as tight as the LP shrink at a small fraction of its cost; it lets
most boxes be decided without an LP.
"""

from __future__ import annotations

import numba
import numpy as np

from solver.interval import TINY, maxnum, minnum, pad, pred, succ
from solver.leastsq import min_norm_solve
from solver.system import ExpandedSystem, lift_definitions

PIVOT_TOL = 1e-9
OPS_PER_LEVEL = 4  # rounded operations per definition step of an affine form (at most)


class Linearization:
    """Contract many boxes with the preconditioned first-order linearization."""

    def __init__(self, system: ExpandedSystem):
        self.A = np.ascontiguousarray(system.A, dtype=float)
        self.b = np.ascontiguousarray(system.b, dtype=float)
        self.order = system.definition_order
        self.n_levels = len(system.definition_levels)
        self.free = system.free
        self.defined = np.sort(self.order[:, 0])

    def __call__(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Contract boxes ``lo, hi`` of shape ``(k, n_x)``; return them and a mask of empty ones."""
        lo, hi = np.array(lo, dtype=float), np.array(hi, dtype=float)
        empty = np.zeros(len(lo), dtype=bool)
        _contract(lo, hi, empty, self.A, self.b, self.order, self.n_levels, self.free,
                  self.defined)
        return lo, hi, empty

    def holds_solution(self, lo: np.ndarray, hi: np.ndarray, iterations: int = 2,
                       tol: float = 1e-6) -> np.ndarray:
        """Which boxes hold a point solving every equation to ``tol`` (Newton from the middle).

        Only used to skip an LP that could not empty such a box anyway; a box is never dropped
        or kept on its account.
        """
        solved = np.zeros(len(lo), dtype=bool)
        _holds_solution(np.asarray(lo, float), np.asarray(hi, float), solved, self.A, self.b,
                        self.order, self.free, iterations, tol)
        return solved


@numba.njit(cache=True)
def _forms(mid, rad, big, order, n_levels, free):
    """Affine forms ``x = t0 + T x_F + [ec - er, ec + er]`` of every variable of one box, for
    every ``x`` with ``|x - mid| <= rad`` and ``|x| <= big``; ``er`` includes the proven
    bound of the forms' own rounding errors.

    That bound follows the recurrence with absolute values (``mag`` bounds
    ``|T| big_F + |t0| + |ec| + er`` in exact arithmetic, plus ``TINY`` per step for
    underflow): each definition step costs at most ``OPS_PER_LEVEL`` rounded operations on
    top of the errors of its factors' forms, scaled by ``|m|``.
    """
    n, nf = len(mid), len(free)
    T = np.zeros((n, nf))
    t0, ec, er = np.zeros(n), np.zeros(n), np.zeros(n)
    mag = big.copy()
    floor = 0.0
    for f in range(nf):
        T[free[f], f] = 1.0
        floor += big[free[f]]
    floor = TINY * (floor + OPS_PER_LEVEL)
    tangent(mid, order, T)
    for d in range(len(order)):
        k, i, j = order[d, 0], order[d, 1], order[d, 2]
        if j < 0:
            mi, ri = mid[i], rad[i]
            t0[k] = 2.0 * mi * t0[i] - mi * mi
            ec[k] = 2.0 * mi * ec[i] + 0.5 * (ri * ri)
            er[k] = 2.0 * abs(mi) * er[i] + 0.5 * (ri * ri)
            mag[k] = 2.0 * abs(mi) * mag[i] + mi * mi + ri * ri + floor
        else:
            mi, mj = mid[i], mid[j]
            t0[k] = mj * t0[i] + mi * t0[j] - mi * mj
            ec[k] = mj * ec[i] + mi * ec[j]
            er[k] = abs(mj) * er[i] + abs(mi) * er[j] + rad[i] * rad[j]
            mag[k] = (abs(mj) * mag[i] + abs(mi) * mag[j] + abs(mi * mj) + rad[i] * rad[j]
                      + floor)
    n_ops = OPS_PER_LEVEL * (n_levels + 1)
    for d in range(len(order)):
        k = order[d, 0]
        er[k] += pad(mag[k], n_ops)
    return T, t0, ec, er


@numba.njit(cache=True)
def _radius(lo: float, hi: float, mid: float) -> float:
    """An upper bound of the distance from ``mid`` to either end of ``[lo, hi]``."""
    return max(succ(hi - mid), succ(mid - lo))


@numba.njit(cache=True)
def _preconditioner(M, rad_f):
    """Gauss–Jordan row operations ``P`` that make ``P M`` unit on a set of pivot columns
    (pivots chosen largest first in ``M`` scaled by the free variables' radii)."""
    R, nf = M.shape
    W = M * rad_f.reshape(1, nf)
    P = np.eye(R)
    free_r = np.ones(R, dtype=np.bool_)
    free_c = np.ones(nf, dtype=np.bool_)
    tol = PIVOT_TOL * (1.0 + np.abs(W).max()) if W.size else PIVOT_TOL
    for _ in range(min(R, nf)):
        pr, pc, best = -1, -1, -1.0
        for r in range(R):
            if free_r[r]:
                for c in range(nf):
                    if free_c[c] and abs(W[r, c]) > best:
                        pr, pc, best = r, c, abs(W[r, c])
        if best <= tol:
            break
        piv = W[pr, pc]
        W[pr] /= piv
        P[pr] /= piv
        for r in range(R):
            f = W[r, pc]
            if r != pr and f != 0.0:
                W[r] -= f * W[pr]
                P[r] -= f * P[pr]
        free_r[pr] = False
        free_c[pc] = False
    return P


@numba.njit(cache=True)
def _contract(lo, hi, empty, A, b, order, n_levels, free, defined) -> None:
    """Contract every box of ``lo, hi`` in place; flag the boxes proven empty."""
    n, nf, R = lo.shape[1], len(free), len(b)
    for box in range(lo.shape[0]):
        lb, ub = lo[box], hi[box]
        mid = 0.5 * (lb + ub)
        rad = np.empty(n)
        for v in range(n):
            rad[v] = _radius(lb[v], ub[v], mid[v])
        T, t0, ec, er = _forms(mid, rad, np.maximum(np.abs(lb), np.abs(ub)), order, n_levels,
                               free)
        if R:
            empty[box] = _jacobi(lb, ub, mid, rad, T, t0, ec, er, A, b, free)
        # The affine forms also enclose the defined variables over the narrowed free box.
        f_mid = np.empty(nf)
        f_rad = np.empty(nf)
        for f in range(nf):
            v = free[f]
            f_mid[f] = 0.5 * (lb[v] + ub[v])
            f_rad[f] = _radius(lb[v], ub[v], f_mid[f])
        for k in defined:
            c, w, size = t0[k] + ec[k], er[k], 0.0
            for f in range(nf):
                c += T[k, f] * f_mid[f]
                w += abs(T[k, f]) * f_rad[f]
                size += abs(T[k, f]) * abs(f_mid[f])
            error = pad(abs(t0[k]) + abs(ec[k]) + size + w, nf + 3)
            lb[k] = maxnum(lb[k], pred(c - w - error))
            ub[k] = minnum(ub[k], succ(c + w + error))
        for v in range(n):
            if lb[v] > ub[v]:
                empty[box] = True


@numba.njit(cache=True)
def _jacobi(lb, ub, mid, rad, T, t0, ec, er, A, b, free) -> bool:
    """Narrow the free variables of one box with the preconditioned linear rows, each row
    solved for each variable against the box before the sweep; True if proven empty."""
    n, nf, R = len(lb), len(free), len(b)
    M = np.zeros((R, nf))
    c = b.copy()
    e = np.zeros(R)
    rows = np.abs(b)
    spread = np.zeros(n)
    for v in range(n):
        for f in range(nf):
            spread[v] += abs(T[v, f]) * (abs(mid[free[f]]) + rad[free[f]])
    for r in range(R):
        for v in range(n):
            a = A[r, v]
            if a != 0.0:
                for f in range(nf):
                    M[r, f] += a * T[v, f]
                c[r] -= a * (t0[v] + ec[v])
                rows[r] += abs(a) * (abs(t0[v]) + abs(ec[v]) + er[v] + spread[v])
                e[r] += abs(a) * er[v]
    g = c.copy()
    m_rad = np.zeros(R)
    for r in range(R):
        for f in range(nf):
            g[r] -= M[r, f] * mid[free[f]]
            rows[r] += abs(M[r, f]) * abs(mid[free[f]])
            m_rad[r] += abs(M[r, f]) * rad[free[f]]
    # M (x_F - mid_F) = g - A delta (|delta| <= er) holds for the computed M, c, g up to
    # their rounding errors, bounded through |A| (|T| (|mid_F| + rad_F)) and |M| |mid_F|.
    for r in range(R):
        e[r] += pad(rows[r], n + nf + 4)
    rad_f = np.empty(nf)
    for f in range(nf):
        rad_f[f] = rad[free[f]]
    P = _preconditioner(M, rad_f)
    G = ordered_matmul(P, M)
    d_lo = np.full(nf, -np.inf)
    d_hi = np.full(nf, np.inf)
    proven_empty = False
    for i in range(R):
        q_c = q_r = spill = 0.0
        for r in range(R):
            q_c += P[i, r] * g[r]
            q_r += abs(P[i, r]) * e[r]
            spill += abs(P[i, r]) * (e[r] + abs(g[r]) + m_rad[r])
        q_r += pad(spill, R + 2)
        # Row i: sum_j G_ij d_j in [q_c - q_r, q_c + q_r] with d_j = x_j - mid_j in [-rad_j, rad_j].
        total = 0.0
        for f in range(nf):
            total += abs(G[i, f]) * rad_f[f]
        bound = q_r + total
        if abs(q_c) > succ(bound + pad(bound, nf + 2)):
            proven_empty = True
        pad_bound = pad(bound, nf + 3)
        for f in range(nf):
            G_if = G[i, f]
            if abs(G_if) > PIVOT_TOL:
                slack = succ(bound - abs(G_if) * rad_f[f] + pad_bound)
                centre = q_c / G_if
                width = slack / abs(G_if)
                error = pad(abs(centre) + width, 3)
                c_lo, c_hi = pred(centre - width - error), succ(centre + width + error)
                if c_lo == c_lo:
                    d_lo[f] = max(d_lo[f], c_lo)
                if c_hi == c_hi:
                    d_hi[f] = min(d_hi[f], c_hi)
    for f in range(nf):
        v = free[f]
        lb[v] = maxnum(lb[v], pred(mid[v] + d_lo[f]))
        ub[v] = minnum(ub[v], succ(mid[v] + d_hi[f]))
    return proven_empty


@numba.njit(cache=True)
def ordered_matmul(X, Y):
    """``X Y`` summed in index order (BLAS would pick its own order)."""
    out = np.zeros((X.shape[0], Y.shape[1]))
    for r in range(X.shape[0]):
        for k in range(X.shape[1]):
            if X[r, k] != 0.0:
                for c in range(Y.shape[1]):
                    out[r, c] += X[r, k] * Y[k, c]
    return out


@numba.njit(cache=True)
def ordered_matvec(X, v):
    """``X v`` summed in index order."""
    out = np.zeros(X.shape[0])
    for r in range(X.shape[0]):
        for k in range(X.shape[1]):
            out[r] += X[r, k] * v[k]
    return out


@numba.njit(cache=True)
def tangent(x, order, T) -> None:
    """Fill the rows of the defined variables of ``T = dx / dx_F`` at ``x`` (in order; the
    rows of the free variables hold the identity)."""
    for d in range(len(order)):
        t, i, j = order[d, 0], order[d, 1], order[d, 2]
        for f in range(T.shape[1]):
            T[t, f] = 2.0 * x[i] * T[i, f] if j < 0 else x[j] * T[i, f] + x[i] * T[j, f]


@numba.njit(cache=True)
def _holds_solution(lo, hi, solved, A, b, order, free, iterations, tol) -> None:
    """Newton from each box's middle (minimal-norm Gauss–Newton steps); flag the
    boxes whose end point lies in the box (to ``tol``) and solves every equation to ``tol``."""
    n, nf = lo.shape[1], len(free)
    T = np.zeros((n, nf))
    for f in range(nf):
        T[free[f], f] = 1.0
    for box in range(lo.shape[0]):
        x = 0.5 * (lo[box] + hi[box])
        lift_definitions(x, order)
        scale = np.empty(nf)
        for f in range(nf):
            scale[f] = hi[box, free[f]] - lo[box, free[f]]
        for _ in range(iterations):
            tangent(x, order, T)
            MD = ordered_matmul(A, T) * scale.reshape(1, nf)
            step = min_norm_solve(MD, b - ordered_matvec(A, x))
            for f in range(nf):
                x[free[f]] += scale[f] * step[f]
            lift_definitions(x, order)
        residual = np.abs(b - ordered_matvec(A, x))
        inside = np.all((x >= lo[box] - tol) & (x <= hi[box] + tol))
        solved[box] = inside and (len(b) == 0 or residual.max() < tol)
