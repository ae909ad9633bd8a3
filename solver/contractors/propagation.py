"""Interval constraint propagation (HC4-style) over the expanded form, compiled, box by box.

Every bound it computes is a proven enclosure (``solver.interval``): a row's sum of ``n`` terms
by its error bound ``gamma(n + 3)`` relative to the row's magnitudes, products, quotients and
square roots (one correctly rounded operation each) by one ulp outward, so floating-point
rounding can never cut off a true solution (docs/theory.md §7, README "What is proven").  A
candidate bound that came out NaN narrows nothing.

A round narrows with every linear row (all rows against the box as the round found it), then
with every square ``x_k = x_i**2``, then with every product ``x_k = x_i x_j`` (the products'
``x_k`` first, then ``x_i = x_k / x_j`` and ``x_j = x_k / x_i``); a box runs rounds until the
widest relative gain of a round falls under ``ratio``.  Each box is contracted on its own, so its
result never depends on the other boxes of a batch.
"""

from __future__ import annotations

import numba
import numpy as np

from solver.interval import TINY, gamma, maxnum, minnum, pred, succ
from solver.system import ExpandedSystem


class Propagation:
    """Contract many boxes at once with the linear rows and the square/product definitions."""

    def __init__(self, system: ExpandedSystem, max_rounds: int = 12, ratio: float = 0.02):
        rows, cols = np.nonzero(system.A)
        counts = np.bincount(rows, minlength=system.A.shape[0])
        self.row_end = np.cumsum(counts)
        self.row_start = self.row_end - counts
        self.cols, self.vals = np.ascontiguousarray(cols), system.A[rows, cols]
        self.b = system.b.astype(float)
        # A row's bound on one variable: n products, a sum of n terms, two subtractions.
        row_ops = int(counts.max(initial=0)) + 3
        self.row_pad = (gamma(row_ops), row_ops * TINY)
        self.squares = system.squares.reshape(-1, 2).astype(np.int64)
        self.products = system.products.reshape(-1, 3).astype(np.int64)
        self.max_rounds = max_rounds
        self.ratio = ratio

    def __call__(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Contract boxes ``lo, hi`` of shape ``(k, n_x)``; return them and a mask of empty ones."""
        lo, hi = np.array(lo, dtype=float), np.array(hi, dtype=float)
        empty = np.zeros(len(lo), dtype=bool)
        _propagate(lo, hi, empty, self.row_start, self.row_end, self.cols, self.vals, self.b,
                   self.row_pad[0], self.row_pad[1], self.squares, self.products,
                   self.max_rounds, self.ratio)
        return lo, hi, empty


@numba.njit(cache=True)
def _mul(a: float, b: float, c: float, d: float) -> tuple[float, float]:
    """Proven enclosure of ``[a, b] * [c, d]`` (corner products, one ulp outward); NaN if a
    corner is NaN (``0 * inf``), which then narrows nothing."""
    p1, p2, p3, p4 = a * c, a * d, b * c, b * d
    if p1 != p1 or p2 != p2 or p3 != p3 or p4 != p4:
        return np.nan, np.nan
    return (pred(min(min(p1, p2), min(p3, p4))), succ(max(max(p1, p2), max(p3, p4))))


@numba.njit(cache=True)
def _propagate(lo, hi, empty, row_start, row_end, cols, vals, b, pad_rel, pad_abs, squares,
               products, max_rounds, ratio) -> None:
    """Contract every box (row) of ``lo, hi`` in place; flag the empty ones in ``empty``."""
    n = lo.shape[1]
    w0 = np.empty(n)
    c_lo, c_hi = np.empty(n), np.empty(n)
    for box in range(lo.shape[0]):
        lb, ub = lo[box], hi[box]
        for _ in range(max_rounds):
            for v in range(n):
                w0[v] = ub[v] - lb[v]
            _linear(lb, ub, row_start, row_end, cols, vals, b, pad_rel, pad_abs, c_lo, c_hi)
            _squares(lb, ub, squares)
            _products(lb, ub, products, c_lo, c_hi)
            gain = 0.0
            for v in range(n):
                if lb[v] > ub[v]:
                    empty[box] = True
                if w0[v] > 0.0:
                    gain = max(gain, (w0[v] - (ub[v] - lb[v])) / w0[v])
            if empty[box] or not gain >= ratio:
                break


@numba.njit(cache=True)
def _linear(lb, ub, row_start, row_end, cols, vals, b, pad_rel, pad_abs, c_lo, c_hi) -> None:
    """Narrow every variable with every linear row ``sum_j a_j x_j = b`` (rows against the box
    as it was before this step; candidates intersected per variable, NaN ignored)."""
    c_lo[:] = -np.inf
    c_hi[:] = np.inf
    for r in range(len(row_start)):
        s_lo = s_hi = mag = 0.0
        for t in range(row_start[r], row_end[r]):
            p, q = vals[t] * lb[cols[t]], vals[t] * ub[cols[t]]
            s_lo += min(p, q)
            s_hi += max(p, q)
            mag += abs(p) + abs(q)
        slack = pad_rel * (abs(b[r]) + mag) + pad_abs
        for t in range(row_start[r], row_end[r]):
            a = vals[t]
            p, q = a * lb[cols[t]], a * ub[cols[t]]
            r_lo = pred(b[r] - (s_hi - max(p, q)) - slack)
            r_hi = succ(b[r] - (s_lo - min(p, q)) + slack)
            u, v = r_lo / a, r_hi / a
            if u != u or v != v:
                continue  # an inf - inf somewhere: no candidate
            j = cols[t]
            c_lo[j] = maxnum(c_lo[j], pred(min(u, v)))
            c_hi[j] = minnum(c_hi[j], succ(max(u, v)))
    for j in range(len(lb)):
        lb[j] = maxnum(lb[j], c_lo[j])
        ub[j] = minnum(ub[j], c_hi[j])


@numba.njit(cache=True)
def _squares(lb, ub, squares) -> None:
    """Narrow both sides of every ``x_k = x_i**2``."""
    for s in range(len(squares)):
        k, i = squares[s, 0], squares[s, 1]
        a, c = lb[i], ub[i]
        sq_lo = a * a if a > 0.0 else (c * c if c < 0.0 else 0.0)
        sq_hi = max(a * a, c * c)
        lb[k] = maxnum(lb[k], max(pred(sq_lo), 0.0))
        ub[k] = minnum(ub[k], succ(sq_hi))
        r_hi = succ(np.sqrt(max(ub[k], 0.0)))
        r_lo = max(pred(np.sqrt(max(lb[k], 0.0))), 0.0)
        a = max(a, -r_hi)
        c = min(c, r_hi)
        if a > -r_lo and r_lo > 0.0:
            a = max(a, r_lo)
        if c < r_lo and r_lo > 0.0:
            c = min(c, -r_lo)
        lb[i], ub[i] = a, c


@numba.njit(cache=True)
def _products(lb, ub, products, c_lo, c_hi) -> None:
    """Narrow all three variables of every ``x_k = x_i * x_j``: every ``x_k`` by its factors,
    then every factor by ``x_k`` over the other factor where that excludes zero."""
    for p in range(len(products)):
        k, i, j = products[p, 0], products[p, 1], products[p, 2]
        p_lo, p_hi = _mul(lb[i], ub[i], lb[j], ub[j])
        lb[k], ub[k] = maxnum(lb[k], p_lo), minnum(ub[k], p_hi)
    c_lo[:] = -np.inf
    c_hi[:] = np.inf
    for p in range(len(products)):
        k = products[p, 0]
        for target, den in ((products[p, 1], products[p, 2]), (products[p, 2], products[p, 1])):
            d_lo, d_hi = lb[den], ub[den]
            if d_lo > 0.0 or d_hi < 0.0:
                q_lo, q_hi = _mul(lb[k], ub[k], pred(1.0 / d_hi), succ(1.0 / d_lo))
                c_lo[target] = maxnum(c_lo[target], q_lo)
                c_hi[target] = minnum(c_hi[target], q_hi)
    for v in range(len(lb)):
        lb[v] = maxnum(lb[v], c_lo[v])
        ub[v] = minnum(ub[v], c_hi[v])
