"""Interval constraint propagation (HC4-style) over the expanded form, vectorised over boxes.

Every bound it computes is widened outward by a relative margin ``EPS`` so that floating-point
rounding can never cut off a true solution (THEORY.md §4, float safety).
"""

from __future__ import annotations

import numpy as np

from solver.system import ExpandedSystem

EPS = 1e-12


def _outward(lo: np.ndarray, hi: np.ndarray, scale: np.ndarray | float = 0.0):
    """Widen ``[lo, hi]`` by a rounding margin relative to the magnitudes involved."""
    pad = EPS * (1.0 + np.abs(lo) + np.abs(hi) + scale)
    return lo - pad, hi + pad


class Propagation:
    """Contract many boxes at once with the linear rows and the square/product definitions."""

    def __init__(self, system: ExpandedSystem, max_rounds: int = 12, ratio: float = 0.02):
        self.A = system.A
        self.b = system.b
        self.nz = system.A != 0
        self.squares = system.squares
        self.products = system.products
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
            gain = np.where(w0 > 0, (w0 - w1) / np.where(w0 > 0, w0, 1.0), 0.0).max(axis=1)
            active[idx] = ~empty[idx] & (gain >= self.ratio)
        return lo, hi, empty

    def _linear(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """Narrow every variable with every linear row ``sum_j a_j x_j = b``."""
        if not len(self.A):
            return
        A = self.A[None, :, :]
        p, q = A * lo[:, None, :], A * hi[:, None, :]
        t_lo, t_hi = np.minimum(p, q), np.maximum(p, q)
        s_lo, s_hi = t_lo.sum(axis=2), t_hi.sum(axis=2)
        mag = np.abs(t_lo).sum(axis=2) + np.abs(t_hi).sum(axis=2)
        rest_lo = s_lo[:, :, None] - t_lo
        rest_hi = s_hi[:, :, None] - t_hi
        r_lo, r_hi = _outward(self.b[None, :, None] - rest_hi, self.b[None, :, None] - rest_lo,
                              mag[:, :, None])
        with np.errstate(divide="ignore", invalid="ignore"):
            u, v = r_lo / A, r_hi / A
        c_lo = np.where(self.nz[None], np.minimum(u, v), -np.inf)
        c_hi = np.where(self.nz[None], np.maximum(u, v), np.inf)
        c_lo, c_hi = _outward(c_lo.max(axis=1), c_hi.min(axis=1))
        np.maximum(lo, c_lo, out=lo)
        np.minimum(hi, c_hi, out=hi)

    def _squares(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """Narrow both sides of every ``x_k = x_i**2``."""
        if not len(self.squares):
            return
        k, i = self.squares[:, 0], self.squares[:, 1]
        a, b = lo[:, i], hi[:, i]
        sq_lo = np.where(a > 0, a * a, np.where(b < 0, b * b, 0.0))
        sq_hi = np.maximum(a * a, b * b)
        sq_lo, sq_hi = _outward(sq_lo, sq_hi)
        lo[:, k] = np.maximum(lo[:, k], np.maximum(sq_lo, 0.0))
        hi[:, k] = np.minimum(hi[:, k], sq_hi)
        r_hi = np.sqrt(np.maximum(hi[:, k], 0.0)) * (1 + EPS) + EPS
        r_lo = np.sqrt(np.maximum(lo[:, k], 0.0)) * (1 - EPS) - EPS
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
        p_lo, p_hi = _outward(*_mul(lo[:, i], hi[:, i], lo[:, j], hi[:, j]))
        lo[:, k] = np.maximum(lo[:, k], p_lo)
        hi[:, k] = np.minimum(hi[:, k], p_hi)
        for num, den in ((i, j), (j, i)):
            d_lo, d_hi = lo[:, den], hi[:, den]
            ok = (d_lo > 0) | (d_hi < 0)
            safe_lo = np.where(ok, d_lo, 1.0)
            safe_hi = np.where(ok, d_hi, 1.0)
            q_lo, q_hi = _outward(*_mul(lo[:, k], hi[:, k], 1.0 / safe_hi, 1.0 / safe_lo))
            rows = np.broadcast_to(np.arange(len(lo))[:, None], q_lo.shape)
            cols = np.broadcast_to(num[None, :], q_lo.shape)
            np.maximum.at(lo, (rows, cols), np.where(ok, q_lo, -np.inf))
            np.minimum.at(hi, (rows, cols), np.where(ok, q_hi, np.inf))


def _mul(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray):
    """Interval product ``[a, b] * [c, d]``."""
    p = np.stack([a * c, a * d, b * c, b * d])
    return p.min(axis=0), p.max(axis=0)
