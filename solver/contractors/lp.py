"""The LP shrink (docs/theory.md §7): bound each y variable over the linear relaxation of a box.

Per box the relaxation rows are set anew from the box (so a box's result depends on the box
alone) and every LP ``min +-x_j`` is solved by the compiled dual simplex
(``solver.contractors.simplex``), from the system's basis of equations and column bounds; HiGHS
gets the box's model only where that simplex fails.  The whole loop over a box's LPs (solve,
proof, bound update) is compiled; it hands back to Python only for such a fallback.  Rows, in
order: the linear equations ``A x = b``; per square ``x_k = x_i**2`` on ``[v, u]`` the tangents
at ``v`` and ``u`` and the secant; per product ``x_k = x_i x_j`` the four McCormick
inequalities.

Rigour (nothing here trusts either solver's tolerances):

* the relaxation rows are valid in exact arithmetic: their constants are rounded outward and the
  one rounded coefficient (the secant's slope ``u + v``) has its error added to the row's bound;
* a bound taken from an LP is the Neumaier–Shcherbina bound computed from the LP's dual vector
  ``y`` with proven error bounds (``solver.interval``): for *any* ``y``,
  ``min c.x >= sum_i y_i beta_i + sum_j min_{x_j in [lo_j, hi_j]} (c - R^T y)_j x_j`` over the
  polytope, ``beta_i`` the row bound that the sign of ``y_i`` selects; the primal optimum is
  never used as a bound;
* "infeasible" is accepted only when a Farkas ray, checked the same way (the bound of ``min 0``
  above zero), proves it; a simplex ray that does not is handed to HiGHS, and a HiGHS
  "infeasible" without a proving ray keeps the box (``uncertified`` counts it).

A shrink given a deadline (``solver.deadline``) checks it before each pass of the compiled loop
and gives every HiGHS solve what is left of it as HiGHS's time limit; it raises
``DeadlineError`` once the deadline has passed.  The compiled loop hands back to Python at
each fallback, and in one pass it solves at most two LPs per variable of
``simplex.MAX_ITERATIONS`` iterations each: that much compiled work bounds a shrink's overrun.
"""

from __future__ import annotations

import os
import sys
import time

import highspy
import numba
import numpy as np

from solver.contractors import simplex
from solver.deadline import DeadlineError, check, seconds_left
from solver.interval import TINY, gamma, pred, succ
from solver.system import ExpandedSystem

