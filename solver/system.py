"""The expanded form of a quadratic system (docs/theory.md §7).

``Lambda(x) = A x - b = 0`` plus the definitions ``x_k = x_i**2`` (``squares``) and
``x_k = x_i * x_j`` (``products``).  The first ``n_y`` variables are the *y* variables of the
quadratic system (model coordinates first, then the kernel vectors ``xi``); they are the ones
bisected and measured against ``sigma``.  The rest are auxiliaries (squares, products, slacks).
``kernels`` names the kernel conditions (``solver.model.Kernel``) the system was built with.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numba
import numpy as np


class NonFiniteError(ValueError):
    """A NaN or infinite bound or coefficient of an expanded system; ``variable`` names it."""

    def __init__(self, variable: str, message: str):
        super().__init__(f"{variable}: {message}")
        self.variable = variable


@numba.njit(cache=True)
def lift_definitions(x, order) -> None:
    """Set every defined variable of a point from its definition, in place."""
    for d in range(len(order)):
        k, i, j = order[d, 0], order[d, 1], order[d, 2]
        x[k] = x[i] * x[i] if j < 0 else x[i] * x[j]


@numba.njit(cache=True)
def lift_point(x, order, cols, rows, A, b) -> None:
    """Complete a point whose y variables are set, in place: the definitions in order, then
    each slack from the one linear row that fixes it (its other variables all set)."""
    lift_definitions(x, order)
    for t in range(len(cols)):
        r, c = rows[t], cols[t]
        total = b[r]
        for k in range(A.shape[1]):
            if k != c:
                total -= A[r, k] * x[k]
        x[c] = total / A[r, c]


@numba.njit(cache=True)
def _largest_residual(A, b, squares, products, x) -> float:
    """The largest absolute value of the equations at ``x`` (linear rows, squares, products);
    infinite where one is NaN."""
    worst = 0.0
    for r in range(A.shape[0]):
        total = -b[r]
        for k in range(A.shape[1]):
            total += A[r, k] * x[k]
        worst = max(worst, abs(total)) if total == total else np.inf
    for t in range(len(squares)):
        v = x[squares[t, 0]] - x[squares[t, 1]] * x[squares[t, 1]]
        worst = max(worst, abs(v)) if v == v else np.inf
    for t in range(len(products)):
        v = x[products[t, 0]] - x[products[t, 1]] * x[products[t, 2]]
        worst = max(worst, abs(v)) if v == v else np.inf
    return worst


@dataclass(frozen=True, eq=False)
class ExpandedSystem:
    """A system ``Lambda(x) = 0, Gamma(x) = 0`` with globally valid initial bounds."""

    names: tuple[str, ...]
    n_y: int
    lo: np.ndarray
    hi: np.ndarray
    A: np.ndarray
    b: np.ndarray
    squares: np.ndarray
    products: np.ndarray
    n_q: int
    xi_index: dict[str, np.ndarray] = field(default_factory=dict)
    source: str = "config"
    kernels: tuple = ()

    def __post_init__(self) -> None:
        """Reject NaN or infinite bounds and coefficients where they enter: every interval
        bound of the solver assumes finite ones (``inf - inf`` is NaN)."""
        for label, values in (("lower bound", self.lo), ("upper bound", self.hi)):
            bad = np.flatnonzero(~np.isfinite(values))
            if len(bad):
                raise NonFiniteError(self.names[bad[0]], f"its {label} is {values[bad[0]]}")
        rows, cols = np.nonzero(~np.isfinite(self.A))
        if len(rows):
            raise NonFiniteError(self.names[cols[0]],
                                 f"its coefficient in row {rows[0]} is {self.A[rows[0], cols[0]]}")
        bad = np.flatnonzero(~np.isfinite(self.b))
        if len(bad):
            raise NonFiniteError(f"row {bad[0]}", f"its right-hand side is {self.b[bad[0]]}")

    @property
    def n_x(self) -> int:
        """Number of variables of the expanded form."""
        return len(self.names)

    @property
    def initial_box(self) -> np.ndarray:
        """The initial box as a ``(2, n_x)`` array ``[lo; hi]``."""
        return np.stack([self.lo, self.hi])

    @cached_property
    def definition_levels(self) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """The square and product definitions ``x_k = x_i x_j`` (``j = i`` for a square) as index
        arrays ``(k, i, j)``, in waves: every wave only reads y and variables set by earlier
        waves; within a wave, squares first, then products, each in the system's order."""
        pending = [(int(k), int(i), int(i)) for k, i in self.squares]
        pending += [(int(k), int(i), int(j)) for k, i, j in self.products]
        defined = {d[0] for d in pending}
        done: set[int] = set()
        waves = []
        while pending:
            ready = [d for d in pending if all(f not in defined or f in done for f in d[1:])]
            if not ready:
                raise ValueError("cyclic definitions in the expanded system")
            waves.append(tuple(np.array(c, int) for c in zip(*ready, strict=True)))
            done |= {d[0] for d in ready}
            pending = [d for d in pending if d[0] not in done]
        return waves

    @cached_property
    def definition_order(self) -> np.ndarray:
        """The definitions ``(k, i, j)`` (``j = -1`` for a square) in dependency order, factors
        first (:attr:`definition_levels` flattened), as an ``(n_def, 3)`` array."""
        squares = set(self.squares[:, 0].tolist())
        order = [(int(k), int(i), -1 if int(k) in squares else int(j))
                 for wave in self.definition_levels for k, i, j in zip(*wave, strict=True)]
        return np.array(order, dtype=np.int64).reshape(-1, 3)

    @cached_property
    def free(self) -> np.ndarray:
        """The variables no definition sets (y variables and slacks): every other variable is a
        function of them."""
        defined = np.zeros(self.n_x, dtype=bool)
        defined[self.definition_order[:, 0]] = True
        return np.flatnonzero(~defined)

    @cached_property
    def xi_blocks(self) -> tuple[np.ndarray, np.ndarray]:
        """The kernel vectors' indices as one array, and where each vector ends in it (block
        ``k`` is ``flat[ends[k]:ends[k + 1]]``, in ``xi_index`` order): for compiled code."""
        blocks = list(self.xi_index.values())
        flat = np.concatenate(blocks + [np.zeros(0, np.int64)]).astype(np.int64)
        return flat, np.r_[0, np.cumsum([len(idx) for idx in blocks])].astype(np.int64)

    @cached_property
    def slack_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """The auxiliaries that no definition sets (slacks) and the linear row that fixes each;
        every such row holds one slack only, so all slacks are solved for at once."""
        defined = set(self.squares[:, 0]) | set(self.products[:, 0])
        cols = np.array([k for k in range(self.n_y, self.n_x) if k not in defined], int)
        rows = np.array([np.flatnonzero(self.A[:, k])[0] for k in cols], int)
        if len(cols) and np.any(np.count_nonzero(self.A[np.ix_(rows, cols)], axis=1) != 1):
            raise ValueError("a linear row fixes more than one slack")
        return cols, rows

    @cached_property
    def model_part(self) -> tuple[ExpandedSystem, np.ndarray]:
        """The part of the system in the model coordinates alone, and its columns here.

        Its rows are the linear rows over the model coordinates, the auxiliaries defined from
        them (transitively) and the slacks whose row lies in those, with the definitions they
        read; kernel vectors, everything built on them and rows without variables (the
        infeasible row of an empty kernel) are left out.  For a kernel system that is
        ``Phi = 0`` (the configuration system, up to the order of its columns).  Every solution
        of this system, restricted to the columns, solves the part: it relaxes this one.
        """
        inside = self._model_variables()
        keep = [r for r in range(len(self.A))
                if np.any(self.A[r]) and np.all(inside[np.flatnonzero(self.A[r])])]
        used = np.zeros(self.n_x, dtype=bool)
        used[: self.n_q] = True
        used[np.flatnonzero(np.any(self.A[keep] != 0.0, axis=0))] = True
        for k, i, j in self.definition_order[::-1]:  # consumers before their factors
            if used[k]:
                used[i] = True
                if j >= 0:
                    used[j] = True
        cols = np.flatnonzero(used)
        position = np.full(self.n_x, -1)
        position[cols] = np.arange(len(cols))
        squares = position[self.squares[used[self.squares[:, 0]]]]
        products = position[self.products[used[self.products[:, 0]]]]
        part = ExpandedSystem(tuple(self.names[c] for c in cols), self.n_q, self.lo[cols],
                              self.hi[cols], self.A[np.ix_(keep, cols)], self.b[keep],
                              squares.reshape(-1, 2), products.reshape(-1, 3), self.n_q)
        return part, cols

    def _model_variables(self) -> np.ndarray:
        """Which variables are the model coordinates or determined by them alone: defined from
        such variables, or slacks whose row holds only such variables besides the slack.  One
        pass in the order ``lift_point`` sets them: a definition reads only y variables and
        earlier definitions (:attr:`definition_levels`), a slack's row is solved after them."""
        inside = np.zeros(self.n_x, dtype=bool)
        inside[: self.n_q] = True
        for k, i, j in self.definition_order:
            inside[k] = inside[i] and (j < 0 or inside[j])
        for c, r in zip(*self.slack_rows, strict=True):
            others = np.flatnonzero(self.A[r])
            inside[c] = bool(np.all(inside[others[others != c]]))
        return inside

    def box_from_q(self, q_lo: np.ndarray, q_hi: np.ndarray) -> np.ndarray:
        """The initial box restricted to model coordinates in ``[q_lo, q_hi]``."""
        box = self.initial_box.copy()
        box[0, : self.n_q] = np.maximum(box[0, : self.n_q], q_lo)
        box[1, : self.n_q] = np.minimum(box[1, : self.n_q], q_hi)
        return box

    def residual(self, x: np.ndarray) -> np.ndarray:
        """All equations at a point: linear rows, then squares, then products."""
        sq, pr = self.squares, self.products
        return np.concatenate(
            [
                self.A @ x - self.b,
                x[sq[:, 0]] - x[sq[:, 1]] ** 2,
                x[pr[:, 0]] - x[pr[:, 1]] * x[pr[:, 2]],
            ]
        )

    def max_residual(self, x: np.ndarray) -> float:
        """The largest absolute residual of :meth:`residual` at a point, compiled (infinite if
        one is NaN): what the Newton checks compare with their tolerance."""
        return _largest_residual(self.A, self.b, self.squares, self.products,
                                 np.asarray(x, dtype=float))

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """Jacobian of :meth:`residual` at a point."""
        sq, pr = self.squares, self.products
        m = self.A.shape[0]
        J = np.zeros((m + len(sq) + len(pr), self.n_x))
        J[:m] = self.A
        r = m + np.arange(len(sq))
        J[r, sq[:, 0]] = 1.0
        J[r, sq[:, 1]] -= 2.0 * x[sq[:, 1]]
        r = m + len(sq) + np.arange(len(pr))
        J[r, pr[:, 0]] = 1.0
        J[r, pr[:, 1]] -= x[pr[:, 2]]
        J[r, pr[:, 2]] -= x[pr[:, 1]]
        return J
