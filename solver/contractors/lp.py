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
        """Lay out the row-wise matrix once; per box only the relaxation values change."""
        s = self.system
        index: list[np.ndarray] = []
        for r in range(self.n_lin):
            index.append(np.nonzero(s.A[r])[0])
        index += [np.array([k, i]) for k, i in s.squares for _ in range(3)]
        index += [np.array([k, i, j]) for k, i, j in s.products for _ in range(4)]
        lengths = np.array([len(ix) for ix in index], dtype=np.int32)
        self.n_row = len(index)
        self.start = np.r_[0, np.cumsum(lengths)[:-1]].astype(np.int32)
        self.index = np.concatenate(index).astype(np.int32) if index else np.zeros(0, np.int32)
        lin = [s.A[r, ix] for r, ix in enumerate(index[: self.n_lin])]
        self.value = np.concatenate(lin + [np.ones(len(self.index) - sum(map(len, lin)))])
        n_lin_nz = sum(map(len, lin))
        # Positions, in value, of the bound-dependent coefficients.
        self.sq_pos = n_lin_nz + 1 + 2 * np.arange(3 * self.n_sq).reshape(-1, 3)
        base = n_lin_nz + 6 * self.n_sq
        self.pr_pos = base + 3 * np.arange(4 * len(s.products)).reshape(-1, 4)
        self.row_lo = np.r_[s.b, np.full(self.n_row - self.n_lin, -_INF)]
        self.row_hi = np.r_[s.b, np.full(self.n_row - self.n_lin, _INF)]
        self.cost = np.zeros(s.n_x)
        self.integrality = np.zeros(s.n_x, dtype=np.int32)
        self.cost_col = 0

    def _pass_box(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """Pass the LP of the box ``[lo, hi]``: bounds, tangents/secants, McCormick rows.

        The whole model is passed anew so that its solution depends on the box alone, not on
        the history of earlier boxes (which a chain of coefficient edits would carry along).
        """
        s, value, row_lo, row_hi = self.system, self.value, self.row_lo, self.row_hi
        r = self.n_lin
        if self.n_sq:
            i = s.squares[:, 1]
            v, u = lo[i], hi[i]
            value[self.sq_pos] = -np.stack([2.0 * v, 2.0 * u, u + v], axis=1)
            row_lo[r : r + 3 * self.n_sq] = np.stack([-v * v, -u * u, np.full_like(v, -_INF)],
                                                     axis=1).ravel()
            row_hi[r : r + 3 * self.n_sq] = np.stack([np.full_like(v, _INF),
                                                     np.full_like(v, _INF), -u * v], axis=1).ravel()
            r += 3 * self.n_sq
        if len(s.products):
            i, j = s.products[:, 1], s.products[:, 2]
            a, b, c, d = lo[i], hi[i], lo[j], hi[j]
            # x_k >= c x_i + a x_j - a c ; x_k >= d x_i + b x_j - b d
            # x_k <= d x_i + a x_j - a d ; x_k <= c x_i + b x_j - b c
            ci = np.stack([c, d, d, c], axis=1)
            cj = np.stack([a, b, a, b], axis=1)
            value[self.pr_pos + 1] = -ci
            value[self.pr_pos + 2] = -cj
            inf = np.full_like(a, _INF)
            row_lo[r:] = np.stack([-a * c, -b * d, -inf, -inf], axis=1).ravel()
            row_hi[r:] = np.stack([inf, inf, -a * d, -b * c], axis=1).ravel()
        self.cost[:] = 0.0
        self.cost_col = 0
        status = self.h.passModel(s.n_x, self.n_row, len(self.index), 2, 1, 0.0, self.cost, lo, hi,
                         row_lo, row_hi, self.start, self.index, value, self.integrality)
        if status == highspy.HighsStatus.kError:
            raise RuntimeError(f"HiGHS refused the LP of a box: {status}")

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
        self._pass_box(lo, hi)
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
