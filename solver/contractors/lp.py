"""The LP shrink (THEORY.md §4.2): bound each y variable over the linear relaxation of a box.

One HiGHS model per system is kept and re-solved: per box only the column bounds, the
coefficients and right-hand sides of the relaxation rows and the objective change, so every LP
after the first is a warm start.  Rows, in order: the linear equations ``A x = b``; per square
``x_k = x_i**2`` on ``[v, u]`` the tangents at ``v`` and ``u`` and the secant; per product
``x_k = x_i x_j`` the four McCormick inequalities.

Float safety: every bound moved inward is relaxed outward by ``MARGIN``, and "infeasible" is only
trusted after a confirming re-solve from a cold basis.
"""

from __future__ import annotations

import os
import sys
import time

import highspy
import numpy as np

from solver.system import ExpandedSystem

MARGIN = 1e-7
GRID = 2.0**-32
_INF = highspy.kHighsInf


def _outward_grid(lo: float, hi: float) -> tuple[float, float]:
    """Relax an LP bound pair by ``MARGIN`` and round it outward onto a fixed grid.

    The grid makes the result independent of which optimal basis the warm start reached, so a
    box's subtree is the same in every process.
    """
    lo = np.floor((lo - MARGIN * (1.0 + abs(lo))) / GRID) * GRID
    hi = np.ceil((hi + MARGIN * (1.0 + abs(hi))) / GRID) * GRID
    return lo, hi


def _quiet_highs() -> highspy.Highs:
    """A silent HiGHS instance (the first one in a process prints a banner on fd 1)."""
    sys.stdout.flush()
    saved, null = os.dup(1), os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        h = highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(null)
    h.setOptionValue("output_flag", False)
    return h


