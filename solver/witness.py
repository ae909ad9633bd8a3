"""Points that show a test non-empty, and witnesses: configurations with their class by SVD.

Newton here is Gauss-Newton with minimal-norm least-squares steps on an ``ExpandedSystem``'s
linear rows as functions of its free variables (the squares and products evaluated from them:
a ``20 x 21`` step for the paper's T8 where the expanded form has ``46 x 47``); from a start
near the solution set it lands on a nearby solution.
Finding a point only ever shows "non-empty" (docs/theory.md §4), so nothing here needs to be
complete.
"""

from __future__ import annotations

import functools

import numba
import numpy as np

from solver.classes import Class, class_of_matrix
from solver.contractors.linearization import ordered_matmul, ordered_matvec, tangent
from solver.leastsq import min_norm_solve
from solver.model import lift
from solver.system import ExpandedSystem, lift_definitions, lift_point

RESIDUAL_TOL = 1e-9
BOX_TOL = 1e-9
RANK_TOL = 1e-7
SEPARATION = 1e3
ITERATIONS = 30
STALL_ITERATIONS = 12
STALL_RESIDUAL = 1e-5
ESCAPE_RATE = 0.5
ESCAPE_RESIDUAL = 1e-2
PLANS = 256  # entries of each cache here: a classifier's test systems, for many models


@numba.njit(cache=True)
def _metric(T, order):
    """``R^-1`` for ``R^T R = I + T_D^T T_D`` (``T_D`` the rows of ``T`` of the defined
    variables): with steps ``R^-1 z``, the minimal ``|z|`` is the minimal ``|dx_F|^2 + |T_D
    dx_F|^2``, the expanded form's own minimal-norm step at a point that satisfies every
    definition."""
    nf = T.shape[1]
    W = np.eye(nf)
    for d in range(len(order)):
        t = order[d, 0]
        nonzero = np.flatnonzero(T[t])
        for a in nonzero:
            for c in nonzero:
                W[a, c] += T[t, a] * T[t, c]
    return np.linalg.inv(np.linalg.cholesky(W).T)


@numba.njit(cache=True)
def _escaped(x, q_lo, q_hi, residual, size, previous) -> bool:
    """Whether a run that is converging (residual under ``ESCAPE_RESIDUAL`` before its last
    step, steps shrinking by ``ESCAPE_RATE`` or more, so that all the steps still to come add
    up to at most the last one, ``size``) lies more than twice that outside ``[q_lo, q_hi]``
    in its first coordinates: its limit lies outside too.  Far from convergence steps can
    shrink by chance and the run still come back, hence the residual."""
    if residual >= ESCAPE_RESIDUAL or size > ESCAPE_RATE * previous:
        return False
    for i in range(len(q_lo)):
        if x[i] < q_lo[i] - 2.0 * size - BOX_TOL or x[i] > q_hi[i] + 2.0 * size + BOX_TOL:
            return True
    return False


@numba.njit(cache=True)
def _gauss_newton(A, b, order, free, x, iterations, q_lo, q_hi):
    """The iterations of :func:`gauss_newton`, compiled: steps in the free variables in the
    metric of the start (:func:`_metric`), every defined variable re-evaluated from its
    definition after each step; stops once :func:`_escaped` from ``[q_lo, q_hi]``."""
    m, n, nf = A.shape[0], A.shape[1], len(free)
    T = np.zeros((n, nf))
    for f in range(nf):
        T[free[f], f] = 1.0
    lift_definitions(x, order)
    tangent(x, order, T)
    R_inv = _metric(T, order)
    previous = 0.0  # no rate before the second step
    for k in range(iterations):
        F = ordered_matvec(A, x) - b
        residual = np.max(np.abs(F)) if m else 0.0
        if residual < 1e-13 or (k >= STALL_ITERATIONS and residual > STALL_RESIDUAL):
            break
        if k:
            tangent(x, order, T)
        J = ordered_matmul(A, T)
        step = R_inv @ min_norm_solve(J @ R_inv, -F)
        for f in range(nf):
            x[free[f]] += step[f]
        lift_definitions(x, order)
        size = np.max(np.abs(step))
        if not np.all(np.isfinite(x)) or size < 1e-15:
            break
        if _escaped(x, q_lo, q_hi, residual, size, previous):
            break
        previous = size
    return x