GRID = 2.0**-32
PRIMAL_SIMPLEX = 4
DUAL_SIMPLEX = 1
ATTAINED_TOL = 1e-9
MIN_GAIN = 1e-3
_INF = highspy.kHighsInf
# How the compiled loop over a box's LPs ends.
EMPTY, DONE, FALLBACK = 0, 1, 2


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

    def __init__(self, system: ExpandedSystem, max_iterations: int = simplex.MAX_ITERATIONS):
        """``max_iterations`` caps the compiled simplex per LP; past it, HiGHS solves the LP."""
        self.system = system
        self.max_iterations = max_iterations
        self.n_lin = system.A.shape[0]
        self.n_sq = len(system.squares)
        self.lps = 0
        self.seconds = 0.0
        self.uncertified = 0
        self.fallbacks = 0
        h = _quiet_highs()
        h.setOptionValue("presolve", "off")
        h.setOptionValue("threads", 1)
        h.setOptionValue("simplex_strategy", PRIMAL_SIMPLEX)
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
        self.end = np.cumsum(lengths).astype(np.int32)
        self.index = np.concatenate(index).astype(np.int32) if index else np.zeros(0, np.int32)
        self.col_terms = int(np.bincount(self.index, minlength=s.n_x).max(initial=0)) + 1
        lin = [s.A[r, ix] for r, ix in enumerate(index[: self.n_lin])]
        self.value = np.concatenate(lin + [np.ones(len(self.index) - sum(map(len, lin)))])
        n_lin_nz = sum(map(len, lin))
        # Positions, in value, of the bound-dependent coefficients.
        self.sq_pos = n_lin_nz + 1 + 2 * np.arange(3 * self.n_sq).reshape(-1, 3)
        base = n_lin_nz + 6 * self.n_sq
        self.pr_pos = base + 3 * np.arange(4 * len(s.products)).reshape(-1, 4)
        self.row_lo = np.r_[s.b, np.full(self.n_row - self.n_lin, -_INF)]
        self.row_hi = np.r_[s.b, np.full(self.n_row - self.n_lin, _INF)]
        # |fl(d_j) - d_j| <= gamma(k + 1) (|c_j| + sum_i |R_ij y_i|) for k terms per column; the
        # doubled gamma also covers the rounding of that bound and of its product with |x_j|.
        self.d_gamma = 2.0 * gamma(self.col_terms + 2)
        self.d_tiny = 4.0 * (self.col_terms + 2) * 2.0**-1074
        self.cost = np.zeros(s.n_x)
        self.integrality = np.zeros(s.n_x, dtype=np.int32)
        self.squares = s.squares.reshape(-1, 2).astype(np.int64)
        self.products = s.products.reshape(-1, 3).astype(np.int64)
        self.x = np.zeros(s.n_x)
        self.y = np.zeros(self.n_row)
        self.columns = simplex.column_index(self.start, self.end, self.index, s.n_x)
        self.state = simplex.new_state(s.n_x, self.n_row)
        self.start_basis = simplex.equation_basis(s.A, np.arange(self.n_lin))

    def _relaxation_rows(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """Set the tangent/secant and McCormick rows of the box, valid in exact arithmetic."""
        _relaxation(lo, hi, self.squares, self.products, self.sq_pos, self.pr_pos, self.n_lin,
                    self.value, self.row_lo, self.row_hi)

    def _pass_box(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """Set up the LP of the box ``[lo, hi]``: bounds and relaxation rows.

        Everything is set anew from the box, so that its solutions depend on the box alone, not
        on the history of earlier boxes.  HiGHS gets the model only if the compiled simplex
        fails on one of the box's LPs.
        """
        self._relaxation_rows(lo, hi)
        self.norms = simplex.row_norms(self.start, self.end, self.value)
        self.box = (lo, hi)
        self.hint = lo.copy()

    def _rows(self) -> tuple:
        """The box's LP rows in CSR form with their bounds, as the compiled code takes them."""
        return self.start, self.end, self.index, self.value, self.row_lo, self.row_hi

    def _solve_highs(self, col: int, sense: float, deadline: float | None = None) -> str:
        """Optimise ``sense * x_col`` over the box's LP (bounds as shrunk so far) with HiGHS
        within what is left of ``deadline``; return the model status ("optimal",
        "infeasible", "uncertified" or "unknown").  Its point and row duals go to ``x`` and
        ``y``."""
        lo, hi = self.box
        s, h = self.system, self.h
        self.cost[:] = 0.0
        self.cost[col] = sense
        status = h.passModel(s.n_x, self.n_row, len(self.index), 2, 1, 0.0, self.cost, lo, hi,
                             self.row_lo, self.row_hi, self.start, self.index, self.value,
                             self.integrality)
        if status == highspy.HighsStatus.kError:
            raise RuntimeError(f"HiGHS refused the LP of a box: {status}")
        # HiGHS holds its time limit against the run time of all the instance's solves.
        h.setOptionValue("time_limit", h.getRunTime() + seconds_left(deadline))
        t0 = time.perf_counter()
        self._run_highs()
        self.seconds += time.perf_counter() - t0
        status = h.getModelStatus()
        if status == highspy.HighsModelStatus.kOptimal:
            solution = h.getSolution()
            self.x[:] = np.fromiter(solution.col_value, float, s.n_x)
            self.y[:] = np.fromiter(solution.row_dual, float, self.n_row)
            return "optimal"
        if status == highspy.HighsModelStatus.kInfeasible:
            return "infeasible" if self._highs_ray_proves_empty() else "uncertified"
        return "unknown"

    def safe_lower_bound(self, c: np.ndarray, y: np.ndarray, lo: np.ndarray,
                         hi: np.ndarray) -> float:
        """A proven lower bound of ``min c.x`` over the relaxation of the box ``[lo, hi]``
        (the model last passed), from any multipliers ``y`` of its rows (Neumaier–Shcherbina).

        A multiplier whose row bound is infinite on its side is dropped (any ``y`` gives a
        bound); ``d = c - R^T y`` is enclosed by its computed value plus a proven error bound.
        """
        return _safe_bound(self.start, self.end, self.index, self.value, self.row_lo,
                           self.row_hi, c, y, lo, hi, self.d_gamma, self.d_tiny)

    def _ray_proves_empty(self, ray: np.ndarray) -> bool:
        """Whether the row multipliers ``ray`` (either sign) prove the box's LP infeasible: the
        proven lower bound of ``min 0`` over the relaxation is above zero."""
        return _ray_proves_empty(*self._rows(), ray, *self.box, self.d_gamma, self.d_tiny)

    def _highs_ray_proves_empty(self) -> bool:
        """Whether a dual ray from HiGHS proves the LP infeasible (the primal simplex that found
        it infeasible leaves no ray: the dual simplex is re-run from a cold start for one)."""
        h = self.h
        _, has_ray, ray = h.getDualRay()
        if not has_ray:
            h.setOptionValue("simplex_strategy", DUAL_SIMPLEX)
            h.clearSolver()
            try:
                self._run_highs()
                _, has_ray, ray = h.getDualRay()  # before the option changes: that drops it
            finally:
                h.setOptionValue("simplex_strategy", PRIMAL_SIMPLEX)
        return has_ray and self._ray_proves_empty(np.asarray(ray, dtype=float))

    def _run_highs(self) -> None:
        """One HiGHS solve of the model passed; ``DeadlineError`` if its time limit stopped it."""
        self.h.run()
        self.lps += 1
        if self.h.getModelStatus() == highspy.HighsModelStatus.kTimeLimit:
            raise DeadlineError

    def shrink(self, lo: np.ndarray, hi: np.ndarray, min_width: float = 0.0,
               max_vars: int | None = None, variables: np.ndarray | None = None,
               deadline: float | None = None):
        """Return the shrunk ``(lo, hi)`` of a box, or ``None`` if the relaxation is proven empty;
        ``DeadlineError`` once ``deadline`` (``solver.deadline``) has passed.

        The widest ``max_vars`` of the y variables ``variables`` (all by default) are
        optimised, none narrower than ``min_width``.  A bound that an earlier LP's optimal point
        attains, or comes within ``MIN_GAIN`` of the width of, needs no LP, and an LP whose
        optimum would move its bound by less than ``MIN_GAIN`` of the width gets no proof
        (skipping never loses a solution: the bound is only left as it was).
        """
        lo, hi = lo.copy(), hi.copy()
        self._pass_box(lo, hi)
        n_y = self.system.n_y
        done_lo = (hi[:n_y] - lo[:n_y]) <= min_width
        done_hi = done_lo.copy()
        pool = np.arange(n_y) if variables is None else np.asarray(variables, np.int64)
        order = pool[np.argsort(lo[pool] - hi[pool], kind="stable")][:max_vars]
        t = 0
        while True:
            check(deadline)
            t0 = time.perf_counter()
            outcome, t, lps = _shrink_box(order, t, lo, hi, done_lo, done_hi, *self._rows(),
                                          self.columns, self.norms, self.hint, self.start_basis,
                                          self.state, self.x, self.y, self.max_iterations,
                                          self.d_gamma, self.d_tiny)
            self.lps += lps
            self.seconds += time.perf_counter() - t0
            if outcome == EMPTY:
                return None
            if outcome == DONE:
                return lo, hi
            if not self._fall_back(int(order[t // 2]), 1.0 - 2.0 * (t % 2), done_lo, done_hi,
                                   deadline):
                return None
            t += 1

    def _fall_back(self, j: int, sense: float, done_lo: np.ndarray, done_hi: np.ndarray,
                   deadline: float | None) -> bool:
        """Solve the LP the compiled simplex failed on with HiGHS and use its optimum like the
        simplex's; False if the box is proven empty."""
        self.fallbacks += 1
        status = self._solve_highs(j, sense, deadline)
        if status == "infeasible":
            return False
        if status == "uncertified":
            self.uncertified += 1
        if status != "optimal":
            return True
        return _use_optimum(j, sense, self.x, self.y, *self.box, done_lo, done_hi,
                            *self._rows(), self.d_gamma, self.d_tiny)


@numba.njit(cache=True)
def _relaxation(lo, hi, squares, products, sq_pos, pr_pos, n_lin, value, row_lo,
                row_hi) -> None:
    """The relaxation rows of :meth:`LPShrink._relaxation_rows`, compiled."""
    r = n_lin
    for t in range(len(squares)):
        i = squares[t, 1]
        v, u = lo[i], hi[i]
        slope = u + v
        # x_k - 2 v x_i >= -v^2, x_k - 2 u x_i >= -u^2, x_k - (u + v) x_i <= -u v; the
        # rounded slope's error (at most half an ulp) times |x_i| <= max(|u|, |v|) is added.
        slope_error = succ(0.5 * np.spacing(abs(slope)) * max(abs(u), abs(v)))
        value[sq_pos[t, 0]] = -(2.0 * v)
        value[sq_pos[t, 1]] = -(2.0 * u)
        value[sq_pos[t, 2]] = -slope
        row_lo[r], row_hi[r] = -succ(v * v), np.inf
        row_lo[r + 1], row_hi[r + 1] = -succ(u * u), np.inf
        row_lo[r + 2], row_hi[r + 2] = -np.inf, succ(succ(-(u * v)) + slope_error)
        r += 3
    for t in range(len(products)):
        i, j = products[t, 1], products[t, 2]
        a, b, c, d = lo[i], hi[i], lo[j], hi[j]
        # x_k >= c x_i + a x_j - a c ; x_k >= d x_i + b x_j - b d
        # x_k <= d x_i + a x_j - a d ; x_k <= c x_i + b x_j - b c
        value[pr_pos[t, 0] + 1], value[pr_pos[t, 0] + 2] = -c, -a
        value[pr_pos[t, 1] + 1], value[pr_pos[t, 1] + 2] = -d, -b
        value[pr_pos[t, 2] + 1], value[pr_pos[t, 2] + 2] = -d, -a
        value[pr_pos[t, 3] + 1], value[pr_pos[t, 3] + 2] = -c, -b
        row_lo[r], row_hi[r] = pred(-(a * c)), np.inf
        row_lo[r + 1], row_hi[r + 1] = pred(-(b * d)), np.inf
        row_lo[r + 2], row_hi[r + 2] = -np.inf, succ(-(a * d))
        row_lo[r + 3], row_hi[r + 3] = -np.inf, succ(-(b * c))
        r += 4


@numba.njit(cache=True)
def _shrink_box(order, first, lo, hi, done_lo, done_hi, start, end, index, value, row_lo, row_hi,
                columns, norms, hint, start_basis, state, x, y, max_iterations, d_gamma, d_tiny):
    """The LPs of :meth:`LPShrink.shrink` from the ``first``-th on (``2 k`` minimises variable
    ``order[k]``, ``2 k + 1`` maximises it), bounds shrunk in place; ``(outcome, t, lps)``:
    ``EMPTY`` (proven), ``DONE``, or ``FALLBACK`` at LP ``t`` where the simplex failed or
    gave a ray that proves nothing."""
    lps = 0
    for t in range(first, 2 * len(order)):
        j = order[t // 2]
        sense = 1.0 - 2.0 * (t % 2)
        if done_lo[j] if sense > 0.0 else done_hi[j]:
            continue
        status, _ = simplex.dual_simplex(start, end, index, value, columns, norms, row_lo,
                                         row_hi, lo, hi, j, sense, hint, start_basis, state, x,
                                         y, max_iterations)
        lps += 1
        if status == simplex.OPTIMAL:
            hint[:] = x
            if not _use_optimum(j, sense, x, y, lo, hi, done_lo, done_hi, start, end, index,
                                value, row_lo, row_hi, d_gamma, d_tiny):
                return EMPTY, t, lps
        elif status == simplex.INFEASIBLE and _ray_proves_empty(start, end, index, value, row_lo,
                                                                row_hi, y, lo, hi, d_gamma,
                                                                d_tiny):
            return EMPTY, t, lps
        else:
            return FALLBACK, t, lps
    return DONE, 2 * len(order), lps


@numba.njit(cache=True)
def _use_optimum(j, sense, x, y, lo, hi, done_lo, done_hi, start, end, index, value, row_lo,
                 row_hi, d_gamma, d_tiny) -> bool:
    """Mark the bounds the optimal point ``x`` of ``min sense * x_j`` attains, or comes within
    ``MIN_GAIN`` of the width of, as done (the LP of such a bound could move it by about that
    much at most, which this function would not spend a proof on), and move
    ``x_j``'s bound to the proven bound from ``y`` (rounded outward onto ``GRID``, so a box's
    bounds do not depend on the last bits of the multipliers) when that gains at least
    ``MIN_GAIN`` of its width; False if the bound proves the box empty."""
    for v in range(len(done_lo)):
        near = max(ATTAINED_TOL, MIN_GAIN * (hi[v] - lo[v]))
        done_lo[v] |= x[v] <= lo[v] + near
        done_hi[v] |= x[v] >= hi[v] - near
    if sense > 0.0:
        done_lo[j] = True
    else:
        done_hi[j] = True
    gain = sense * (x[j] - (lo[j] if sense > 0.0 else hi[j]))
    if gain <= MIN_GAIN * (hi[j] - lo[j]):
        return True  # not worth a proof: the bound is left as it was
    c = np.zeros(len(lo))
    c[j] = sense
    bound = _safe_bound(start, end, index, value, row_lo, row_hi, c, y, lo, hi, d_gamma, d_tiny)
    if sense > 0.0:
        new = np.floor(bound / GRID) * GRID
        if new > hi[j]:
            return False
        if new > lo[j]:
            lo[j] = new
    else:
        new = np.ceil(-bound / GRID) * GRID
        if new < lo[j]:
            return False
        if new < hi[j]:
            hi[j] = new
    return True


@numba.njit(cache=True)
def _ray_proves_empty(start, end, index, value, row_lo, row_hi, ray, lo, hi, d_gamma,
                      d_tiny) -> bool:
    """Whether the row multipliers ``ray`` (either sign) prove the LP infeasible: the proven
    lower bound of ``min 0`` over the relaxation is above zero."""
    zero = np.zeros(len(lo))
    for sign in (1.0, -1.0):
        if _safe_bound(start, end, index, value, row_lo, row_hi, zero, sign * ray, lo, hi,
                       d_gamma, d_tiny) > 0.0:
            return True
    return False


@numba.njit(cache=True)
def _safe_bound(start: np.ndarray, end: np.ndarray, index: np.ndarray, value: np.ndarray,
                row_lo: np.ndarray, row_hi: np.ndarray, c: np.ndarray, y: np.ndarray,
                lo: np.ndarray, hi: np.ndarray, d_gamma: float, d_tiny: float) -> float:
    """The Neumaier–Shcherbina bound of :meth:`LPShrink.safe_lower_bound`, compiled: ``R`` in
    CSR form, every sum in a fixed order (its error bound holds for any order)."""
    n, m = len(lo), len(row_lo)
    d = c.copy()
    d_abs = np.abs(c)
    total = magnitude = 0.0
    for i in range(m):
        bound = row_lo[i] if y[i] > 0.0 else row_hi[i]
        if y[i] == 0.0 or not np.isfinite(bound):
            continue  # its row is unbounded on the side y_i selects: dropped
        term = y[i] * bound
        total += term
        magnitude += abs(term)
        for t in range(start[i], end[i]):
            d[index[t]] -= value[t] * y[i]
            d_abs[index[t]] += abs(value[t] * y[i])
    for j in range(n):
        error = d_gamma * d_abs[j] + d_tiny
        column = min(d[j] * lo[j], d[j] * hi[j])
        reach = -error * max(-lo[j], hi[j])
        total += column + reach
        magnitude += abs(column) + abs(reach)
    terms = m + 2 * n
    return pred(total - (gamma(terms + 2) * magnitude + terms * TINY))
