"""A compiled dual simplex for the LP shrink's small LPs: ``min sense * x_j`` over a relaxation.

The LP is ``row_lo <= R x <= row_hi, lo <= x <= hi`` with ``R`` sparse (CSR).  It is solved in
the *active-set* form of the bounded dual simplex: a basis is ``n`` active constraints (column
bounds or rows, each at one of its bounds) whose gradients span ``R^n``; ``H`` is the inverse of
their stacked gradients, so the vertex is ``x = H b`` and the multipliers ``lam = H^T c``.  The
start (the system's equations and column bounds, :func:`equation_basis`) is dual feasible
for ``c = +-e_j`` once each column bound sits on the side its multiplier asks for; each
iteration lets the most violated constraint (its violation over its gradient's norm) enter
and the one whose multiplier first reaches zero leave (Harris' two-pass ratio test), until no
constraint is violated.  The
basis is at most ``n`` wide whatever the row count, which on the shrink's LPs (tens of columns,
about three times as many rows) makes an iteration a few microseconds; the rows' activities
follow the vertex through the matrix's columns (only the columns that move are touched).

Nothing here is trusted for soundness: the caller turns the returned multipliers into a proven
bound (Neumaier–Shcherbina), and an "infeasible" into a Farkas ray it checks the same way.  A
solve that stalls or meets a tiny pivot says so (``FAILED``) and the caller uses HiGHS instead.
Every loop runs in a fixed order, so a box's result depends on that box alone.
"""

from __future__ import annotations

import numba
import numpy as np
import scipy.linalg

OPTIMAL = 0
INFEASIBLE = 1
FAILED = 2
PRIMAL_TOL = 1e-9
DUAL_TOL = 1e-9
PIVOT_TOL = 1e-9
MAX_ITERATIONS = 400


@numba.njit(cache=True)
def row_norms(row_start: np.ndarray, row_end: np.ndarray, value: np.ndarray) -> np.ndarray:
    """The Euclidean norm of every row of a CSR matrix (zero rows get 1)."""
    m = len(row_start)
    norms = np.ones(m)
    for i in range(m):
        total = 0.0
        for t in range(row_start[i], row_end[i]):
            total += value[t] * value[t]
        if total > 0.0:
            norms[i] = np.sqrt(total)
    return norms