def gauss_newton(system: ExpandedSystem, x: np.ndarray, iterations: int = ITERATIONS,
                 q_box: np.ndarray | None = None) -> np.ndarray:
    """Minimal-norm Gauss-Newton iterations on ``A x = b`` as a function of the free variables
    (y and slacks; squares and products evaluated from them), from the free part of ``x``
    (``solver.leastsq``: a complete orthogonal factorisation); gives up early on a run that is not
    converging.  The point returned satisfies every definition.  Where the linearized equations
    can be met, its first step is the one of Gauss-Newton on the whole expanded form, at a
    fraction of the cost (an ``m x n_F`` least-squares problem in place of an
    ``(m + n_def) x n_x`` one).  With ``q_box`` (bounds of the first coordinates, shape
    ``(2, k)``) a run that is converging to a point outside it stops early (its point is then
    not a solution)."""
    q_box = np.zeros((2, 0)) if q_box is None else np.asarray(q_box, dtype=float)
    return _gauss_newton(np.ascontiguousarray(system.A, float), np.asarray(system.b, float),
                         system.definition_order, system.free, np.array(x, dtype=float),
                         iterations, q_box[0], q_box[1])


@numba.njit(cache=True)
def inside_box(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    """Whether every entry of ``x`` is finite and in ``[lo, hi]`` to ``BOX_TOL``."""
    for i in range(len(x)):
        if not (lo[i] - BOX_TOL <= x[i] <= hi[i] + BOX_TOL):
            return False
    return True


def solves(system: ExpandedSystem, box: np.ndarray, x: np.ndarray) -> bool:
    """Whether ``x`` satisfies the system to ``RESIDUAL_TOL`` and lies in ``box`` to ``BOX_TOL``."""
    return bool(inside_box(x, box[0], box[1]) and system.max_residual(x) < RESIDUAL_TOL)


@numba.njit(cache=True)
def _violation(lo: np.ndarray, hi: np.ndarray, x: np.ndarray) -> float:
    """How far ``x`` lies outside ``[lo, hi]`` (sum over the variables)."""
    total = 0.0
    for i in range(len(x)):
        total += max(lo[i] - x[i], 0.0) + max(x[i] - hi[i], 0.0)
    return total


@numba.njit(cache=True)
def _orient(x, blocks, ends, n_y, order, cols, rows, A, b, lo, hi):
    """The flips of :func:`orient`, compiled: block ``k`` is ``blocks[ends[k]:ends[k + 1]]``."""
    best = _violation(lo, hi, x)
    for k in range(len(ends) - 1):
        y = np.zeros(len(x))
        y[:n_y] = x[:n_y]
        for t in range(ends[k], ends[k + 1]):
            y[blocks[t]] = -y[blocks[t]]
        lift_point(y, order, cols, rows, A, b)
        v = _violation(lo, hi, y)
        if v < best:
            x, best = y, v
    return x


def orient(system: ExpandedSystem, box: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``x`` with each xi block's sign chosen to bring it inside ``box``: the kernel equations
    are homogeneous in each xi, so a flipped, re-lifted solution is still a solution and only
    the symmetry-breaking inequality (its slack) tells the signs apart.  Blocks are tried in
    turn, each flip kept if it lowers how far the point lies outside the box."""
    return _orient(np.asarray(x, dtype=float), *system.xi_blocks, system.n_y,
                   system.definition_order, *system.slack_rows, system.A, system.b,
                   box[0], box[1])


def polish(system: ExpandedSystem, box: np.ndarray, x: np.ndarray) -> np.ndarray | None:
    """A solution in ``box`` reached by Newton from ``x`` (signs of the xi blocks oriented)."""
    x = gauss_newton(system, lift(system, x[: system.n_y]), q_box=box[:, : system.n_q])
    if system.max_residual(x) >= RESIDUAL_TOL:
        return None
    x = orient(system, box, x)
    return x if solves(system, box, x) else None


def kernel_positions(model, kernel, other) -> tuple[np.ndarray, np.ndarray]:
    """Positions in ``kernel``'s and ``other``'s vectors paired by ``Orthogonal(kernel, other)``
    (a right kernel of ``L_P`` sits at the passive columns of the other matrix)."""
    if kernel.side == "left":
        return np.arange(model.N), np.arange(model.N)
    mine, theirs = model.column_indices(kernel.matrix), model.column_indices(other.matrix)
    at_mine = np.flatnonzero(np.isin(mine, theirs))
    at_theirs = np.array([np.flatnonzero(theirs == mine[i])[0] for i in at_mine], int)
    return at_mine, at_theirs


@numba.njit(cache=True)
def smallest_direction(K: np.ndarray, C: np.ndarray) -> np.ndarray:
    """The unit vector ``v`` orthogonal to the rows of ``C`` that minimizes ``|K v|`` (``K``
    contiguous)."""
    k = K.shape[1]
    if C.shape[0]:
        Q = np.ascontiguousarray(np.linalg.svd(C, True)[2][np.linalg.matrix_rank(C):].T)
    else:
        Q = np.eye(k)
    if Q.shape[1] == 0:
        return np.zeros(k)
    if K.shape[0] == 0:
        return Q[:, -1].copy()
    v = np.ascontiguousarray(np.linalg.svd(K @ Q, True)[2][-1])
    return Q @ v


@functools.lru_cache(maxsize=PLANS)
def _start_plan(model, system: ExpandedSystem, spec) -> tuple:
    """How :func:`start_point` fills the kernel vectors of a test system: per kernel (fewest
    entries first, then widest matrix), its columns of L, whether it is a left kernel, its
    place in x, and for each already chosen partner its position and the paired entries."""
    order = sorted(
        spec.kernels,
        key=lambda k: (len(system.xi_index[k.name]), -len(model.column_indices(k.matrix))),
    )
    plan = []
    for step, kernel in enumerate(order):
        partners = []
        for pair in spec.orthogonal:
            other = {pair.a: pair.b, pair.b: pair.a}.get(kernel.name)
            earlier = [t for t in range(step) if order[t].name == other]
            if earlier:
                mine, theirs = kernel_positions(model, kernel, order[earlier[0]])
                partners.append((earlier[0], mine, theirs))
        plan.append((model.column_indices(kernel.matrix), kernel.side == "left",
                     system.xi_index[kernel.name], partners))
    return tuple(plan)


def start_point(model, system: ExpandedSystem, spec, q: np.ndarray) -> np.ndarray:
    """A start for Newton on a test system: ``q``, each xi the direction of its matrix closest to
    a kernel vector (orthogonal to its already chosen partners), auxiliaries evaluated."""
    L = model.L_at(q)
    x = np.zeros(system.n_y)
    x[: system.n_q] = q
    chosen: list[np.ndarray] = []
    for columns, left, place, partners in _start_plan(model, system, spec):
        K = np.ascontiguousarray(L[:, columns].T if left else L[:, columns])
        C = np.zeros((len(partners), K.shape[1]))
        for row, (step, mine, theirs) in enumerate(partners):
            C[row, mine] = chosen[step][theirs]
        chosen.append(smallest_direction(K, C))
        x[place] = chosen[-1]
    return lift(system, x[: system.n_y])


@functools.lru_cache(maxsize=PLANS)
def _unit_draws(count: int, n: int) -> np.ndarray:
    """The fixed pseudo-random points of the unit cube that :func:`box_starts` scales (seeding a
    generator costs more than the rest of a box's starts)."""
    rng = np.random.default_rng(0)
    return np.array([rng.random(n) for _ in range(count - 1)]).reshape(-1, n)


def box_starts(q_lo: np.ndarray, q_hi: np.ndarray, count: int) -> list[np.ndarray]:
    """The box centre, then ``count - 1`` fixed pseudo-random points of the box."""
    centre = 0.5 * (q_lo + q_hi)
    return [centre] + [q_lo + u * (q_hi - q_lo) for u in _unit_draws(count, len(q_lo))]


def project(config: ExpandedSystem, q: np.ndarray) -> np.ndarray:
    """A configuration near ``q``: Newton on ``Phi = 0`` alone (``q`` itself if that fails)."""
    x = gauss_newton(config, lift(config, q))
    ok = config.max_residual(x) < RESIDUAL_TOL
    return x[: config.n_q] if ok else q


def find_point(
    model,
    system: ExpandedSystem,
    spec,
    box: np.ndarray,
    configurations: list[np.ndarray],
) -> np.ndarray | None:
    """A solution of a test system inside ``box`` found by Newton from configurations (points
    already on the configuration space, see :func:`project`), so the xi start fits the matrices."""
    for q in configurations:
        x = polish(system, box, start_point(model, system, spec, q))
        if x is not None:
            return x
    return None


def witness(model, q: np.ndarray, tol: float = RANK_TOL) -> tuple[Class, dict]:
    """The class of configuration ``q`` by numerical ranks, and its witness record."""
    cls, report = class_of_matrix(model.L_at(q), model.cols_I, model.cols_O, model.cols_P, tol)
    record = {
        "class": list(cls),
        "residual": float(np.max(np.abs(model.phi_at(q)), initial=0.0)),
        "q": {name: float(v) for name, v in zip(model.qnames, q, strict=True)},
        "singular_values": report["singular_values"],
        "rank_threshold": report["threshold"],
        "gap": report["gap"],
    }
    return cls, record


def clear_ranks(record: dict) -> bool:
    """Whether every singular value of a witness is clearly zero or clearly not: none lies
    between the rank threshold and ``SEPARATION`` times it (near a more degenerate point, where
    Newton converges slowly, the numerical ranks are not trusted)."""
    threshold = record["rank_threshold"]
    return all(
        v <= threshold or v >= SEPARATION * threshold
        for values in record["singular_values"].values()
        for v in values
    )