class LPShrink:
    """Shrink a box of one system by minimising and maximising its y variables."""

    def __init__(self, system: ExpandedSystem):
        self.system = system
        self.n_lin = system.A.shape[0]
        self.n_sq = len(system.squares)
        self.lps = 0
        self.seconds = 0.0
        h = _quiet_highs()
        h.setOptionValue("presolve", "off")
        h.setOptionValue("threads", 1)
        h.setOptionValue("simplex_strategy", 4)
        self.h = h
        self._build()

    def _build(self) -> None:
        """Create columns and rows; relaxation rows get placeholder coefficients."""
        s, h = self.system, self.h
        n = s.n_x
        h.addCols(n, np.zeros(n), s.lo.astype(float), s.hi.astype(float), 0,
                  np.array([], dtype=np.int32), np.array([], dtype=np.int32), np.array([]))
        for r in range(self.n_lin):
            (idx,) = np.nonzero(s.A[r])
            h.addRow(s.b[r], s.b[r], len(idx), idx.astype(np.int32), s.A[r, idx])
        for k, i in s.squares:
            for _ in range(3):
                h.addRow(-_INF, _INF, 2, np.array([k, i], dtype=np.int32), np.array([1.0, 1.0]))
        for k, i, j in s.products:
            for _ in range(4):
                h.addRow(-_INF, _INF, 3, np.array([k, i, j], dtype=np.int32),
                         np.array([1.0, 1.0, 1.0]))
        self.cost_col = 0

    def _relax(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """Set the relaxation rows for the box ``[lo, hi]``."""
        s, h = self.system, self.h
        r0 = self.n_lin
        row_lo, row_hi = [], []
        for t, (_k, i) in enumerate(s.squares):
            v, u = lo[i], hi[i]
            r = r0 + 3 * t
            h.changeCoeff(r, i, -2.0 * v)
            h.changeCoeff(r + 1, i, -2.0 * u)
            h.changeCoeff(r + 2, i, -(u + v))
            row_lo += [-v * v, -u * u, -_INF]
            row_hi += [_INF, _INF, -u * v]
        r0 += 3 * self.n_sq
        for t, (_k, i, j) in enumerate(s.products):
            a, b, c, d = lo[i], hi[i], lo[j], hi[j]
            r = r0 + 4 * t
            # x_k >= c x_i + a x_j - a c ; x_k >= d x_i + b x_j - b d
            # x_k <= d x_i + a x_j - a d ; x_k <= c x_i + b x_j - b c
            for off, (ci, cj) in enumerate(((c, a), (d, b), (d, a), (c, b))):
                h.changeCoeff(r + off, i, -ci)
                h.changeCoeff(r + off, j, -cj)
            row_lo += [-a * c, -b * d, -_INF, -_INF]
            row_hi += [_INF, _INF, -a * d, -b * c]
        n_rel = len(row_lo)
        if n_rel:
            rows = np.arange(self.n_lin, self.n_lin + n_rel, dtype=np.int32)
            h.changeRowsBounds(n_rel, rows, np.array(row_lo), np.array(row_hi))

    def _set_bounds(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """Set all column bounds at once."""
        n = self.system.n_x
        self.h.changeColsBounds(n, np.arange(n, dtype=np.int32), lo, hi)

    def _solve(self, col: int, sense: float) -> tuple[str, float, np.ndarray | None]:
        """Optimise ``sense * x_col``; return status, optimum of ``x_col`` and the point."""
        h = self.h
        if col != self.cost_col:
            h.changeColCost(self.cost_col, 0.0)
            self.cost_col = col
        h.changeColCost(col, sense)
        t0 = time.perf_counter()
        h.run()
        self.seconds += time.perf_counter() - t0
        self.lps += 1
        status = h.getModelStatus()
        if status == highspy.HighsModelStatus.kOptimal:
            x = np.asarray(h.getSolution().col_value)
            return "optimal", x[col], x
        if status == highspy.HighsModelStatus.kInfeasible:
            return "infeasible", np.nan, None
        return "unknown", np.nan, None

    def _confirmed_infeasible(self, col: int, sense: float) -> bool:
        """Re-solve from a cold basis; only a second "infeasible" is trusted."""
        self.h.clearSolver()
        status, _, _ = self._solve(col, sense)
        return status == "infeasible"

    def shrink(self, lo: np.ndarray, hi: np.ndarray, min_width: float = 0.0,
               max_vars: int | None = None):
        """Return the shrunk ``(lo, hi)`` of a box, or ``None`` if the relaxation is empty.

        The widest ``max_vars`` y variables (all by default) are optimised, none narrower than
        ``min_width``.  A bound already attained by an earlier LP's optimal point needs no LP.
        """
        lo, hi = lo.copy(), hi.copy()
        self.h.clearSolver()
        self._set_bounds(lo, hi)
        self._relax(lo, hi)
        n_y = self.system.n_y
        tol = 1e-9
        done_lo = np.zeros(n_y, dtype=bool)
        done_hi = np.zeros(n_y, dtype=bool)
        done_lo |= (hi[:n_y] - lo[:n_y]) <= min_width
        done_hi |= done_lo
        for j in np.argsort(lo[:n_y] - hi[:n_y], kind="stable")[:max_vars]:
            for sense, done in ((1.0, done_lo), (-1.0, done_hi)):
                if done[j]:
                    continue
                status, val, x = self._solve(int(j), sense)
                if status == "infeasible":
                    if self._confirmed_infeasible(int(j), sense):
                        return None
                    continue
                if status != "optimal":
                    continue
                y = x[:n_y]
                done_lo |= y <= lo[:n_y] + tol
                done_hi |= y >= hi[:n_y] - tol
                done[j] = True
                new_lo, new_hi = _outward_grid(val, val)
                if sense > 0 and new_lo > lo[j]:
                    lo[j] = min(new_lo, hi[j])
                    self.h.changeColBounds(int(j), lo[j], hi[j])
                elif sense < 0 and new_hi < hi[j]:
                    hi[j] = max(new_hi, lo[j])
                    self.h.changeColBounds(int(j), lo[j], hi[j])
        return lo, hi
