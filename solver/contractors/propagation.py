"""Interval constraint propagation (HC4-style) over the expanded form, vectorised over boxes.

Every bound it computes is a proven enclosure (``solver.interval``): a row's sum of ``n`` terms
by its error bound ``gamma(n + 3)`` relative to the row's magnitudes, products, quotients and
square roots (one correctly rounded operation each) by one ulp outward, so floating-point
rounding can never cut off a true solution (docs/theory.md §7, README "What is proven").  A
candidate bound that came out NaN narrows nothing.
"""

from __future__ import annotations

import numpy as np

from solver.interval import intersect, mul, outward, sqrt_down, sqrt_up, widen
from solver.system import ExpandedSystem


class Propagation:
    """Contract many boxes at once with the linear rows and the square/product definitions."""

    def __init__(self, system: ExpandedSystem, max_rounds: int = 12, ratio: float = 0.02):
        rows, cols = np.nonzero(system.A)
        self.rows, self.cols, self.vals = rows, cols, system.A[rows, cols]
        self.b_nz = system.b[rows]
        self.row_starts = np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]]) if len(rows) else rows
        self.row_of = np.zeros(system.A.shape[0], dtype=int)
        self.row_of[np.unique(rows)] = np.arange(len(self.row_starts))
        # A row's bound on one variable: n products, a sum of n terms, two subtractions.
        self.row_ops = int(np.bincount(rows).max(initial=0)) + 3
        self.lin_scatter = _Scatter(cols)
        self.squares = system.squares
        self.products = system.products
        if len(system.products):
            self.div_scatter = _Scatter(np.concatenate([system.products[:, 1],
                                                        system.products[:, 2]]))
        self.max_rounds = max_rounds
        self.ratio = ratio

    def __call__(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Contract boxes ``lo, hi`` of shape ``(k, n_x)``; return them and a mask of empty ones.

        Each box runs its own rounds until it stops gaining, so a box's result never depends on
        the other boxes of the batch.
        """
        lo, hi = lo.copy(), hi.copy()
        empty = np.zeros(len(lo), dtype=bool)
        active = np.ones(len(lo), dtype=bool)
        for _ in range(self.max_rounds):
            (idx,) = np.nonzero(active)
            if not len(idx):
                break
            a, b = lo[idx], hi[idx]
            w0 = b - a
            self._linear(a, b)
            self._squares(a, b)
            self._products(a, b)
            lo[idx], hi[idx] = a, b
            empty[idx] |= np.any(a > b, axis=1)
            w1 = b - a
            with np.errstate(over="ignore"):  # an emptied subnormal width: inf gain, inactive
                gain = np.where(w0 > 0, (w0 - w1) / np.where(w0 > 0, w0, 1.0), 0.0).max(axis=1)
            active[idx] = ~empty[idx] & (gain >= self.ratio)
        return lo, hi, empty

    def _row_sums(self, terms: np.ndarray) -> np.ndarray:
        """Per-row sums of per-nonzero terms, summed in a fixed order.

        (A BLAS product would pick its summation order by batch size, and a box's bounds would
        then depend on its batch mates.)
        """
        return np.add.reduceat(terms, self.row_starts, axis=1)[:, self.row_of]

    def _linear(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """Narrow every variable with every linear row ``sum_j a_j x_j = b``."""
        if not len(self.vals):
            return
        a = self.vals
        p, q = a * lo[:, self.cols], a * hi[:, self.cols]
        t_lo, t_hi = np.minimum(p, q), np.maximum(p, q)
        s_lo, s_hi = self._row_sums(t_lo), self._row_sums(t_hi)
        mag = self._row_sums(np.abs(t_lo) + np.abs(t_hi))
        rest_lo = s_lo[:, self.rows] - t_lo
        rest_hi = s_hi[:, self.rows] - t_hi
        r_lo, r_hi = outward(self.b_nz - rest_hi, self.b_nz - rest_lo,
                             np.abs(self.b_nz) + mag[:, self.rows], self.row_ops)
        u, v = r_lo / a, r_hi / a
        self.lin_scatter.narrow(lo, hi, *widen(np.minimum(u, v), np.maximum(u, v)))

    def _squares(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """Narrow both sides of every ``x_k = x_i**2``."""
        if not len(self.squares):
            return
        k, i = self.squares[:, 0], self.squares[:, 1]
        a, b = lo[:, i], hi[:, i]
        sq_lo = np.where(a > 0, a * a, np.where(b < 0, b * b, 0.0))
        sq_hi = np.maximum(a * a, b * b)
        sq_lo, sq_hi = widen(sq_lo, sq_hi)
        lo[:, k], hi[:, k] = intersect(lo[:, k], hi[:, k], np.maximum(sq_lo, 0.0), sq_hi)
        r_hi = sqrt_up(hi[:, k])
        r_lo = sqrt_down(lo[:, k])
        a = np.maximum(a, -r_hi)
        b = np.minimum(b, r_hi)
        a = np.where((a > -r_lo) & (r_lo > 0), np.maximum(a, r_lo), a)
        b = np.where((b < r_lo) & (r_lo > 0), np.minimum(b, -r_lo), b)
        lo[:, i] = a
        hi[:, i] = b

    def _products(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """Narrow all three variables of every ``x_k = x_i * x_j``."""
        if not len(self.products):
            return
        k, i, j = self.products[:, 0], self.products[:, 1], self.products[:, 2]
        p_lo, p_hi = mul(lo[:, i], hi[:, i], lo[:, j], hi[:, j])
        lo[:, k], hi[:, k] = intersect(lo[:, k], hi[:, k], p_lo, p_hi)
        den = np.concatenate([j, i])
        kk = np.concatenate([k, k])
        d_lo, d_hi = lo[:, den], hi[:, den]
        ok = (d_lo > 0) | (d_hi < 0)
        with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
            inv_lo, inv_hi = widen(1.0 / np.where(ok, d_hi, 1.0), 1.0 / np.where(ok, d_lo, 1.0))
            q_lo, q_hi = mul(lo[:, kk], hi[:, kk], inv_lo, inv_hi)
        self.div_scatter.narrow(lo, hi, np.where(ok, q_lo, -np.inf), np.where(ok, q_hi, np.inf))


class _Scatter:
    """Intersect many candidate intervals into their target variables (a grouped max/min)."""

    def __init__(self, targets: np.ndarray):
        self.order = np.argsort(targets, kind="stable")
        sorted_targets = targets[self.order]
        self.starts = np.flatnonzero(np.r_[True, sorted_targets[1:] != sorted_targets[:-1]])
        self.targets = sorted_targets[self.starts]

    def narrow(self, lo: np.ndarray, hi: np.ndarray, c_lo: np.ndarray, c_hi: np.ndarray) -> None:
        """``lo[:, t] = max(lo[:, t], c_lo of t)`` and the same with min for ``hi`` (NaN
        candidates ignored)."""
        if not len(self.order):
            return
        best_lo = np.fmax.reduceat(c_lo[:, self.order], self.starts, axis=1)
        best_hi = np.fmin.reduceat(c_hi[:, self.order], self.starts, axis=1)
        t = self.targets
        lo[:, t], hi[:, t] = intersect(lo[:, t], hi[:, t], best_lo, best_hi)