@numba.njit(cache=True)
def dual_simplex(row_start: np.ndarray, row_end: np.ndarray, index: np.ndarray,
                 value: np.ndarray, columns: tuple, norms: np.ndarray, row_lo: np.ndarray,
                 row_hi: np.ndarray,
                 lo: np.ndarray, hi: np.ndarray, j: int, sense: float, hint: np.ndarray,
                 start: tuple, state: tuple, x: np.ndarray, y: np.ndarray,
                 max_iterations: int = MAX_ITERATIONS) -> tuple[int, int]:
    """Minimise ``sense * x_j`` from the ``start`` basis (see :func:`equation_basis`) in at
    most ``max_iterations`` iterations (``FAILED`` past them); return ``(status, iterations)``.
    ``columns`` is the matrix by column (:func:`column_index`): the rows' activities are
    updated through it as the vertex moves, instead of recomputed every iteration.

    On ``OPTIMAL``, ``x`` holds the vertex, ``y`` the row multipliers (``y_i > 0``: row ``i``
    at its lower bound, ``< 0`` at its upper) and ``state`` (see :func:`new_state`) the optimal
    basis.  On ``INFEASIBLE``, ``y`` holds a dual ray
    (row part; the column part is implied).

    The start basis holds the equations and column bounds; each column bound is put on the
    side its multiplier's sign asks for, which makes the start dual feasible for any
    objective (the equations' multipliers may have either sign); a column whose multiplier is
    zero starts at the bound nearer to ``hint``.
    """
    H, basis, side, where = state
    H0, basis0 = start
    n, m = len(lo), len(row_lo)
    H[:] = H0
    where[:] = -1
    b = np.empty(n)
    for p in range(n):
        q = basis0[p]
        basis[p], where[q] = q, p
        multiplier = sense * H0[j, p]
        if q >= n:
            side[p], b[p] = 0.0, row_lo[q - n]
        elif lo[q] == hi[q]:
            side[p], b[p] = 0.0, lo[q]
        elif multiplier > 0.0 or (multiplier == 0.0 and hint[q] <= 0.5 * (lo[q] + hi[q])):
            side[p], b[p] = 1.0, lo[q]
        else:
            side[p], b[p] = -1.0, hi[q]
    for c in range(n):
        x[c] = 0.0
        for p in range(n):
            x[c] += H[c, p] * b[p]
    col_start, col_row, col_pos = columns
    activity = np.empty(m)
    for i in range(m):
        activity[i] = _dot_row(row_start, row_end, index, value, i, x)
    alpha = np.empty(n)
    lam = np.empty(n)
    for iteration in range(max_iterations):
        # The most violated constraint outside the basis enters.
        q, s, worst, target = -1, 0.0, PRIMAL_TOL, 0.0
        for c in range(n):
            if where[c] < 0:
                if lo[c] - x[c] > worst:
                    q, s, worst, target = c, 1.0, lo[c] - x[c], lo[c]
                elif x[c] - hi[c] > worst:
                    q, s, worst, target = c, -1.0, x[c] - hi[c], hi[c]
        for i in range(m):
            if where[n + i] < 0:
                below, above = row_lo[i] - activity[i], activity[i] - row_hi[i]
                # A violation over the row's norm; the division only for a new worst.
                if below > worst * norms[i]:
                    q, s, worst, target = n + i, 1.0, below / norms[i], row_lo[i]
                elif above > worst * norms[i]:
                    q, s, worst, target = n + i, -1.0, above / norms[i], row_hi[i]
        for p in range(n):
            lam[p] = sense * H[j, p]
        if q < 0:
            _row_multipliers(basis, lam, n, y)
            return OPTIMAL, iteration
        _entering_column(row_start, row_end, index, value, H, q, n, alpha)
        # Harris' ratio test over the multipliers that the step drives towards zero.
        bound = np.inf
        for p in range(n):
            if side[p] * s * alpha[p] > PIVOT_TOL:
                bound = min(bound, (max(side[p] * lam[p], 0.0) + DUAL_TOL) / abs(alpha[p]))
        r, best = -1, 0.0
        for p in range(n):
            if side[p] * s * alpha[p] > PIVOT_TOL and abs(alpha[p]) > best:
                if max(side[p] * lam[p], 0.0) / abs(alpha[p]) <= bound:
                    r, best = p, abs(alpha[p])
        if r < 0:
            if bound < np.inf:
                return FAILED, iteration
            y[:] = 0.0
            if q >= n:
                y[q - n] = s
            for p in range(n):
                if basis[p] >= n:
                    y[basis[p] - n] = -s * alpha[p]
            return INFEASIBLE, iteration
        # The vertex moves along the leaving constraint's column of H until q is active.
        if q < n:
            theta = (target - x[q]) / alpha[r]
        else:
            theta = (target - activity[q - n]) / alpha[r]
        for c in range(n):
            step = theta * H[c, r]
            if step != 0.0:
                x[c] += step
                for t in range(col_start[c], col_start[c + 1]):
                    activity[col_row[t]] += value[col_pos[t]] * step
        _pivot(state, r, q, s, _fixed(lo, hi, row_lo, row_hi, q, n), alpha)
    return FAILED, max_iterations


