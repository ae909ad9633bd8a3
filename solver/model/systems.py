"""``build_system``: "Phi(q) = 0 plus kernel conditions" (docs/theory.md §4), expanded."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from solver.model.compile import Model
from solver.model.mechanism import MechanismError
from solver.model.poly import Poly
from solver.model.quadratic import expand
from solver.system import ExpandedSystem, NonFiniteError, lift_point

SYMMETRY_SEED = 2026

MatrixName = Literal["L", "L_I", "L_O", "L_P"]


@dataclass(frozen=True)
class Kernel:
    """A unit vector ``xi`` with ``M^T xi = 0`` (``side="left"``) or ``M xi = 0`` (``"right"``)."""

    name: str
    matrix: MatrixName
    side: Literal["left", "right"]


@dataclass(frozen=True)
class Orthogonal:
    """``xi_a . xi_b = 0`` (a shorter right-kernel vector is embedded at its columns)."""

    a: str
    b: str


@dataclass(frozen=True)
class SystemSpec:
    """Which kernel conditions to add to ``Phi = 0``; ``name`` becomes the system's source."""

    name: str
    kernels: tuple[Kernel, ...] = ()
    orthogonal: tuple[Orthogonal, ...] = ()
    break_symmetry: bool = True


CONFIG = SystemSpec("config")
FORWARD = SystemSpec("forward", (Kernel("xi", "L_I", "right"),))
INVERSE = SystemSpec("inverse", (Kernel("xi", "L_O", "right"),))


def other_side(model: Model, name: str, kernels: tuple[Kernel, ...]) -> SystemSpec | None:
    """The system of one kernel condition with the kernel on the other side of its matrix,
    when the matrix is square (``L_I`` and ``L_O`` of a non-redundant mechanism): a square
    matrix has a unit left kernel vector exactly where it has a unit right one, so both
    systems have the same configurations; ``None`` otherwise."""
    if len(kernels) != 1:
        return None
    (kernel,) = kernels
    if len(model.column_indices(kernel.matrix)) != model.N:
        return None
    side = "right" if kernel.side == "left" else "left"
    return SystemSpec(f"{name} ({side} kernel)", (Kernel(kernel.name, kernel.matrix, side),))


def symmetry_direction(k: int) -> np.ndarray:
    """The fixed generic unit vector ``d`` of the half-space ``d . xi >= 0`` in R^k."""
    d = np.random.default_rng([SYMMETRY_SEED, k]).standard_normal(k)
    return d / np.linalg.norm(d)


def _coordinates(model: Model, kernel: Kernel) -> list[tuple[str, int]]:
    """What each entry of xi indexes: a row of L (left) or a column of L (right)."""
    if kernel.side == "left":
        return [("row", i) for i in range(model.N)]
    return [("col", int(j)) for j in model.column_indices(kernel.matrix)]


def _kernel_equations(model: Model, kernel: Kernel, xi: list[Poly]) -> list[Poly]:
    """``M^T xi`` (left) or ``M xi`` (right) as polynomials, one per column / row of M."""
    M = model.submatrix(kernel.matrix, model.L_poly)
    if kernel.side == "left":
        M = M.T
    return [sum((M[i, j] * xi[j] for j in range(M.shape[1])), Poly()) for i in range(M.shape[0])]


def _dot(model: Model, spec: SystemSpec, pair: Orthogonal, xis: dict[str, list[Poly]]) -> Poly:
    """``xi_a . xi_b`` over shared coordinates; the shorter vector's must be a subset."""
    kernels = {k.name: k for k in spec.kernels}
    if pair.a not in kernels or pair.b not in kernels:
        raise ValueError(f"orthogonality between unknown kernels {pair.a!r}, {pair.b!r}")
    ka, kb = kernels[pair.a], kernels[pair.b]
    coord_a = {c: i for i, c in enumerate(_coordinates(model, ka))}
    coord_b = {c: i for i, c in enumerate(_coordinates(model, kb))}
    if ka.side != kb.side or not (coord_a.keys() <= coord_b.keys()
                                  or coord_b.keys() <= coord_a.keys()):
        raise ValueError(f"{pair.a!r} and {pair.b!r} do not live in a common space")
    shared = coord_a.keys() & coord_b.keys()
    return sum((xis[pair.a][coord_a[c]] * xis[pair.b][coord_b[c]] for c in sorted(shared)),
               Poly())


def check_spec(model: Model, spec: SystemSpec) -> None:
    """Raise MechanismError if the model cannot have the system of ``spec`` (cheap: before any
    expansion, so the API can refuse such a mechanism in the request)."""
    if spec.kernels and not model.has_roles:
        raise MechanismError("variables", f"the {spec.name} system needs roles "
                             "(input/output/passive) on the variables")


def build_system(model: Model, spec: SystemSpec) -> ExpandedSystem:
    """The expanded form of ``Phi = 0`` plus the kernel conditions of ``spec``."""
    check_spec(model, spec)
    if len({k.name for k in spec.kernels}) != len(spec.kernels):
        raise ValueError(f"kernel names of {spec.name!r} are not distinct")
    names = list(model.qnames)
    lo, hi = list(model.q_lo), list(model.q_hi)
    xis: dict[str, list[Poly]] = {}
    xi_index: dict[str, np.ndarray] = {}
    for kernel in spec.kernels:
        size = len(_coordinates(model, kernel))
        xi_index[kernel.name] = np.arange(len(names), len(names) + size)
        xis[kernel.name] = [Poly.var(len(names) + k) for k in range(size)]
        names += [f"{kernel.name}[{k}]" for k in range(size)]
        lo += [-1.0] * size
        hi += [1.0] * size
    n_y = len(names)

    def slack(name: str, upper: float) -> Poly:
        """A new slack variable in [0, upper]."""
        names.append(name)
        lo.append(0.0)
        hi.append(upper)
        return Poly.var(len(names) - 1)

    equations = list(model.phi) + list(model.circles)
    for lim in model.limits:
        chord = lim.chord
        equations.append(chord.nx * Poly.var(lim.c) + chord.ny * Poly.var(lim.s)
                         + slack(f"slack({lim.name})", chord.slack_hi) - chord.rhs)
    for kernel in spec.kernels:
        xi = xis[kernel.name]
        equations += _kernel_equations(model, kernel, xi)
        equations.append(sum((x * x for x in xi), Poly()) - 1.0)
    equations += [_dot(model, spec, pair, xis) for pair in spec.orthogonal]
    if spec.break_symmetry:
        for kernel in spec.kernels:
            xi = xis[kernel.name]
            if xi:
                d = symmetry_direction(len(xi))
                equations.append(sum((float(dk) * x for dk, x in zip(d, xi, strict=True)),
                                     Poly()) - slack(f"slack({kernel.name})", 1.0))
    try:
        return ExpandedSystem(
            **expand(equations, names, np.array(lo), np.array(hi)),
            n_y=n_y,
            n_q=model.n_q,
            xi_index=xi_index,
            source=spec.name,
            kernels=spec.kernels,
        )
    except NonFiniteError as err:
        raise MechanismError("variables", f"the ranges are too wide for floats: the {spec.name} "
                             f"system's {err}") from err


def lift(system: ExpandedSystem, y: np.ndarray) -> np.ndarray:
    """The full x of a point ``y = x[:n_y]``: auxiliaries by their definitions, slacks by their
    (linear) equations -- a consistent starting point for Newton or a check."""
    x = np.zeros(system.n_x)
    x[: system.n_y] = y
    lift_point(x, system.definition_order, *system.slack_rows, system.A, system.b)
    return x