def column_index(row_start: np.ndarray, row_end: np.ndarray, index: np.ndarray,
                 n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A CSR matrix's entries by column, ``(col_start, col_row, col_pos)``: column ``c``'s
    entries are ``col_start[c]:col_start[c + 1]``, each with its row and its position in the
    CSR ``value`` (so it follows the values as they change box by box)."""
    rows = np.repeat(np.arange(len(row_start)), row_end - row_start)
    pos = np.concatenate([np.arange(a, b) for a, b in zip(row_start, row_end, strict=True)]
                         + [np.zeros(0, np.int64)])
    cols = index[pos]
    order = np.argsort(cols, kind="stable")
    col_start = np.r_[0, np.cumsum(np.bincount(cols, minlength=n))]
    return col_start.astype(np.int64), rows[order].astype(np.int64), pos[order].astype(np.int64)


def equation_basis(A: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A start basis of the LP's equations (``A``, the LP's rows ``rows``) and column bounds:
    a largest set of independent equations, each in the place of a column that QR with column
    pivoting picks; ``(H0, basis0)`` for :func:`dual_simplex`.  No equations: the column
    bounds alone."""
    n_eq, n = A.shape
    basis = np.arange(n)
    G = np.eye(n)
    if n_eq:
        _, r_rows, pick = scipy.linalg.qr(A.T, pivoting=True, mode="economic")
        diag = np.abs(np.diag(r_rows))
        rank = int(np.sum(diag > 1e-9 * max(diag.max(initial=0.0), 1.0)))
        pick = np.sort(pick[:rank])
        _, _, cols = scipy.linalg.qr(A[pick], pivoting=True, mode="economic")
        cols = cols[:rank]
        basis[cols] = n + np.asarray(rows)[pick]
        G[cols] = A[pick]
    return np.linalg.inv(G), basis


@numba.njit(cache=True)
def new_state(n: int, m: int) -> tuple:
    """Work arrays of a basis: ``H`` (inverse of the active gradients), the constraint at each
    position (``< n`` a column bound, ``n + i`` row ``i``), its side (+1 lower, -1 upper, 0
    fixed), and each constraint's position (-1 outside the basis)."""
    return (np.eye(n), np.arange(n), np.zeros(n), np.full(n + m, -1))


@numba.njit(cache=True)
def _dot_row(row_start: np.ndarray, row_end: np.ndarray, index: np.ndarray, value: np.ndarray,
             i: int, v: np.ndarray) -> float:
    """Row ``i`` of the CSR matrix times ``v``."""
    total = 0.0
    for t in range(row_start[i], row_end[i]):
        total += value[t] * v[index[t]]
    return total


@numba.njit(cache=True)
def _fixed(lo: np.ndarray, hi: np.ndarray, row_lo: np.ndarray, row_hi: np.ndarray, q: int,
           n: int) -> bool:
    """Whether constraint ``q``'s two bounds coincide (an equation: it never leaves)."""
    return lo[q] == hi[q] if q < n else row_lo[q - n] == row_hi[q - n]


@numba.njit(cache=True)
def _entering_column(row_start: np.ndarray, row_end: np.ndarray, index: np.ndarray,
                     value: np.ndarray, H: np.ndarray, q: int, n: int, alpha: np.ndarray) -> None:
    """``alpha = H^T g_q``: constraint ``q``'s gradient in terms of the basis' gradients."""
    if q < n:
        alpha[:] = H[q]
        return
    alpha[:] = 0.0
    for t in range(row_start[q - n], row_end[q - n]):
        v, row = value[t], index[t]
        for p in range(n):
            alpha[p] += v * H[row, p]


@numba.njit(cache=True)
def _pivot(state: tuple, r: int, q: int, s: float, fixed: bool, alpha: np.ndarray) -> None:
    """Replace the constraint at position ``r`` by ``q`` (active on side ``s``):
    ``H <- H - H[:, r] (alpha - e_r)^T / alpha_r``."""
    H, basis, side, where = state
    n = len(alpha)
    where[basis[r]] = -1
    basis[r], where[q] = q, r
    side[r] = 0.0 if fixed else s
    pivot = alpha[r]
    for c in range(n):
        h_r = H[c, r] / pivot
        if h_r != 0.0:
            for p in range(n):
                H[c, p] -= h_r * alpha[p]
        H[c, r] = h_r


@numba.njit(cache=True)
def _row_multipliers(basis: np.ndarray, lam: np.ndarray, n: int, y: np.ndarray) -> None:
    """Scatter the basis' multipliers of rows into ``y`` (rows outside the basis get 0)."""
    y[:] = 0.0
    for p in range(n):
        if basis[p] >= n:
            y[basis[p] - n] = lam[p]
